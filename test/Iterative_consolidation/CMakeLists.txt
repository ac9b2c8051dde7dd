# One test binary (CGAL headers are heavy: every extra binary costs a full compile), one test file
# per header under test, mirrored names: test_<header>.cpp (compiled in unity groups, below).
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
# Unity build (CI time): the test files of one module share most of their template instantiations
# (the same operators on the same point types), which each file would otherwise compile and
# optimise again: 540 s of CPU for the 28 files in these five groups, against 1237 s for 27 of them
# one by one (doc/Iterative_consolidation/testing.md, "Build time"). Each test file keeps its own
# namespace so that files combine; a file in no group below is compiled on its own.
# -DICON_TEST_UNITY=OFF compiles every file on its own (faster rebuilds while editing one test).
option(ICON_TEST_UNITY "Compile the test files of a module together (unity build)" ON)
if(ICON_TEST_UNITY)
  # name:file,file,... (file names without test_ and .cpp)
  set(_icon_test_groups
    "driver:iterative_consolidation,consolidation_end_to_end"
    "cleaning:remove_outliers_by_mean_shift,remove_points_far_from_reference,upsample_point_set,select_upsampled_points"
    "normals:normals,wlop,apss_project,apss_repulse,conventions,parallel"
    "modelling:deform_points,insert_points_after_deformation,compute_deformation_scale,build_insertion_table,make_deformation_roles,select_points_in_polygon,select_points_in_ball,pick_point"
    "foundations:io,support,named_parameters,point_range,neighbor_search,spacing,validation,memory")
  foreach(group ${_icon_test_groups})
    string(REPLACE ":" ";" _parts "${group}")
    string(REPLACE "," ";" _parts "${_parts}")
    list(GET _parts 0 _name)
    list(REMOVE_AT _parts 0)
    foreach(stem ${_parts})
      set(_file ${CMAKE_CURRENT_SOURCE_DIR}/test_${stem}.cpp)
      if(NOT EXISTS ${_file})
        message(FATAL_ERROR "ICON_TEST_UNITY: group ${_name} names test_${stem}.cpp, which does not exist")
      endif()
      set_source_files_properties(${_file} PROPERTIES UNITY_GROUP ${_name})
    endforeach()
  endforeach()
  set_target_properties(icon_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
endif()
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
