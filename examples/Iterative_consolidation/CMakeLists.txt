# Every example is a complete program used verbatim by the manual; each is built and, when the
# tests are enabled, run by CTest with no argument (it then generates its input, or reads one of
# the files of CGAL's data set).
file(GLOB ICON_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${ICON_EXAMPLE_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE IterativeConsolidation::IterativeConsolidation)
  # The demo and the shape-modelling examples use the evaluation support (scanner, shapes, metrics).
  target_link_libraries(${name} PRIVATE icon_evaluation)
  target_compile_definitions(${name} PRIVATE ICON_DATA_DIR="${ICON_DATA_DIR}/data")
  # readme_example takes the scan as its argument (the README's code must compile in a user's
  # project, where ICON_DATA_DIR does not exist): the suite gives it CGAL's kitten scan.
  if(ICON_BUILD_TESTS)
    if(name STREQUAL "readme_example")
      add_test(NAME example_${name} COMMAND ${name} "${ICON_DATA_DIR}/data/points_3/kitten.xyz")
    else()
      add_test(NAME example_${name} COMMAND ${name})
    endif()
    set_tests_properties(example_${name} PROPERTIES TIMEOUT 600)
    # A bad spacing factor is refused before anything is read or written.
    if(name STREQUAL "consolidate_and_reconstruct")
      add_test(NAME example_${name}_refuses_a_bad_spacing_factor
               COMMAND ${name} "${ICON_DATA_DIR}/data/points_3/kitten.xyz" refused_poisson.off 0)
      set_tests_properties(example_${name}_refuses_a_bad_spacing_factor PROPERTIES
        PASS_REGULAR_EXPRESSION "SPACING_FACTOR must be a number of at least")
    endif()
    # The demo's table must show a sane result, not only run: normals outward (>= 95%) before and
    # after the consolidation, then completeness higher and outliers fewer than the scan's.
    if(name STREQUAL "consolidation_demo")
      set_tests_properties(example_${name} PROPERTIES PASS_REGULAR_EXPRESSION
        "normals oriented outward +(9[5-9]|100)\\.[0-9]+ % +(9[5-9]|100)\\.[0-9]+ %.*consolidation check: completeness higher, outliers fewer")
    endif()
  endif()
endforeach()
