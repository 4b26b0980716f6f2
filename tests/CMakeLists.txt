include(GoogleTest)
set(MOIRE_TEST_TIMEOUT 600)
# The shared real images (never copied into the repository); tests that need them skip when the
# folder is absent.
set(MOIRE_REAL_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data/real" CACHE PATH
    "Folder of the real stereo data sets (../shared/data/real)")

function(moire_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE moire_pcl GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    MOIRE_SHARED_DATA_DIR="${MOIRE_REAL_DATA_DIR}"
    MOIRE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    MOIRE_BIN_DIR="$<TARGET_FILE_DIR:moire_scan>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${MOIRE_TEST_TIMEOUT})
endfunction()

moire_test(test_geometry)
moire_test(test_rig_file)
moire_test(test_stripe_edge_detector)
moire_test(test_virtual_rig)
moire_test(test_reconstruction)
moire_test(test_moire_scan)
add_dependencies(test_moire_scan moire_scan)
moire_test(test_grabber)
moire_test(test_filters)
moire_test(test_grab_apps)
add_dependencies(test_grab_apps moire_grab)
if(TARGET grabber_lambda)  # examples built (MOIRE_PCL_BUILD_EXAMPLES)
  add_dependencies(test_grab_apps grabber_lambda)
  target_compile_definitions(test_grab_apps PRIVATE MOIRE_HAVE_EXAMPLES)
endif()
if(MOIRE_HAVE_OCTOMAP AND TARGET moire_mapping)
  add_dependencies(test_grab_apps moire_mapping)
  target_compile_definitions(test_grab_apps PRIVATE MOIRE_HAVE_OCTOMAP)
  target_include_directories(test_grab_apps SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(test_grab_apps PRIVATE ${OCTOMAP_LIBRARIES})
endif()
moire_test(test_stripe_stereo)
moire_test(test_calibration)
moire_test(test_calibration_real)
moire_test(test_calibration_cli)
add_dependencies(test_calibration_cli moire_calibrate)
moire_test(test_measurement)
moire_test(test_moire_measure)
add_dependencies(test_moire_measure moire_measure)
moire_test(test_moire_experiments)
add_dependencies(test_moire_experiments moire_experiments)
moire_test(test_real_data)
add_dependencies(test_real_data moire_dataset)
moire_test(test_io_robustness)
moire_test(test_random_scenes)
add_dependencies(test_random_scenes moire_eval moire_scan)

# Bad numbers on the command line: a clear message (checked by the regex) and no hang (TIMEOUT).
# The exit code itself is checked by the gtest cases (MoireGrab.NegativeOrNonsensicalNumbersFailCleanly).
function(moire_cli_rejects name app message)
  add_test(NAME ${name} COMMAND ${app} ${ARGN})
  set_tests_properties(${name} PROPERTIES PASS_REGULAR_EXPRESSION "${message}" TIMEOUT 60)
endfunction()
set(_cli_out ${CMAKE_CURRENT_BINARY_DIR}/cli_rejects)
moire_cli_rejects(cli.moire_grab.negative_frames moire_grab "--frames must be >= 0, got -1"
  --simulate paper-env1 --frames -1 --out-dir ${_cli_out}/grab)
moire_cli_rejects(cli.moire_grab.negative_fps moire_grab "--fps must be >= 0"
  --simulate paper-env1 --fps -3 --out-dir ${_cli_out}/grab)
moire_cli_rejects(cli.moire_scan.negative_seed moire_scan "--seed must be >= 0"
  --simulate paper-plane --seed -1 --out ${_cli_out}/scan.pcd)
moire_cli_rejects(cli.moire_measure.negative_max_faces moire_measure "--max-faces must be >= 1"
  ${_cli_out}/none.pcd --max-faces -1)
moire_cli_rejects(cli.moire_experiments.zero_width_phases moire_experiments "--width-phases must be >= 1"
  --width-phases 0 --out ${_cli_out}/exp.md)
moire_cli_rejects(cli.moire_calibrate.negative_square moire_calibrate "--square must be > 0"
  projector --square -25)
