# impsph::kernels: particle storage, cell list, skew-adjoint operators.
add_library(kernels
  src/cell_list.cpp
  src/operators.cpp)
add_library(impsph::kernels ALIAS kernels)
set_target_properties(kernels PROPERTIES OUTPUT_NAME impsph_kernels EXPORT_NAME kernels)

# SIMD sweeps and the cluster list's candidate test: translation units compiled once per arch,
# each with that arch's flags (impsph_add_simd_sources, cmake/impsphSimd.cmake, also exported for
# host codes); operators.cpp picks one at run time, so the default build runs anywhere and still uses AVX-512 where the CPU
# has it.
include(impsphSimd)
impsph_add_simd_sources(kernels src/sweep_instances.cpp src/cluster_scan.cpp)
target_include_directories(kernels PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

target_include_directories(kernels PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kernels PUBLIC xsimd OpenMP::OpenMP_CXX)
target_compile_features(kernels PUBLIC cxx_std_17)

install(TARGETS kernels EXPORT impsphTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT kernels
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT kernels)
install(DIRECTORY include/impsph DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT kernels
        PATTERN mpi EXCLUDE PATTERN mpi.hpp EXCLUDE)

# impsph::mpi: halo exchange, migration, the RCB partition and rank-order reductions for host codes
# that own their arrays (header-only; impsph::kernels itself stays free of MPI).
if(IMPSPH_MPI)
  add_library(kernels_mpi INTERFACE)
  add_library(impsph::mpi ALIAS kernels_mpi)
  set_target_properties(kernels_mpi PROPERTIES EXPORT_NAME mpi)
  target_link_libraries(kernels_mpi INTERFACE kernels MPI::MPI_CXX)
  install(TARGETS kernels_mpi EXPORT impsphTargets COMPONENT kernels)
  install(DIRECTORY include/impsph/mpi DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/impsph COMPONENT kernels)
  install(FILES include/impsph/mpi.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/impsph COMPONENT kernels)
endif()
