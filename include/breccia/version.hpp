#ifndef BRECCIA_VERSION_HPP
#define BRECCIA_VERSION_HPP

/// breccia's version. CMake reads these three lines; change the version here only.
#define BRECCIA_VERSION_MAJOR 0
#define BRECCIA_VERSION_MINOR 1
#define BRECCIA_VERSION_PATCH 0

#define BRECCIA_VERSION_STRING "0.1.0"

#endif  // BRECCIA_VERSION_HPP
