# cmake -DSTRAIGHT=<case folder> -DRESUMED=<case folder> -P check_same_frames.cmake
# A case run straight and the same case stopped and resumed write the same frames of its series
# (slab_*.vtu, slab_*.vti), as many and each to the last byte; the last frame is the one written at the
# end, after the resume.
file(GLOB straight RELATIVE "${STRAIGHT}" "${STRAIGHT}/slab_*.vt[ui]")
file(GLOB resumed RELATIVE "${RESUMED}" "${RESUMED}/slab_*.vt[ui]")
list(SORT straight)
list(SORT resumed)
list(LENGTH straight n)
if(n EQUAL 0)
  message(FATAL_ERROR "no frames (slab_*.vtu, slab_*.vti) in ${STRAIGHT}")
endif()
if(NOT straight STREQUAL resumed)
  message(FATAL_ERROR "the straight run wrote ${straight}, the resumed one ${resumed}")
endif()
foreach(f IN LISTS straight)
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files "${STRAIGHT}/${f}" "${RESUMED}/${f}" RESULT_VARIABLE differ)
  if(differ)
    message(SEND_ERROR "${f} differs")
  endif()
endforeach()
message(STATUS "${n} frames, the same in both runs")
