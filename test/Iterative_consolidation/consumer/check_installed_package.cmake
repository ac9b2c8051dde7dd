# Installs the package into a temporary prefix, moves the prefix elsewhere (the package must be
# relocatable), then configures, builds and runs a consumer project against it.
# Arguments: -DSOURCE_DIR= -DCONSUMER_DIR= -DWORK_DIR= [-DCGAL_DIR=] (the CGAL the suite was built
# with: the consumer then uses it too, e.g. CGAL 6.0 in scripts/test-cgal6.sh)
set(cgal_dir_arg "")
if(CGAL_DIR)
  set(cgal_dir_arg "-DCGAL_DIR=${CGAL_DIR}")
endif()
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

function(run_step)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "step failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()

run_step(${CMAKE_COMMAND} -S "${SOURCE_DIR}" -B "${WORK_DIR}/package-build"
  -DICON_BUILD_TESTS=OFF -DICON_BUILD_EXAMPLES=OFF -DICON_BUILD_BENCHMARKS=OFF
  -DCMAKE_INSTALL_PREFIX=${WORK_DIR}/prefix ${cgal_dir_arg})
run_step(${CMAKE_COMMAND} --install "${WORK_DIR}/package-build")
file(RENAME "${WORK_DIR}/prefix" "${WORK_DIR}/moved-prefix")
run_step(${CMAKE_COMMAND} -S "${CONSUMER_DIR}" -B "${WORK_DIR}/consumer-build"
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${WORK_DIR}/moved-prefix ${cgal_dir_arg})
run_step(${CMAKE_COMMAND} --build "${WORK_DIR}/consumer-build")
run_step("${WORK_DIR}/consumer-build/consumer")
