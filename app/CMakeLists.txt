# The version header (project version, git commit, deal.II version): written
# at configure time and refreshed at every build by granflow_version_header,
# which rewrites it only when its text changes (a new commit, a dirty tree).
# Only version.cc includes it: a new commit recompiles that one file.
set(GRANFLOW_VERSION_HEADER ${PROJECT_BINARY_DIR}/generated/granflow_version.h)
find_program(GIT_EXECUTABLE git)
set(_granflow_version_args
  -DGRANFLOW_SOURCE_DIR=${PROJECT_SOURCE_DIR} -DGRANFLOW_VERSION=${PROJECT_VERSION}
  -DDEAL_II_VERSION=${DEAL_II_PACKAGE_VERSION} -DGRANFLOW_VERSION_HEADER=${GRANFLOW_VERSION_HEADER}
  -DGIT_EXECUTABLE=${GIT_EXECUTABLE})
execute_process(COMMAND ${CMAKE_COMMAND} ${_granflow_version_args}
  -P ${PROJECT_SOURCE_DIR}/cmake/granflow_version.cmake)
add_custom_target(granflow_version_header
  COMMAND ${CMAKE_COMMAND} ${_granflow_version_args}
    -P ${PROJECT_SOURCE_DIR}/cmake/granflow_version.cmake
  BYPRODUCTS ${GRANFLOW_VERSION_HEADER}
  COMMENT "granflow: version header" VERBATIM)
add_library(granflow_version STATIC version.cc)
target_include_directories(granflow_version PRIVATE ${PROJECT_BINARY_DIR}/generated)
add_dependencies(granflow_version granflow_version_header)
granflow_setup_plain_target(granflow_version)

add_library(granflow_input STATIC scene_input.cc dpm_chute_scene.cc intruder_scene.cc
  dpm_plate_shear_scene.cc dpm_split_bottom_scene.cc dpm_common_parameters.cc cg_parameters.cc
  parameter_record.cc output_folder.cc
  parameter_aliases.cc)
target_include_directories(granflow_input PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(granflow_input granflow_continuum granflow_dem_scene granflow_intruder
  granflow_dem_plate granflow_dem_split_bottom granflow_dem_parallel granflow_version)
deal_ii_setup_target(granflow_input)

add_executable(granflow granflow.cc)
target_link_libraries(granflow granflow_input)
deal_ii_setup_target(granflow)
set_target_properties(granflow PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
