# impsph_bench: Google Benchmark suite (bench/README.md). Never run by ctest: timings are no tests.
find_package(benchmark REQUIRED)

add_executable(impsph_bench main.cpp bench_cells.cpp bench_sweep.cpp bench_peak.cpp)
impsph_add_simd_sources(impsph_bench peak_simd.cpp)  # the peak-FMA loop, once per arch
target_link_libraries(impsph_bench PRIVATE impsph::kernels benchmark::benchmark)

# The IMP and whole-step benchmarks need the driver's integrators.
if(TARGET impsph_driver)
  target_sources(impsph_bench PRIVATE bench_imp.cpp bench_precond.cpp)
  target_link_libraries(impsph_bench PRIVATE impsph_driver)
  target_compile_definitions(impsph_bench PRIVATE IMPSPH_BENCH_DRIVER=1)
endif()

# Callgrind client requests bracket the timed loops for `tools/bench.py instructions`; they are
# a few no-op instructions outside valgrind.
include(CheckIncludeFileCXX)
check_include_file_cxx(valgrind/callgrind.h IMPSPH_HAVE_CALLGRIND_H)
if(IMPSPH_HAVE_CALLGRIND_H)
  target_compile_definitions(impsph_bench PRIVATE IMPSPH_BENCH_CALLGRIND=1)
endif()

# The IMP iterations under mpirun (bench_mpi.cpp): rank 0 reports, halo counters.
if(TARGET impsph_driver AND IMPSPH_MPI)
  add_executable(impsph_bench_mpi bench_mpi.cpp)
  target_link_libraries(impsph_bench_mpi PRIVATE impsph_driver benchmark::benchmark)
endif()
