# Helper programs of the manual (not installed, not tests): render_points draws point sets to PNG.
find_package(ZLIB REQUIRED)
add_executable(render_points render_points.cpp)
target_link_libraries(render_points PRIVATE IterativeConsolidation::IterativeConsolidation ZLIB::ZLIB)
