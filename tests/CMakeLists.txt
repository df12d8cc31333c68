find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(kernel_tests test_kernel.cpp test_cell_list.cpp test_operators.cpp)
target_link_libraries(kernel_tests PRIVATE impsph::kernels GTest::gtest GTest::gtest_main)
# ctest -j runs several OpenMP processes on few cores: spinning threads would starve each other.
set(IMPSPH_TEST_ENV "OMP_WAIT_POLICY=PASSIVE")
gtest_discover_tests(kernel_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${IMPSPH_TEST_ENV}")

# The installed package works for a host code: find_package(impsph) + impsph::kernels.
add_test(NAME InstalledPackage.ConsumerBuildsAndRuns
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -DMPIEXEC=${MPIEXEC_EXECUTABLE}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
# The distributed consumer runs under mpirun as root in CI.
set_tests_properties(InstalledPackage.ConsumerBuildsAndRuns PROPERTIES
                     ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_WAIT_POLICY=PASSIVE")

if(TARGET impsph_driver)
  add_executable(driver_tests test_eos.cpp test_integrators.cpp test_anderson.cpp test_cli.cpp test_reliability.cpp
                              test_golden.cpp test_solvers.cpp test_step_control.cpp test_run_files.cpp
                              test_periodic.cpp test_scenes.cpp test_selection.cpp test_preconditioner.cpp)
  target_link_libraries(driver_tests PRIVATE impsph_driver GTest::gtest GTest::gtest_main)
  target_compile_definitions(driver_tests PRIVATE IMPSPH_EXE="$<TARGET_FILE:impsph>"
                                                 IMPSPH_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
                                                 IMPSPH_FIXTURE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
                                                 IMPSPH_GOLDEN_BUILD=$<NOT:$<BOOL:${IMPSPH_NATIVE}>>)
  add_dependencies(driver_tests impsph)
  # Discovered when ctest runs: the golden cases are read from tests/golden/cases.txt.
  gtest_discover_tests(driver_tests DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES ENVIRONMENT "${IMPSPH_TEST_ENV}")
endif()

add_subdirectory(tools)

# Distributed runs under mpirun -np 1, 2 and 3 (tests/mpi/test_ranks.py): agreement across rank
# counts, restarts on other rank counts, errors on every rank, the parallel VTK, impsph info.
if(IMPSPH_MPI AND TARGET impsph)
  foreach(case relaxation_cfl1_double anderson_cfl2_double float_3d periodic_taylor_green explicit_rk4
               newton_adaptive rebalance_every_step restart_on_other_rank_counts version4_fixture
               bad_input_one_message_exit_2
               preconditioner_refused_distributed
               error_of_one_rank_ends_all divergence_exit_3_everywhere sigint_interrupts_every_rank parallel_vtk
               info_reports_mpi)
    add_test(NAME Mpi.${case} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_ranks.py Ranks.test_${case})
    set_tests_properties(Mpi.${case} PROPERTIES TIMEOUT 300
                         ENVIRONMENT "IMPSPH=$<TARGET_FILE:impsph>;MPIEXEC=${MPIEXEC_EXECUTABLE}")
  endforeach()
  # Checkpoints by all ranks together (MPI-IO): the file of R ranks is one process's, byte for
  # byte; it reads back on another split; corruption is caught on every rank. Also the
  # bandwidth measurement of tools/checkpoint_scaling.py.
  add_executable(checkpoint_io mpi/checkpoint_io.cpp)
  target_link_libraries(checkpoint_io PRIVATE impsph_driver)
  foreach(ranks 1 2 3)
    set(dir ${CMAKE_CURRENT_BINARY_DIR}/checkpoint_io_np${ranks})
    file(MAKE_DIRECTORY ${dir})
    add_test(NAME Mpi.checkpoint_identity_np${ranks}
             COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe -np ${ranks} $<TARGET_FILE:checkpoint_io> identity ${dir})
    set_tests_properties(Mpi.checkpoint_identity_np${ranks} PROPERTIES TIMEOUT 120 ENVIRONMENT
                         "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
  endforeach()
endif()
