cmake_minimum_required(VERSION 3.16)
project(IterativeConsolidation VERSION 0.1.0 LANGUAGES CXX)

# Top-level detection: tests, examples and benchmarks are ON only when this is the main project,
# so that add_subdirectory() or FetchContent users get the INTERFACE target alone.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(ICON_IS_TOP_LEVEL ON)
else()
  set(ICON_IS_TOP_LEVEL OFF)
endif()

option(ICON_BUILD_TESTS "Build the Catch2 test suite" ${ICON_IS_TOP_LEVEL})
option(ICON_BUILD_EXAMPLES "Build the examples and the consolidate tool" ${ICON_IS_TOP_LEVEL})
option(ICON_BUILD_BENCHMARKS "Build the side-by-side benchmarks against CGAL" ${ICON_IS_TOP_LEVEL})
# The consolidate command-line tool is built with the examples; by default `cmake --install` then
# installs it (to CMAKE_INSTALL_BINDIR) with the package. Off (and not settable) without the examples.
include(CMakeDependentOption)
cmake_dependent_option(ICON_INSTALL_TOOLS "Install the consolidate command-line tool with the package" ON
                       "ICON_BUILD_EXAMPLES" OFF)

# Contributors' memory and undefined-behaviour check of the whole suite (scripts/test-sanitizers.sh).
option(ICON_SANITIZE "Build tests and examples with AddressSanitizer + UBSan (-O1 -g)" OFF)
if(ICON_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

if(ICON_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(cmake/IconDependencies.cmake)

add_library(IterativeConsolidation INTERFACE)
add_library(IterativeConsolidation::IterativeConsolidation ALIAS IterativeConsolidation)
target_compile_features(IterativeConsolidation INTERFACE cxx_std_17)
target_include_directories(IterativeConsolidation INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(IterativeConsolidation INTERFACE
  CGAL::CGAL CGAL::Eigen3_support CGAL::TBB_support)

# ---------------------------------------------------------------- install + relocatable package
include(CMakePackageConfigHelpers)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS IterativeConsolidation EXPORT IterativeConsolidationTargets)
set(ICON_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/IterativeConsolidation)
install(EXPORT IterativeConsolidationTargets
  NAMESPACE IterativeConsolidation:: DESTINATION ${ICON_CMAKE_DIR})
configure_package_config_file(cmake/IterativeConsolidationConfig.cmake.in
  ${PROJECT_BINARY_DIR}/IterativeConsolidationConfig.cmake INSTALL_DESTINATION ${ICON_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/IterativeConsolidationConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES
  ${PROJECT_BINARY_DIR}/IterativeConsolidationConfig.cmake
  ${PROJECT_BINARY_DIR}/IterativeConsolidationConfigVersion.cmake
  cmake/IconDependencies.cmake
  DESTINATION ${ICON_CMAKE_DIR})

# ---------------------------------------------------------------- CGAL's data set (libcgal-demo)
# The development meshes and real scans ship as data.tar.gz in libcgal-dev's doc folder. Tests and
# examples that need them look in ICON_DATA_DIR and skip, saying so, when the package is absent.
set(ICON_CGAL_DATA_ARCHIVE "/usr/share/doc/libcgal-dev/data.tar.gz" CACHE FILEPATH "CGAL data archive")
set(ICON_DATA_DIR "${PROJECT_BINARY_DIR}/cgal_data")
if(ICON_IS_TOP_LEVEL AND EXISTS "${ICON_CGAL_DATA_ARCHIVE}" AND NOT EXISTS "${ICON_DATA_DIR}/data/meshes/cow.off")
  file(MAKE_DIRECTORY "${ICON_DATA_DIR}")
  execute_process(COMMAND ${CMAKE_COMMAND} -E tar xzf "${ICON_CGAL_DATA_ARCHIVE}"
      data/meshes/cow.off data/meshes/bear.off data/meshes/triceratops.off data/meshes/homer.off
      data/meshes/elk.off data/meshes/knot1.off data/meshes/diplodocus.off data/meshes/fandisk.off
      data/points_3/kitten.xyz data/points_3/oni.pwn data/points_3/hippo1.ply
      data/points_3/sphere_20k.xyz data/points_3/sphere_20k_normal.xyz
    WORKING_DIRECTORY "${ICON_DATA_DIR}" RESULT_VARIABLE _icon_tar_rc)
  if(NOT _icon_tar_rc EQUAL 0)
    message(WARNING "Could not extract ${ICON_CGAL_DATA_ARCHIVE}: data-based tests will be skipped")
  endif()
endif()

# Evaluation support (evaluation/support: seeded analytic shapes, the simulated scanner, metrics
# against ground truth), shared by the tests, the examples and the benchmarks; not installed.
if(ICON_BUILD_TESTS OR ICON_BUILD_EXAMPLES OR ICON_BUILD_BENCHMARKS)
  add_library(icon_evaluation INTERFACE)
  target_include_directories(icon_evaluation INTERFACE ${PROJECT_SOURCE_DIR}/evaluation)
  target_link_libraries(icon_evaluation INTERFACE IterativeConsolidation::IterativeConsolidation)
endif()

if(ICON_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test/Iterative_consolidation)
endif()
if(ICON_BUILD_EXAMPLES)
  add_subdirectory(examples/Iterative_consolidation)
  add_subdirectory(tools)
endif()
if(ICON_BUILD_BENCHMARKS)
  add_subdirectory(benchmark/Iterative_consolidation)
endif()
