# cmake -DSUMMARY=<summary.json of a single-hole case at sigma1 - sigma3 = 16 MPa> -P check_fracturing.cmake
# The small single-hole case under the 16 MPa difference (docs/examples.md, "Hydraulic fracturing"): the borehole
# pressure peaks and falls after the peak by at least 2 % with a main fracture from the hole (the program's
# breakdown_detected), bonds break
# during the injection (D_r grows past what the confinement broke), and the longest main fracture lies
# within 15 degrees of sigma1.
file(READ "${SUMMARY}" text)
string(JSON detected GET "${text}" breakdown_detected)
string(JSON peak GET "${text}" breakdown_pressure_MPa)
string(JSON drop GET "${text}" pressure_drop_after_peak)
string(JSON bonds GET "${text}" bonds)
string(JSON before GET "${text}" bonds_broken_in_confinement)
string(JSON broken GET "${text}" broken_bonds)
string(JSON angle GET "${text}" longest_fracture_angle_to_sigma1_deg)
if(NOT detected)
  message(FATAL_ERROR "${SUMMARY}: the borehole pressure peaked at ${peak} MPa and fell by only ${drop} of it after the peak")
endif()
if(NOT broken GREATER before)
  message(FATAL_ERROR "${SUMMARY}: ${broken} broken bonds at the end, ${before} after the confinement: D_r did not grow")
endif()
if(angle STREQUAL "null")
  message(FATAL_ERROR "${SUMMARY}: no main fracture")
endif()
if(NOT angle LESS 15)
  message(FATAL_ERROR "${SUMMARY}: the longest fracture lies at ${angle} deg to sigma1, not within 15 deg")
endif()
message(STATUS "breakdown ${peak} MPa, falling by ${drop}; ${broken} of ${bonds} bonds broken; longest fracture at ${angle} deg to sigma1")
