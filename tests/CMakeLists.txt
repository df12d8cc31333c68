find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(kernel_tests test_kernel.cpp test_cell_list.cpp test_operators.cpp)
target_link_libraries(kernel_tests PRIVATE impsph::kernels GTest::gtest GTest::gtest_main)
gtest_discover_tests(kernel_tests DISCOVERY_TIMEOUT 60)

# The installed package works for a host code: find_package(impsph) + impsph::kernels.
add_test(NAME InstalledPackage.ConsumerBuildsAndRuns
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
