# Example programs. Pictures are written with stb (Debian's libstb-dev, header-only).
find_path(BRECCIA_STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb
  DOC "directory holding stb_image_write.h (Debian: libstb-dev)")
if(NOT BRECCIA_STB_INCLUDE_DIR)
  message(FATAL_ERROR "stb_image_write.h not found: install libstb-dev (./scripts/setup-environment does), "
                      "or configure with -DBRECCIA_BUILD_EXAMPLES=OFF")
endif()

add_library(breccia_examples_common STATIC common/image.cpp)
target_include_directories(breccia_examples_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(breccia_examples_common SYSTEM PRIVATE ${BRECCIA_STB_INCLUDE_DIR})
target_link_libraries(breccia_examples_common PUBLIC breccia::breccia)
breccia_set_warnings(breccia_examples_common)

function(breccia_add_example name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE breccia_examples_common)
  breccia_set_warnings(${name})
endfunction()

breccia_add_example(settling_pile)

breccia_add_example(pack_slab)

find_package(nlohmann_json 3 REQUIRED)  # Debian: nlohmann-json3-dev (header-only)
breccia_add_example(rock_laboratory)
target_link_libraries(rock_laboratory PRIVATE nlohmann_json::nlohmann_json)
breccia_add_example(hydraulic_fracturing)
target_link_libraries(hydraulic_fracturing PRIVATE nlohmann_json::nlohmann_json)
# Its default case (the verification case) is read from the source tree's inputs.
target_compile_definitions(hydraulic_fracturing PRIVATE BRECCIA_EXAMPLE_INPUTS="${CMAKE_CURRENT_SOURCE_DIR}/inputs")

if(BRECCIA_BUILD_TESTS)
  # The main example at a reduced size, as CI runs it: it must come to rest and write its outputs.
  add_test(NAME "example: settling_pile comes to rest (300 spheres)"
    COMMAND settling_pile --particles 300 --output ${CMAKE_CURRENT_BINARY_DIR}/settling_pile_test)
  set_tests_properties("example: settling_pile comes to rest (300 spheres)" PROPERTIES LABELS example)
  # A run stopped at 0.12 s (a checkpoint after every sample) and resumed until the pile is at rest writes the
  # same series and pictures as a run straight to rest, byte for byte. (The stopped run is not at rest,
  # so its exit status is not 0: it passes by its closing line.)
  set(pile_dir ${CMAKE_CURRENT_BINARY_DIR}/settling_pile_resume)
  add_test(NAME "example: settling_pile straight to rest"
    COMMAND settling_pile --particles 300 --checkpoint-every 0 --output ${pile_dir}/straight)
  add_test(NAME "example: settling_pile stopped at 0.12 s, checkpointing"
    COMMAND settling_pile --particles 300 --max-time 0.12 --checkpoint-every 1e-9 --output ${pile_dir}/split)
  set_tests_properties("example: settling_pile stopped at 0.12 s, checkpointing" PROPERTIES
    PASS_REGULAR_EXPRESSION "settled after 0\\.12[0-9]* s of simulated time")
  add_test(NAME "example: settling_pile resumed from 0.12 s to rest"
    COMMAND settling_pile --particles 300 --resume --output ${pile_dir}/split)
  set_tests_properties("example: settling_pile straight to rest" "example: settling_pile stopped at 0.12 s, checkpointing"
    PROPERTIES LABELS example FIXTURES_SETUP pile_split)
  set_tests_properties("example: settling_pile resumed from 0.12 s to rest" PROPERTIES LABELS example
    FIXTURES_REQUIRED pile_split FIXTURES_SETUP pile_resumed)
  foreach(file energies.csv pile.pvd pile_particles_000004.vtu pile_sequence.png)
    add_test(NAME "example: settling_pile resumed equals straight: ${file}"
      COMMAND ${CMAKE_COMMAND} -E compare_files ${pile_dir}/straight/${file} ${pile_dir}/split/${file})
    set_tests_properties("example: settling_pile resumed equals straight: ${file}" PROPERTIES LABELS example
      FIXTURES_REQUIRED pile_resumed)
  endforeach()
  add_test(NAME "example: an unknown option is answered with the nearest one" COMMAND rock_laboratory --tensil 5e6)
  set_tests_properties("example: an unknown option is answered with the nearest one" PROPERTIES LABELS example
    PASS_REGULAR_EXPRESSION "unknown option '--tensil'; did you mean '--tensile'\\?")
  add_test(NAME "example: rock_laboratory names a particle friction outside its range"
    COMMAND rock_laboratory --sliding-friction 3)
  set_tests_properties("example: rock_laboratory names a particle friction outside its range" PROPERTIES LABELS example
    PASS_REGULAR_EXPRESSION "--sliding-friction = '3' is outside the allowed range \\[0, 2\\]")
  add_test(NAME "example: pack_slab, 80 mm square" COMMAND pack_slab --side 0.08 --porosity 0.42 --hole 0.02
           --output ${CMAKE_CURRENT_BINARY_DIR}/pack_slab_test)
  set_tests_properties("example: pack_slab, 80 mm square" PROPERTIES LABELS example FIXTURES_SETUP slab_straight)
  # The same slab packed in two pieces (8 growth stages, then --resume) ends with the same files.
  set(slab_split ${CMAKE_CURRENT_BINARY_DIR}/pack_slab_split)
  add_test(NAME "example: pack_slab stopped after 8 growth stages, checkpointed"
    COMMAND pack_slab --side 0.08 --porosity 0.42 --hole 0.02 --max-stages 8 --output ${slab_split})
  set_tests_properties("example: pack_slab stopped after 8 growth stages, checkpointed" PROPERTIES LABELS example
    FIXTURES_SETUP slab_split PASS_REGULAR_EXPRESSION "stopped after 8 growth stages")
  add_test(NAME "example: pack_slab resumed from its checkpoint"
    COMMAND pack_slab --side 0.08 --porosity 0.42 --hole 0.02 --resume --output ${slab_split})
  set_tests_properties("example: pack_slab resumed from its checkpoint" PROPERTIES LABELS example
    FIXTURES_REQUIRED slab_split FIXTURES_SETUP slab_resumed
    PASS_REGULAR_EXPRESSION "resumed from .* after 8 growth stages" FAIL_REGULAR_EXPRESSION "starts afresh")
  foreach(file slab_particles_000000.vtu slab_bonds_000000.vtu)
    add_test(NAME "example: pack_slab resumed equals straight: ${file}"
      COMMAND ${CMAKE_COMMAND} -E compare_files ${CMAKE_CURRENT_BINARY_DIR}/pack_slab_test/${file} ${slab_split}/${file})
    set_tests_properties("example: pack_slab resumed equals straight: ${file}" PROPERTIES LABELS example
      FIXTURES_REQUIRED "slab_straight;slab_resumed")
  endforeach()
  # The laboratory with a UCS cylinder at 0.3 of the study's size (Phi 30 x 60 mm), mass-scaled 25 x.
  add_test(NAME "example: rock_laboratory, Table 2 rock, small specimens"
    COMMAND rock_laboratory --size small --density-scale 25
            --output ${CMAKE_CURRENT_BINARY_DIR}/rock_laboratory_test)
  set_tests_properties("example: rock_laboratory, Table 2 rock, small specimens" PROPERTIES LABELS example)
  # Two specimens on two threads (--specimens 2 --jobs 2) give seed 2 exactly as a run of seed 2 alone:
  # the curves agree byte for byte (quick settings: Phi 30 x 15 mm disc, 100 x mass scaling, 1 m/s).
  set(lab_quick --size small --disc-size 0.6 --porosity 0.46 --density-scale 100 --speed 1)
  set(lab_dir ${CMAKE_CURRENT_BINARY_DIR}/rock_laboratory_specimens)
  add_test(NAME "example: rock_laboratory, two specimens on two threads"
    COMMAND rock_laboratory ${lab_quick} --specimens 2 --jobs 2 --output ${lab_dir}/both)
  add_test(NAME "example: rock_laboratory, seed 2 alone"
    COMMAND rock_laboratory ${lab_quick} --seed 2 --output ${lab_dir}/alone)
  set_tests_properties("example: rock_laboratory, two specimens on two threads" "example: rock_laboratory, seed 2 alone"
    PROPERTIES LABELS example FIXTURES_SETUP lab_specimens)
  # Run again with --resume, seed 2's finished tests come from their checkpoints and write the same files.
  add_test(NAME "example: rock_laboratory, --resume takes finished tests from their checkpoints"
    COMMAND rock_laboratory ${lab_quick} --seed 2 --resume --output ${lab_dir}/alone)
  set_tests_properties("example: rock_laboratory, --resume takes finished tests from their checkpoints" PROPERTIES
    LABELS example FIXTURES_REQUIRED lab_specimens FIXTURES_SETUP lab_resumed
    PASS_REGULAR_EXPRESSION "resumed .*ucs.*\\(finished\\)" FAIL_REGULAR_EXPRESSION "starts afresh")
  add_test(NAME "example: rock_laboratory, a specimen's UCS curve does not depend on the others or the threads"
    COMMAND ${CMAKE_COMMAND} -E compare_files ${lab_dir}/both/table2/ucs_seed2/curve.csv
            ${lab_dir}/alone/table2/ucs/curve.csv)
  add_test(NAME "example: rock_laboratory, a specimen's Brazilian curve does not depend on the others or the threads"
    COMMAND ${CMAKE_COMMAND} -E compare_files ${lab_dir}/both/table2/brazilian_seed2/curve.csv
            ${lab_dir}/alone/table2/brazilian/curve.csv)
  add_test(NAME "example: rock_laboratory, most of a disc's breaks before its peak lie near the plates"
    COMMAND ${CMAKE_COMMAND} -DSUMMARY=${lab_dir}/alone/table2/brazilian/summary.json
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_plate_breaks.cmake)
  set_tests_properties("example: rock_laboratory, a specimen's UCS curve does not depend on the others or the threads"
    "example: rock_laboratory, a specimen's Brazilian curve does not depend on the others or the threads"
    "example: rock_laboratory, most of a disc's breaks before its peak lie near the plates"
    PROPERTIES LABELS example FIXTURES_REQUIRED "lab_specimens;lab_resumed")
  add_test(NAME "example: hydraulic_fracturing names a --size it does not know" COMMAND hydraulic_fracturing --size medium)
  set_tests_properties("example: hydraulic_fracturing names a --size it does not know" PROPERTIES LABELS example
    PASS_REGULAR_EXPRESSION "--size = 'medium' is not one of small, full")
  add_test(NAME "example: hydraulic_fracturing names a case file it cannot read" COMMAND hydraulic_fracturing no_such_case.json)
  set_tests_properties("example: hydraulic_fracturing names a case file it cannot read" PROPERTIES LABELS example
    PASS_REGULAR_EXPRESSION "no_such_case.json")
  # Hydraulic fracturing at the small size, as CI runs it: the single-hole case of the second rock at
  # sigma1 - sigma3 = 16 MPa (check_fracturing.cmake says what is checked).
  set(hf_dir ${CMAKE_CURRENT_BINARY_DIR}/hydraulic_fracturing_test)
  add_test(NAME "example: hydraulic_fracturing, single hole at 16 MPa, small"
    COMMAND hydraulic_fracturing --size small --output ${hf_dir} ${CMAKE_CURRENT_SOURCE_DIR}/inputs/single_hole_ds16.json)
  set_tests_properties("example: hydraulic_fracturing, single hole at 16 MPa, small" PROPERTIES LABELS example
    FIXTURES_SETUP hf_case)
  add_test(NAME "example: hydraulic_fracturing breaks down, D_r grows, the fracture runs along sigma1"
    COMMAND ${CMAKE_COMMAND} -DSUMMARY=${hf_dir}/small/single_hole_ds16/summary.json
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_fracturing.cmake)
  set_tests_properties("example: hydraulic_fracturing breaks down, D_r grows, the fracture runs along sigma1" PROPERTIES
    LABELS example FIXTURES_REQUIRED hf_case)
  # The same case in three pieces: stopped with a checkpoint in the confinement (0.2 ms) and in the
  # injection (0.45 ms), each time resumed: it writes the same series and pictures as the straight run.
  # A checkpoint written with other options is refused, and a finished case is left as it is.
  set(hf_split ${CMAKE_CURRENT_BINARY_DIR}/hydraulic_fracturing_split)
  set(hf_case_file ${CMAKE_CURRENT_SOURCE_DIR}/inputs/single_hole_ds16.json)
  add_test(NAME "example: hydraulic_fracturing, single hole at 16 MPa stopped while confining"
    COMMAND hydraulic_fracturing --output ${hf_split} --stop-at 2e-4 ${hf_case_file})
  set_tests_properties("example: hydraulic_fracturing, single hole at 16 MPa stopped while confining" PROPERTIES
    LABELS example FIXTURES_SETUP hf_piece1 PASS_REGULAR_EXPRESSION "stopped at t = 0.20[0-9]* ms \\(--stop-at\\)"
    FAIL_REGULAR_EXPRESSION "unstable|rror|cannot")
  add_test(NAME "example: hydraulic_fracturing refuses a checkpoint written with other options"
    COMMAND hydraulic_fracturing --output ${hf_split} --resume --sample-every 4e-6 ${hf_case_file})
  set_tests_properties("example: hydraulic_fracturing refuses a checkpoint written with other options" PROPERTIES
    LABELS example FIXTURES_REQUIRED hf_piece1 FIXTURES_SETUP hf_refused
    PASS_REGULAR_EXPRESSION "checkpoint.brck was written for another case file, --size or options")
  add_test(NAME "example: hydraulic_fracturing, single hole at 16 MPa resumed and stopped while injecting"
    COMMAND hydraulic_fracturing --output ${hf_split} --resume --stop-at 4.5e-4 ${hf_case_file})
  set_tests_properties("example: hydraulic_fracturing, single hole at 16 MPa resumed and stopped while injecting"
    PROPERTIES LABELS example FIXTURES_REQUIRED "hf_piece1;hf_refused" FIXTURES_SETUP hf_piece2
    PASS_REGULAR_EXPRESSION "resumed from .* \\(confining\\)" FAIL_REGULAR_EXPRESSION "unstable|rror|cannot")
  add_test(NAME "example: hydraulic_fracturing, single hole at 16 MPa resumed to its end"
    COMMAND hydraulic_fracturing --output ${hf_split} --resume ${hf_case_file})
  set_tests_properties("example: hydraulic_fracturing, single hole at 16 MPa resumed to its end" PROPERTIES
    LABELS example FIXTURES_REQUIRED hf_piece2 FIXTURES_SETUP hf_resumed
    PASS_REGULAR_EXPRESSION "resumed from .* \\(injecting\\)" FAIL_REGULAR_EXPRESSION "unstable|rror|cannot")
  add_test(NAME "example: hydraulic_fracturing, --resume leaves a finished case as it is"
    COMMAND hydraulic_fracturing --output ${hf_split} --resume ${hf_case_file})
  set_tests_properties("example: hydraulic_fracturing, --resume leaves a finished case as it is" PROPERTIES
    LABELS example FIXTURES_REQUIRED hf_resumed FIXTURES_SETUP hf_finished PASS_REGULAR_EXPRESSION "finished already"
    FAIL_REGULAR_EXPRESSION "resumed from|runs from the start")
  add_test(NAME "example: hydraulic_fracturing resumed in pieces equals straight: summary.json but its wall time"
    COMMAND ${CMAKE_COMMAND} -DSTRAIGHT=${hf_dir}/small/single_hole_ds16/summary.json
            -DRESUMED=${hf_split}/small/single_hole_ds16/summary.json -P ${CMAKE_CURRENT_SOURCE_DIR}/check_same_summary.cmake)
  set_tests_properties("example: hydraulic_fracturing resumed in pieces equals straight: summary.json but its wall time"
    PROPERTIES LABELS example FIXTURES_REQUIRED "hf_case;hf_finished")
  add_test(NAME "example: hydraulic_fracturing resumed in pieces equals straight: every frame of slab.pvd"
    COMMAND ${CMAKE_COMMAND} -DSTRAIGHT=${hf_dir}/small/single_hole_ds16 -DRESUMED=${hf_split}/small/single_hole_ds16
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_same_frames.cmake)
  set_tests_properties("example: hydraulic_fracturing resumed in pieces equals straight: every frame of slab.pvd"
    PROPERTIES LABELS example FIXTURES_REQUIRED "hf_case;hf_finished")
  foreach(file pressure.csv fluid.csv pressure.png damage.png fracture_03.png fracture_sequence.png slab.pvd)
    add_test(NAME "example: hydraulic_fracturing resumed in pieces equals straight: ${file}"
      COMMAND ${CMAKE_COMMAND} -E compare_files ${hf_dir}/small/single_hole_ds16/${file}
              ${hf_split}/small/single_hole_ds16/${file})
    set_tests_properties("example: hydraulic_fracturing resumed in pieces equals straight: ${file}" PROPERTIES
      LABELS example FIXTURES_REQUIRED "hf_case;hf_finished")
  endforeach()
  # The breakdown pressure falls with the stress difference as Hubbert-Willis says (slope -1 MPa per MPa
  # within 25 %), each case falling by at least 30 % after its peak: the single hole under 0 and 16 MPa
  # (check_breakdown_trend.cmake).
  add_test(NAME "example: hydraulic_fracturing, single hole at 0 MPa, small"
    COMMAND hydraulic_fracturing --size small --output ${hf_dir} ${CMAKE_CURRENT_SOURCE_DIR}/inputs/single_hole_ds00.json)
  set_tests_properties("example: hydraulic_fracturing, single hole at 0 MPa, small" PROPERTIES LABELS example
    FIXTURES_SETUP hf_isotropic)
  add_test(NAME "example: hydraulic_fracturing's breakdown falls with the stress difference as Hubbert-Willis's"
    COMMAND ${CMAKE_COMMAND} -DLOW=${hf_dir}/small/single_hole_ds00/summary.json
            -DHIGH=${hf_dir}/small/single_hole_ds16/summary.json -P ${CMAKE_CURRENT_SOURCE_DIR}/check_breakdown_trend.cmake)
  set_tests_properties("example: hydraulic_fracturing's breakdown falls with the stress difference as Hubbert-Willis's"
    PROPERTIES LABELS example FIXTURES_REQUIRED "hf_case;hf_isotropic")
  # Under 16 MPa the fractures lie closer to sigma1 than under none: the two-hole pair of the study's
  # Fig. 13 (azimuth 45 degrees, 40 mm of rock between the holes).
  foreach(ds 00 16)
    add_test(NAME "example: hydraulic_fracturing, two holes at ${ds} MPa, small"
      COMMAND hydraulic_fracturing --size small --output ${hf_dir} ${CMAKE_CURRENT_SOURCE_DIR}/inputs/two_hole_ds${ds}.json)
    set_tests_properties("example: hydraulic_fracturing, two holes at ${ds} MPa, small" PROPERTIES LABELS example
      FIXTURES_SETUP hf_pair)
  endforeach()
  add_test(NAME "example: hydraulic_fracturing, fractures closer to sigma1 under 16 MPa than under none"
    COMMAND ${CMAKE_COMMAND} -DISOTROPIC=${hf_dir}/small/two_hole_ds00/summary.json
            -DDEVIATORIC=${hf_dir}/small/two_hole_ds16/summary.json -P ${CMAKE_CURRENT_SOURCE_DIR}/check_fracture_turn.cmake)
  set_tests_properties("example: hydraulic_fracturing, fractures closer to sigma1 under 16 MPa than under none" PROPERTIES
    LABELS example FIXTURES_REQUIRED hf_pair)
endif()
