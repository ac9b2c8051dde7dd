# A user's project: finds the installed package and links its target, nothing else.
cmake_minimum_required(VERSION 3.16)
project(icon_consumer LANGUAGES CXX)
find_package(IterativeConsolidation CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE IterativeConsolidation::IterativeConsolidation)
