# The impsph driver: scenes, the model, integrators, fixed-point solvers, the run loop, output,
# and the command line (driver/src/<part>/; docs/architecture.md).
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)  # crc32 and crc32_combine: the checkpoints' checksum

# Every source under src/ but the command's main(): a new scene, solver or integrator is its file
# and its registry line (docs/architecture.md), with nothing to list here.
file(GLOB_RECURSE impsph_driver_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM impsph_driver_sources ${CMAKE_CURRENT_SOURCE_DIR}/src/app/main.cpp
                                        ${CMAKE_CURRENT_SOURCE_DIR}/src/integrators/imp_passes.cpp
                                        ${CMAKE_CURRENT_SOURCE_DIR}/src/solvers/history_passes.cpp)
list(SORT impsph_driver_sources)
add_library(impsph_driver STATIC ${impsph_driver_sources})
target_include_directories(impsph_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(impsph_driver PUBLIC IMPSPH_VERSION="${PROJECT_VERSION}")  # the one version: project()
# The IMP's residual pass and Anderson's history passes, once per SIMD arch (as the kernels'
# sweeps): cmake/impsphSimd.cmake.
impsph_add_simd_sources(impsph_driver src/integrators/imp_passes.cpp src/solvers/history_passes.cpp)
target_link_libraries(impsph_driver PUBLIC impsph::kernels fmt::fmt nlohmann_json::nlohmann_json Eigen3::Eigen
                                    CLI11::CLI11 ZLIB::ZLIB)
if(IMPSPH_MPI)
  target_link_libraries(impsph_driver PUBLIC impsph::mpi)
  target_compile_definitions(impsph_driver PUBLIC IMPSPH_HAVE_MPI=1)
endif()

add_executable(impsph src/app/main.cpp)
target_link_libraries(impsph PRIVATE impsph_driver)
install(TARGETS impsph RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT driver)
