# Warnings are errors for breccia's own targets only; consumers of breccia::breccia get no flags from us.
# BRECCIA_NATIVE compiles them for the building machine's processor (-march=native: wider SIMD lanes for
# the bond kernel, fused multiply-adds); the results then differ from the default build in their last bits.
function(breccia_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  if(BRECCIA_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      # GCC 12's own AVX-512 headers trip -Wuninitialized (GCC bug 105593: _mm512_undefined_pd's
      # self-initialised scratch); the default build still checks our code for it.
      target_compile_options(${target} PRIVATE -Wno-uninitialized -Wno-maybe-uninitialized)
    endif()
  endif()
endfunction()
