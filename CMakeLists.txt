cmake_minimum_required(VERSION 3.20)
project(impsph VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(IMPSPH_NATIVE "Compile everything for this machine (-march=native); the default build is portable and dispatches SIMD kernels at run time" OFF)
option(IMPSPH_BUILD_DRIVER "Build the impsph command-line driver" ON)
option(IMPSPH_BUILD_TESTS "Build the test suite" ON)
option(IMPSPH_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
set(IMPSPH_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")

include(GNUInstallDirs)  # before any target uses CMAKE_INSTALL_* (a first configure has no cache)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(impsphXsimd)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# The distributed-memory path (impsph::mpi, and the driver under mpirun): on when MPI is found.
find_package(MPI QUIET COMPONENTS CXX)
option(IMPSPH_MPI "Build the MPI domain decomposition (impsph::mpi and the driver's distributed runs)" ${MPI_CXX_FOUND})
if(IMPSPH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()

if(IMPSPH_NATIVE)
  add_compile_options(-march=native)
endif()
if(IMPSPH_SANITIZE)
  add_compile_options(-fsanitize=${IMPSPH_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${IMPSPH_SANITIZE})
endif()
add_compile_options(-Wall -Wextra)
# GCC fuses a * b + c into an FMA wherever it sees fit (its default for C++ too), so the last bits
# of a run depended on the optimisation level and on inlining (Release and the sanitizer build
# differed). The kernels call fma explicitly where they want one; nothing else is fused.
add_compile_options(-ffp-contract=off)
# sqrt must set errno for a negative argument unless told otherwise, which keeps every loop with
# a square root from vectorising. impsph never reads errno; the values are the same.
add_compile_options(-fno-math-errno)

add_subdirectory(kernels)
if(IMPSPH_BUILD_DRIVER)
  add_subdirectory(driver)
endif()
if(IMPSPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(python)
if(IMPSPH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# Package export: find_package(impsph) + impsph::kernels from an install prefix.
include(CMakePackageConfigHelpers)
install(EXPORT impsphTargets NAMESPACE impsph:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/impsph COMPONENT kernels)
configure_package_config_file(cmake/impsphConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/impsphConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/impsph)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/impsphConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/impsphConfig.cmake
              cmake/impsphXsimd.cmake
              cmake/impsphSimd.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/impsphConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/impsph COMPONENT kernels)
