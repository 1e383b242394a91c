# Faults a hostile user provokes (issue 19): each case a bad input or a
# broken environment, refused with a nonzero exit and a message that names
# the entry, file or folder to fix, the earlier results in the output folder
# intact (tests/faults/fault_suite.py). Runs of the dpm_chute scene from the
# chute state, a few hundred steps each, and one couette run: ~1-7 s per
# case, ~35 s in all.
# Not under granflow_tests_may_overwrite(): the suite checks the protection.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
find_program(GRANFLOW_FAULTS_MPIEXEC NAMES mpiexec mpirun REQUIRED)
foreach(_case protected_folder lock record_kept checkpoint_kept failed_write truncated_data
        atoms_outside_box time_step restart_physics rank_count continuum_inputs messages
        foreign_files overwrite_keeps_previous unusual_inputs battery_two)
  add_test(NAME faults.${_case}
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/fault_suite.py ${_case}
      $<TARGET_FILE:granflow> ${GRANFLOW_FAULTS_MPIEXEC} ${PROJECT_SOURCE_DIR}/scenes
      ${PROJECT_SOURCE_DIR}/data/chute_t20.data ${CMAKE_CURRENT_BINARY_DIR}/work)
  set_tests_properties(faults.${_case} PROPERTIES TIMEOUT 120 LABELS faults
    PASS_REGULAR_EXPRESSION "PASS: ${_case}")
endforeach()
set_tests_properties(faults.rank_count PROPERTIES PROCESSORS 2)
