# The README shows examples/Iterative_consolidation/readme_example.cpp verbatim (that file is built
# and run by the test suite); this check fails when the two drift apart.
# Arguments: -DREADME= -DEXAMPLE=
file(READ "${README}" readme)
file(READ "${EXAMPLE}" example)
set(marker "<!-- examples/Iterative_consolidation/readme_example.cpp -->\n```cpp\n")
string(FIND "${readme}" "${marker}" begin)
if(begin EQUAL -1)
  message(FATAL_ERROR "README.md has no block marked ${marker}")
endif()
string(LENGTH "${marker}" marker_length)
math(EXPR begin "${begin} + ${marker_length}")
string(SUBSTRING "${readme}" ${begin} -1 rest)
string(FIND "${rest}" "```" end)
string(SUBSTRING "${rest}" 0 ${end} shown)
if(NOT shown STREQUAL example)
  message(FATAL_ERROR "README.md's example differs from ${EXAMPLE}: copy the file into the README")
endif()
message(STATUS "README example in sync")
