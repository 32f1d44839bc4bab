# Warnings are errors for breccia's own targets only; consumers of breccia::breccia get no flags from us.
# BRECCIA_NATIVE compiles them for the building machine's processor (-march=native: wider SIMD lanes for
# the bond kernel, fused multiply-adds); the results then differ from the default build in their last bits.
function(breccia_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  if(BRECCIA_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
endfunction()
