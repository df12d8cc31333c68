# Tests of the Python study and benchmark tools (tools/), on tiny inputs.
add_test(NAME Tools.StudyUnits COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_study_units.py)

if(TARGET impsph)
  add_test(NAME Tools.Studies COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_studies.py)
  set_tests_properties(Tools.Studies PROPERTIES ENVIRONMENT "IMPSPH=$<TARGET_FILE:impsph>;OMP_WAIT_POLICY=PASSIVE"
                       TIMEOUT 120)
endif()

add_test(NAME Tools.BenchTool COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_tool.py)
set_tests_properties(Tools.BenchTool PROPERTIES TIMEOUT 60)

# The Schur-complement study's quick set (scipy; its PETSc rows are skipped without petsc4py).
add_test(NAME Tools.SchurStudy COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_schur_study.py)
set_tests_properties(Tools.SchurStudy PROPERTIES TIMEOUT 120)

# The README's and docs/solver.md's preconditioner numbers against docs/precond.csv.
add_test(NAME Tools.PrecondNumbers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_precond_numbers.py)

# The README's exit codes and statuses are the driver's.
add_test(NAME Tools.ExitCodes COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_exit_codes.py)

# The README's Python overhead numbers against docs/python_overhead.csv.
add_test(NAME Tools.PythonOverhead COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_python_overhead.py)

# The driver's folders include only folders below them (the order in docs/architecture.md).
add_test(NAME Tools.Layers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_layers.py)

# The instruction-count gate's verdict (.ci/run) on synthetic baselines and measurements.
add_test(NAME Tools.BenchGate COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_gate.py)
set_tests_properties(Tools.BenchGate PROPERTIES TIMEOUT 60)

# docs/results.md's "which scheme when" table against the accuracy studies' tables.
add_test(NAME Tools.WhichNumbers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_which_numbers.py)

# docs/paper_preset/README.md's numbers against the preset's runs beside it.
add_test(NAME Tools.PaperNumbers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_paper_numbers.py)

# The README's and docs/results.md's "where the IMP pays" against docs/fair/fair.csv.
add_test(NAME Tools.FairNumbers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_fair_numbers.py)
add_test(NAME Tools.BenchSideBySide COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_side_by_side.py)

# The README's numbers of the main job against docs/impact.csv.
add_test(NAME Tools.ImpactNumbers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_impact_numbers.py)

# docs/architecture.md's "To add ..." table, done: a copy of the tree with a scratch EOS, scene,
# solver, scheme and output file, each touching only the files its row names, built (the kernels
# and the driver: about 3 minutes on 2 cores from cold, less with ccache) and run; then each
# one-line registration left out in turn must make the run fail. Not in sanitized builds: it
# checks the tree, not the build.
if(TARGET impsph AND NOT IMPSPH_SANITIZE)
  add_test(NAME Tools.AddVariants
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/add_variants.py --work ${CMAKE_BINARY_DIR}/add_variants)
  set_tests_properties(Tools.AddVariants PROPERTIES TIMEOUT 1500)
endif()
