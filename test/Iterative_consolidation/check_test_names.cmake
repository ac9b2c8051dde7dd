# catch_discover_tests() cuts a test name at ';' (a CMake list separator): the CTest entry then names
# no Catch test, and a Catch run whose filter matches nothing passes. This check keeps every
# TEST_CASE name free of ';'. Argument: -DDIR= (the test sources).
file(GLOB sources "${DIR}/test_*.cpp")
set(bad "")
foreach(source ${sources})
  file(STRINGS "${source}" lines REGEX "TEST_CASE\\(\"[^\"]*;")
  if(lines)
    list(APPEND bad "${source}")
  endif()
endforeach()
if(bad)
  message(FATAL_ERROR "TEST_CASE names with ';' in: ${bad}")
endif()
message(STATUS "test names are safe for CTest")
