# Helper programs of the manual (not installed, not tests): render_points draws point sets to PNG.
find_package(ZLIB REQUIRED)
add_executable(render_points render_points.cpp)
target_link_libraries(render_points PRIVATE IterativeConsolidation::IterativeConsolidation ZLIB::ZLIB)

# consolidate: the command-line front end of ICon::iterative_consolidation (installed with the
# package unless ICON_INSTALL_TOOLS is OFF).
add_executable(consolidate consolidate.cpp)
target_link_libraries(consolidate PRIVATE IterativeConsolidation::IterativeConsolidation)
if(ICON_INSTALL_TOOLS)
  install(TARGETS consolidate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(ICON_BUILD_TESTS)
  # Runs it on a small generated file and on bad inputs: exit codes, and no output left on failure.
  add_test(NAME consolidate_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_consolidate_cli.sh $<TARGET_FILE:consolidate>
      ${CMAKE_CURRENT_BINARY_DIR}/consolidate_cli_check)
  set_tests_properties(consolidate_cli PROPERTIES TIMEOUT 600)
endif()
