# cmake -DEXPORTER=<liggghts_slab> -DOUT=<folder> -P check_liggghts_slab.cmake
# The LIGGGHTS case of the 2,000-sphere slab: one line per sphere inside the slab, of the rock's density
# and the benchmark's radii (uniform over a range of 1 to 4, the packer scaling them together; solid
# fraction 0.52 with radii x 1.005, recomputed here from the written diameters), six walls of the same
# law, the requested steps; a bad count refused with the option's name, and a missing folder named.
file(MAKE_DIRECTORY "${OUT}")
execute_process(COMMAND "${EXPORTER}" --out "${OUT}" --count 2000 --steps 10 RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "liggghts_slab exited with ${rc}")
endif()
file(READ "${OUT}/slab.data" data)
if(NOT data MATCHES "\n2000 atoms\n1 atom types\n")
  message(FATAL_ERROR "slab.data does not declare 2000 atoms of one type")
endif()
# id type diameter density x y z, every sphere inside [0, side]^2 x [0, 0.01] m; solid fraction
# sum(pi d^3 / 6) / (side^2 thickness) = 0.52 * 1.005^3 = 0.5278 (the packer's fraction, radii scaled).
execute_process(
  COMMAND awk "/ xlo xhi/ {side = ($2 - $1) / 1.02}
               NF == 7 && $1 ~ /^[0-9]+$/ {
                 n++; d = $3; v += 3.141592653589793 * d * d * d / 6
                 if ($2 != 1 || $4 != 2650 || d <= 0) bad++
                 if (lo == \"\" || d < lo) lo = d
                 if (d > hi) hi = d
                 if ($5 < 0 || $6 < 0 || $7 < 0 || $5 > side || $6 > side || $7 > 0.01) outside++
               }
               END {f = v / (side * side * 0.01); if (hi / lo > 4 * (1 + 1e-12)) bad++
                    printf \"%d %d %d %.4f %s\", n, bad, outside, f, (f > 0.5258 && f < 0.5298) ? \"in\" : \"off\"}"
          "${OUT}/slab.data"
  OUTPUT_VARIABLE summary RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "awk failed on slab.data")
endif()
separate_arguments(fields UNIX_COMMAND "${summary}")
list(GET fields 0 count)
list(GET fields 1 bad)
list(GET fields 2 outside)
list(GET fields 3 fraction)
list(GET fields 4 fraction_range)
message(STATUS "slab.data: ${count} spheres, ${bad} wrong (type, density, or the diameters span more than 4:1), ${outside} outside the slab, solid fraction ${fraction}")
if(NOT count EQUAL 2000 OR NOT bad EQUAL 0 OR NOT outside EQUAL 0)
  message(FATAL_ERROR "slab.data: ${count} sphere lines (2000 expected), ${bad} wrong, ${outside} outside")
endif()
if(NOT fraction_range STREQUAL "in")
  message(FATAL_ERROR "slab.data: solid fraction ${fraction}, expected 0.5278 +- 0.002")
endif()
file(READ "${OUT}/in.slab" script)
string(REGEX MATCHALL "fix [a-z0-9]+ all wall/gran model hertz tangential history rolling_friction cdt primitive type 1 [xyz]plane" walls "${script}")
list(LENGTH walls wall_count)
if(NOT wall_count EQUAL 6)
  message(FATAL_ERROR "in.slab: ${wall_count} walls of the benchmark's law, 6 expected")
endif()
foreach(line "pair_style gran model hertz tangential history rolling_friction cdt" "hard_particles yes"
             "youngsModulus peratomtype 40000000000" "fix gravity all gravity 9.81 vector 0.0 0.0 -1.0"
             "\nrun 500\nrun 10\n" "fix integrate all nve/sphere")
  string(FIND "${script}" "${line}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "in.slab lacks '${line}'")
  endif()
endforeach()
execute_process(COMMAND "${EXPORTER}" --out "${OUT}" --count 0 RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "--count = 0 is outside the allowed range")
  message(FATAL_ERROR "--count 0 gave exit ${rc} and '${err}'")
endif()
execute_process(COMMAND "${EXPORTER}" --out "${OUT}/no such folder" RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "cannot write .*no such folder/slab.data")
  message(FATAL_ERROR "--out to a missing folder gave exit ${rc} and '${err}'")
endif()
