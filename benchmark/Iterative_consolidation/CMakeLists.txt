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
