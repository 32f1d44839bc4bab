# cmake -DISOTROPIC=<summary.json at sigma1 - sigma3 = 0> -DDEVIATORIC=<summary.json at 16 MPa> -P check_fracture_turn.cmake
# The same slab and holes under two stress differences (docs/examples.md, "Hydraulic fracturing"): under 16 MPa
# the main fractures lie closer to sigma1 than under none, both the longest one and their mean angle
# weighted by length.
foreach(case ISOTROPIC DEVIATORIC)
  file(READ "${${case}}" text)
  string(JSON longest_${case} GET "${text}" longest_fracture_angle_to_sigma1_deg)
  string(JSON mean_${case} GET "${text}" mean_fracture_angle_to_sigma1_deg)
  if(longest_${case} STREQUAL "null")
    message(FATAL_ERROR "${${case}}: no main fracture")
  endif()
  message(STATUS "${${case}}: longest fracture at ${longest_${case}} deg to sigma1, mean ${mean_${case}} deg")
endforeach()
if(NOT longest_DEVIATORIC LESS longest_ISOTROPIC OR NOT mean_DEVIATORIC LESS mean_ISOTROPIC)
  message(FATAL_ERROR "under 16 MPa the fractures lie at ${longest_DEVIATORIC} (longest) and ${mean_DEVIATORIC} deg "
                      "(mean) to sigma1, under none at ${longest_ISOTROPIC} and ${mean_ISOTROPIC} deg")
endif()
