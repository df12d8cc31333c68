# The impsph driver: integrators, the normal-impact scene, output, and the command line.
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(impsph_driver STATIC
  src/checkpoint.cpp
  src/cli.cpp
  src/config.cpp
  src/integrators.cpp
  src/output.cpp
  src/simulation.cpp)
target_include_directories(impsph_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(impsph_driver PUBLIC impsph::kernels fmt::fmt nlohmann_json::nlohmann_json Eigen3::Eigen
                                    CLI11::CLI11)

add_executable(impsph src/main.cpp)
target_link_libraries(impsph PRIVATE impsph_driver)
install(TARGETS impsph RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT driver)
