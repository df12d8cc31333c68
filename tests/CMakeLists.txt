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
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)

if(TARGET impsph_driver)
  add_executable(driver_tests test_eos.cpp test_integrators.cpp test_anderson.cpp test_cli.cpp test_reliability.cpp
                              test_golden.cpp test_solvers.cpp test_step_control.cpp test_run_files.cpp
                              test_periodic.cpp test_scenes.cpp)
  target_link_libraries(driver_tests PRIVATE impsph_driver GTest::gtest GTest::gtest_main)
  target_compile_definitions(driver_tests PRIVATE IMPSPH_EXE="$<TARGET_FILE:impsph>"
                                                 IMPSPH_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
                                                 IMPSPH_GOLDEN_BUILD=$<NOT:$<BOOL:${IMPSPH_NATIVE}>>)
  add_dependencies(driver_tests impsph)
  # Discovered when ctest runs: the golden cases are read from tests/golden/cases.txt.
  gtest_discover_tests(driver_tests DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES ENVIRONMENT "${IMPSPH_TEST_ENV}")
endif()

add_subdirectory(tools)
