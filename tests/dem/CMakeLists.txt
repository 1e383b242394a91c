# granflow_dem tests (gtest). Whole suite: ~30 s in Release on one core.
set(GRANFLOW_PEER_CHUTE_DIR "${PROJECT_SOURCE_DIR}/../shared/peers/chute" CACHE PATH
  "Folder with the peers' chute_settled.data (tests that need it skip without it)")

add_executable(granflow_dem_tests
  test_contact_law.cc
  test_collisions.cc
  test_sliding.cc
  test_boundaries.cc
  test_neighbour_list.cc
  test_blow_up.cc
  test_lammps_data.cc
  test_statistics.cc
  test_power_voronoi.cc
  test_intruder.cc
  test_checkpoint.cc
  test_intruder_monitor.cc
  test_wedge.cc)
target_link_libraries(granflow_dem_tests PRIVATE granflow_dem_scene GTest::gtest_main)
granflow_dem_setup_target(granflow_dem_tests)
target_compile_definitions(granflow_dem_tests PRIVATE
  GRANFLOW_PEER_CHUTE_DIR="${GRANFLOW_PEER_CHUTE_DIR}")

include(GoogleTest)
gtest_discover_tests(granflow_dem_tests TEST_PREFIX "dem." DISCOVERY_TIMEOUT 60)

# Plate-driven shear cell, disks, rolling resistance (own executable: it links
# the plate library only).
add_executable(granflow_dem_plate_tests
  test_plate_shear.cc
  test_disks.cc
  test_rolling_resistance.cc)
target_link_libraries(granflow_dem_plate_tests PRIVATE granflow_dem_plate GTest::gtest_main)
granflow_dem_setup_target(granflow_dem_plate_tests)
gtest_discover_tests(granflow_dem_plate_tests TEST_PREFIX "dem." DISCOVERY_TIMEOUT 60)

# 1 vs 2 MPI ranks, repeatability and restart on 2 ranks (runs `granflow`;
# ~10 s on two idle cores). Needs mpiexec and the peers' chute data.
find_program(GRANFLOW_MPIEXEC NAMES mpiexec mpirun)
if(GRANFLOW_MPIEXEC AND EXISTS "${GRANFLOW_PEER_CHUTE_DIR}/chute_settled.data")
  add_test(NAME dem.mpi_chute_ranks
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi_chute_ranks.sh $<TARGET_FILE:granflow>
            ${GRANFLOW_MPIEXEC} ${GRANFLOW_PEER_CHUTE_DIR}/chute_settled.data
            ${CMAKE_CURRENT_BINARY_DIR}/mpi_chute_ranks)
  set_tests_properties(dem.mpi_chute_ranks PROPERTIES TIMEOUT 300 PROCESSORS 2)
endif()

# Coarse graining (own executable: the DPM core's suite stays as it is).
add_executable(granflow_dem_cg_tests test_coarse_graining.cc)
target_link_libraries(granflow_dem_cg_tests PRIVATE granflow_dem_cg GTest::gtest_main)
granflow_dem_setup_target(granflow_dem_cg_tests)
target_compile_definitions(granflow_dem_cg_tests PRIVATE
  GRANFLOW_PEER_CHUTE_DIR="${GRANFLOW_PEER_CHUTE_DIR}")
gtest_discover_tests(granflow_dem_cg_tests TEST_PREFIX "dem.cg." DISCOVERY_TIMEOUT 60)

# The split-bottom wedge through `granflow` (small cell, ~10 s): physics of
# the top layer, a checkpointed and restarted run equal to the uninterrupted
# one byte for byte, and the narrow-wedge refusal.
add_test(NAME dem.split_bottom_wedge_scene
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/split_bottom_wedge_scene.py
          $<TARGET_FILE:granflow> ${PROJECT_SOURCE_DIR}/scenes/dpm_split_bottom.prm
          ${CMAKE_CURRENT_BINARY_DIR}/split_bottom_wedge)
set_tests_properties(dem.split_bottom_wedge_scene PROPERTIES TIMEOUT 300
  PASS_REGULAR_EXPRESSION "split-bottom wedge scene checks passed")
