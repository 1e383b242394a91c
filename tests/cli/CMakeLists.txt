# The command line (--version, --print-parameters --format json), the
# parameter record a run writes (OUTPUT/parameters.prm re-runs from another
# folder) and the install tree. Each takes seconds.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(_cli_out ${CMAKE_CURRENT_BINARY_DIR}/test_output)

add_test(NAME cli.version COMMAND $<TARGET_FILE:granflow> --version)
string(REPLACE "." "\\." _version_re "${PROJECT_VERSION}")
set_tests_properties(cli.version PROPERTIES TIMEOUT 30
  PASS_REGULAR_EXPRESSION "^granflow ${_version_re} \\(commit [^)]+\\)\ndeal\\.II [0-9]+\\.[0-9]+")

# --print-parameters SCENE --format json parses for every scene of
# known_scenes() (app/scene_input.cc), and the default format is still PRM.
add_test(NAME cli.print_parameters_json
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/print_parameters_json.py
    $<TARGET_FILE:granflow> couette split_bottom chute dpm_chute dpm_plate_shear
    dpm_split_bottom chute_intruders plane_shear_intruders)
set_tests_properties(cli.print_parameters_json PROPERTIES TIMEOUT 60
  PASS_REGULAR_EXPRESSION "all print-parameters checks passed")

# A quick couette run, then its OUTPUT/parameters.prm re-run from another
# working directory: same absolute output folder, version on the first line;
# scene-relative file entries (Particles/Restart from) written absolute.
add_test(NAME cli.parameter_record
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/parameter_record.py
    $<TARGET_FILE:granflow> ${PROJECT_SOURCE_DIR}/scenes ${PROJECT_VERSION}
    ${_cli_out}/parameter_record)
set_tests_properties(cli.parameter_record PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "all parameter-record checks passed")

# cmake --install into a temporary prefix; the installed binary and scenes.
add_test(NAME install_tree
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/install_tree.py
    ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR} ${_cli_out}/install_tree ${PROJECT_VERSION})
set_tests_properties(install_tree PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "all install-tree checks passed")

granflow_tests_may_overwrite()
