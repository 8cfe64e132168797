# A program outside the project that uses an installed visgrasp through find_package (as OMPL's
# tests/cmake_export): staged and run by the consumer test (tests/cmake_export/run.cmake).
cmake_minimum_required(VERSION 3.25)
project(visgrasp_consumer LANGUAGES CXX)
find_package(visgrasp 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE visgrasp::visgrasp)
