# cmake -DLOW=<summary.json at the smaller sigma1 - sigma3> -DHIGH=<summary.json at the larger one>
#       -P check_breakdown_trend.cmake
# Two single-hole cases of the rock flow model that differ only in sigma1 (docs/fluid.md, "The stress
# difference"): both break down and fall by at least 30 % after the peak, and the breakdown pressure
# falls with the stress difference at a slope within 25 % of Hubbert-Willis's -1 MPa per MPa
# (p_b = 3 sigma3 - sigma1 + T, sigma3 the same in both). It guards the case files' packing (seed 1)
# against change; it is not a property of the rock: seeds 2-5 give -0.08, -0.72, -0.03 and +0.20 MPa
# per MPa (docs/fluid.md, "The seed spread").

# value (a decimal number as summary.json writes it, without an exponent) times 1000, rounded down to
# a whole number: CMake's math() has integers only
function(to_milli value out)
  if(NOT value MATCHES "^(-?)([0-9]+)(\\.([0-9]*))?$")
    message(FATAL_ERROR "check_breakdown_trend: cannot read ${value} as a decimal number")
  endif()
  set(sign "${CMAKE_MATCH_1}")
  set(whole "${CMAKE_MATCH_2}")
  string(SUBSTRING "${CMAKE_MATCH_4}000" 0 3 fraction)
  math(EXPR milli "${whole} * 1000 + 1${fraction} - 1000")
  set(${out} "${sign}${milli}" PARENT_SCOPE)
endfunction()

foreach(case LOW HIGH)
  file(READ "${${case}}" text)
  string(JSON detected GET "${text}" breakdown_detected)
  string(JSON peak GET "${text}" breakdown_pressure_MPa)
  string(JSON drop GET "${text}" pressure_drop_after_peak)
  string(JSON sx GET "${text}" sigma_x_MPa)
  string(JSON sy GET "${text}" sigma_y_MPa)
  string(JSON flow GET "${text}" flow)
  if(NOT flow STREQUAL "rock")
    message(FATAL_ERROR "${${case}}: flow model ${flow}; the trend is checked on the rock model")
  endif()
  if(NOT detected)
    message(FATAL_ERROR "${${case}}: no breakdown (the pressure peaked at ${peak} MPa and fell by ${drop} of it)")
  endif()
  if(drop LESS 0.3)
    message(FATAL_ERROR "${${case}}: the pressure falls by only ${drop} of its ${peak} MPa peak (at least 0.3)")
  endif()
  to_milli("${peak}" peak_${case})
  to_milli("${sx}" sx_${case})
  to_milli("${sy}" sy_${case})
  if(sx_${case} GREATER sy_${case})
    math(EXPR ds_${case} "${sx_${case}} - ${sy_${case}}")
    set(s3_${case} ${sy_${case}})
  else()
    math(EXPR ds_${case} "${sy_${case}} - ${sx_${case}}")
    set(s3_${case} ${sx_${case}})
  endif()
  message(STATUS "${${case}}: sigma1 - sigma3 = ${ds_${case}} kPa, breakdown ${peak} MPa, falling by ${drop}")
endforeach()
if(NOT s3_LOW EQUAL s3_HIGH OR NOT ds_HIGH GREATER ds_LOW)
  message(FATAL_ERROR "the two cases must share sigma3 and differ in sigma1 - sigma3 (sigma3 ${s3_LOW} and "
                      "${s3_HIGH} kPa, differences ${ds_LOW} and ${ds_HIGH} kPa)")
endif()
# slope in thousandths of a MPa per MPa
math(EXPR slope "(${peak_HIGH} - ${peak_LOW}) * 1000 / (${ds_HIGH} - ${ds_LOW})")
message(STATUS "breakdown slope ${slope} / 1000 MPa per MPa of stress difference (Hubbert-Willis -1000 / 1000)")
if(slope LESS -1250 OR slope GREATER -750)
  message(FATAL_ERROR "the breakdown pressure changes by ${slope} / 1000 MPa per MPa of stress difference, "
                      "outside Hubbert-Willis's -1 +- 25 %")
endif()
