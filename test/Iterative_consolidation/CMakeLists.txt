# One test binary (CGAL headers are heavy: every extra binary costs a full compile), one
# translation unit per header under test, mirrored names: test_<header>.cpp.
find_package(Catch2 2.13 REQUIRED)
include(Catch)

file(GLOB ICON_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# A build for a second CGAL version (scripts/test-cgal6.sh) compiles a subset: the tests of the
# CGAL-facing code (named parameters, property maps, IO, the simulated scanner's AABB tree, CGAL
# oracles) and test_conventions.cpp, which instantiates every public function. Names without the
# test_ prefix, e.g. -DICON_TEST_SUBSET="io;conventions". Empty: every test.
set(ICON_TEST_SUBSET "" CACHE STRING "Build only these test files (names without test_ and .cpp); empty: all")
if(ICON_TEST_SUBSET)
  set(_subset "")
  foreach(name ${ICON_TEST_SUBSET})
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.cpp)
      message(FATAL_ERROR "ICON_TEST_SUBSET: no test_${name}.cpp")
    endif()
    list(APPEND _subset ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.cpp)
  endforeach()
  set(ICON_TEST_SOURCES ${_subset})
endif()
add_executable(icon_tests catch_main.cpp ${ICON_TEST_SOURCES})
target_link_libraries(icon_tests PRIVATE IterativeConsolidation::IterativeConsolidation icon_evaluation Catch2::Catch2)
target_include_directories(icon_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(icon_tests PRIVATE ICON_DATA_DIR="${ICON_DATA_DIR}/data"
  ICON_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_options(icon_tests PRIVATE -Wall -Wextra)
catch_discover_tests(icon_tests PROPERTIES TIMEOUT 900)

# Every TEST_CASE is one CTest entry (no ';' in names, which would cut them).
add_test(NAME test_names_are_ctest_safe
  COMMAND ${CMAKE_COMMAND} -DDIR=${CMAKE_CURRENT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_test_names.cmake)

# The installed package must be usable from a fresh consumer project.
add_test(NAME consumer_project_against_installed_prefix
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_check
    -DCGAL_DIR=${CGAL_DIR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/check_installed_package.cmake)
set_tests_properties(consumer_project_against_installed_prefix PROPERTIES TIMEOUT 900)

# The umbrella header includes every public header.
add_test(NAME umbrella_header_includes_every_public_header
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
    -P ${CMAKE_CURRENT_SOURCE_DIR}/check_umbrella_header.cmake)

# The README's example is the file that the suite builds and runs.
add_test(NAME readme_example_in_sync
  COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md
    -DEXAMPLE=${PROJECT_SOURCE_DIR}/examples/Iterative_consolidation/readme_example.cpp
    -P ${CMAKE_CURRENT_SOURCE_DIR}/check_readme_example.cmake)
