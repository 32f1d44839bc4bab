# Warnings are errors for breccia's own targets only; consumers of breccia::breccia get no flags from us.
function(breccia_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
endfunction()
