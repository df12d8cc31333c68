# The Python module impsph (pybind11): the kernels on NumPy arrays without copies, and the driver
# as impsph.Simulation.
# Built against /usr/bin/python3 (the Debian interpreter whose numpy and pytest setup.sh installs),
# whatever python3 comes first on PATH.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The interpreter the Python module is built for")
find_package(Python3 QUIET COMPONENTS Interpreter Development)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)  # after Python3: pybind11 then uses the same interpreter
endif()
# An instrumented module cannot be imported into an uninstrumented interpreter: off with sanitizers.
if(pybind11_FOUND AND Python3_FOUND AND NOT IMPSPH_SANITIZE)
  set(python_default ON)
else()
  set(python_default OFF)
endif()
option(IMPSPH_PYTHON "Build the Python module impsph (needs pybind11)" ${python_default})

if(IMPSPH_PYTHON)
  if(NOT Python3_FOUND)
    message(FATAL_ERROR "IMPSPH_PYTHON=ON needs ${Python3_EXECUTABLE} with its development files")
  endif()
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(impsph_python MODULE src/module.cpp src/kernels.cpp src/simulation.cpp)
  # The module is `impsph`, in build/python: PYTHONPATH=build/python imports it from the build tree.
  set_target_properties(impsph_python PROPERTIES OUTPUT_NAME impsph
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(impsph_python PRIVATE impsph::kernels impsph_driver)
  target_compile_definitions(impsph_python PRIVATE IMPSPH_VERSION="${PROJECT_VERSION}")

  # Installed into the interpreter's site-packages under the install prefix (Debian's
  # /usr/local/lib/python3.X/dist-packages for the default prefix).
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                  OUTPUT_VARIABLE platlib OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(FIND "${platlib}/" "${CMAKE_INSTALL_PREFIX}/" at)
  if(at EQUAL 0)
    file(RELATIVE_PATH python_dir "${CMAKE_INSTALL_PREFIX}" "${platlib}")
  else()
    set(python_dir "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages")
  endif()
  set(IMPSPH_PYTHON_INSTALL_DIR "${python_dir}" CACHE STRING "Where cmake --install puts the Python module (relative to the prefix)")
  install(TARGETS impsph_python LIBRARY DESTINATION ${IMPSPH_PYTHON_INSTALL_DIR} COMPONENT python)
endif()

# pytest, registered in ctest. Without the module the tests are skipped (IMPSPH_PYTHON_DIR unset).
if(IMPSPH_BUILD_TESTS)
  if(IMPSPH_PYTHON)
    # The C++ side of the bit-for-bit comparison: the library's grad_div on files.
    add_executable(grad_div_reference tests/grad_div_reference.cpp)
    target_link_libraries(grad_div_reference PRIVATE impsph::kernels)
    set(py_env "IMPSPH_PYTHON_DIR=${CMAKE_CURRENT_BINARY_DIR};IMPSPH_GRAD_DIV_REFERENCE=$<TARGET_FILE:grad_div_reference>"
               "IMPSPH_BUILD_DIR=${CMAKE_BINARY_DIR};OMP_WAIT_POLICY=PASSIVE")
  else()
    set(py_env "OMP_WAIT_POLICY=PASSIVE")
  endif()
  foreach(t kernels example install overhead simulation)
    add_test(NAME Python.${t}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${t}.py)
    set_tests_properties(Python.${t} PROPERTIES ENVIRONMENT "${py_env}" TIMEOUT 300)
    if(NOT IMPSPH_PYTHON)
      # Every test skipped: pytest collected none and exits 5, which ctest reports as skipped.
      set_tests_properties(Python.${t} PROPERTIES SKIP_RETURN_CODE 5)
    endif()
  endforeach()
endif()
