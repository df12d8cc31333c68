# A host code that embeds impsph through its installed package (built by the test suite).
cmake_minimum_required(VERSION 3.20)
project(impsph_consumer LANGUAGES CXX)
find_package(impsph 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE impsph::kernels)
