# PCL's pipeline beside ours (see ../CMakeLists.txt: added only when PCL is found).
add_executable(bench_pcl bench_pcl.cpp)
target_include_directories(bench_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(bench_pcl PRIVATE ${PCL_DEFINITIONS} NDEBUG ICON_DATA_DIR="${ICON_DATA_DIR}/data")
target_link_libraries(bench_pcl PRIVATE IterativeConsolidation::IterativeConsolidation icon_evaluation ${PCL_LIBRARIES})
target_include_directories(bench_pcl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
# Release flags whatever CMAKE_BUILD_TYPE is (as the other benchmarks).
target_compile_options(bench_pcl PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang,AppleClang>:-O3>)
