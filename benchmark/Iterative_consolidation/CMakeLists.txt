# Side-by-side timings against CGAL: one executable per bench_*.cpp, always optimised (timings of a
# Debug build mean nothing), never part of the pass/fail tests. Results go in
# doc/Iterative_consolidation/benchmarks.md.
file(GLOB ICON_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${ICON_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE IterativeConsolidation::IterativeConsolidation icon_evaluation)
  # Release flags whatever CMAKE_BUILD_TYPE is.
  target_compile_options(${name} PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-O3>)
  target_compile_definitions(${name} PRIVATE NDEBUG)
endforeach()
# bench_consolidation scans a mesh of CGAL's data set when it is there (else a generated torus).
if(TARGET bench_consolidation)
  target_compile_definitions(bench_consolidation PRIVATE ICON_DATA_DIR="${ICON_DATA_DIR}/data")
endif()

# PCL's cleaning + MLS pipeline beside ours (issue 12's fifth method; pcl/bench_pcl.cpp), built only
# when PCL is found (Debian: libpcl-dev, scripts/bench-pcl.sh). PCL is never a dependency of the
# library, its tests or CI. PCL's CMake config looks for VTK, whose Debian 12 config breaks the
# generate step of this C++-only project: VTK is disabled around find_package(PCL) (the components
# used need no VTK).
option(ICON_BENCHMARK_PCL "Build the PCL comparison benchmark (pcl/) when PCL is found" ON)
if(ICON_BENCHMARK_PCL)
  set(_icon_disable_vtk "${CMAKE_DISABLE_FIND_PACKAGE_VTK}")
  set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
  find_package(PCL QUIET COMPONENTS common kdtree search filters surface)
  set(CMAKE_DISABLE_FIND_PACKAGE_VTK "${_icon_disable_vtk}")
  if(PCL_FOUND)
    message(STATUS "PCL ${PCL_VERSION} found: building bench_pcl")
    add_subdirectory(pcl)
  else()
    message(STATUS "PCL not found: bench_pcl not built (scripts/bench-pcl.sh installs libpcl-dev)")
  endif()
endif()
