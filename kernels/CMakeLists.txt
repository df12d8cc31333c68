# impsph::kernels: particle storage, cell list, skew-adjoint operators.
add_library(kernels
  src/cell_list.cpp
  src/operators.cpp)
add_library(impsph::kernels ALIAS kernels)
set_target_properties(kernels PROPERTIES OUTPUT_NAME impsph_kernels EXPORT_NAME kernels)

# SIMD sweeps: one translation unit per arch, each with that arch's flags; operators.cpp picks one
# at run time, so the default build runs anywhere and still uses AVX-512 where the CPU has it.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(IMPSPH_SIMD_X86 1)
  target_sources(kernels PRIVATE src/sweep_avx512.cpp src/sweep_avx2.cpp src/sweep_sse2.cpp)
  # GCC 12's AVX-512 intrinsic headers trip -W(maybe-)uninitialized inside xsimd.
  set_source_files_properties(src/sweep_avx512.cpp PROPERTIES COMPILE_OPTIONS
    "-mavx512f;-mavx512cd;-mavx512dq;-mavx512bw;-mavx2;-mfma;-Wno-maybe-uninitialized;-Wno-uninitialized")
  set_source_files_properties(src/sweep_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
else()
  set(IMPSPH_SIMD_X86 0)
  target_sources(kernels PRIVATE src/sweep_generic.cpp)
endif()
target_compile_definitions(kernels PRIVATE IMPSPH_SIMD_X86=${IMPSPH_SIMD_X86})

target_include_directories(kernels PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kernels PUBLIC xsimd OpenMP::OpenMP_CXX)
target_compile_features(kernels PUBLIC cxx_std_17)

install(TARGETS kernels EXPORT impsphTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT kernels
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT kernels)
install(DIRECTORY include/impsph DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT kernels)
