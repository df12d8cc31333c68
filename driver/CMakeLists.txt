# The impsph driver: scenes, the model, integrators, fixed-point solvers, the run loop, output,
# and the command line (driver/src/<part>/; docs/architecture.md).
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(impsph_driver STATIC
  src/options/options.cpp
  src/model/model.cpp
  src/scenes/registry.cpp
  src/scenes/normal_impact.cpp
  src/solvers/registry.cpp
  src/solvers/relaxation.cpp
  src/solvers/anderson.cpp
  src/solvers/newton.cpp
  src/integrators/registry.cpp
  src/integrators/imp.cpp
  src/integrators/explicit.cpp
  src/io/output.cpp
  src/io/checkpoint.cpp
  src/app/run_config.cpp
  src/app/cli.cpp
  src/app/simulation.cpp)
target_include_directories(impsph_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(impsph_driver PUBLIC impsph::kernels fmt::fmt nlohmann_json::nlohmann_json Eigen3::Eigen
                                    CLI11::CLI11)

add_executable(impsph src/app/main.cpp)
target_link_libraries(impsph PRIVATE impsph_driver)
install(TARGETS impsph RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT driver)
