// The single Catch2 main of the test binary; every test_*.cpp adds its cases to it.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
