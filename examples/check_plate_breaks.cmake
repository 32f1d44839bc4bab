# cmake -DSUMMARY=<a Brazilian test's summary.json> -P check_plate_breaks.cmake
# Flat plates crush the rim of a Brazilian disc before it splits (docs/laboratory.md, "What sets T"): of the breaks up
# to the peak, more than half lie near the plates, and never more than there are breaks.
file(READ "${SUMMARY}" text)
string(JSON breaks GET "${text}" breaks_at_peak)
string(JSON near GET "${text}" breaks_at_peak_near_plates)
math(EXPR twice "2 * ${near}")
if(breaks LESS 1 OR near GREATER breaks OR NOT twice GREATER breaks)
  message(FATAL_ERROR "${SUMMARY}: ${near} of ${breaks} breaks up to the peak near the plates; expected more than half")
endif()
message(STATUS "${near} of ${breaks} breaks up to the peak lie near the plates")
