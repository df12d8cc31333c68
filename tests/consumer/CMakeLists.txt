# A host code that embeds impsph through its installed package (built by the test suite): the
# library's operators, and its own kernel and evaluator through the dispatched SIMD sweep; with
# impsph::mpi (a package built with MPI), a distributed host code using Halo and Distributor.
cmake_minimum_required(VERSION 3.20)
project(impsph_consumer LANGUAGES CXX)
find_package(impsph 0.1 REQUIRED)
add_executable(consumer main.cpp)
impsph_add_simd_sources(consumer density_simd.cpp)
target_link_libraries(consumer PRIVATE impsph::kernels)
if(TARGET impsph::mpi)
  add_executable(consumer_mpi mpi_main.cpp)
  target_link_libraries(consumer_mpi PRIVATE impsph::mpi)
endif()
