include(GoogleTest)
set(MOIRE_TEST_TIMEOUT 600)
# The shared real images (never copied into the repository); tests that need them skip when the
# folder is absent.
set(MOIRE_REAL_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data/real" CACHE PATH
    "Folder of the real stereo data sets (../shared/data/real)")

# moire_test(name [TIMEOUT seconds] [MODULES module...]): one gtest binary, each case its own
# CTest test, linking the library's modules it names (with those below them), or all of them.
function(moire_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "TIMEOUT" "MODULES")
  if(NOT arg_TIMEOUT)
    set(arg_TIMEOUT ${MOIRE_TEST_TIMEOUT})
  endif()
  set(modules moire_pcl)
  if(arg_MODULES)
    list(TRANSFORM arg_MODULES PREPEND moire_pcl_ OUTPUT_VARIABLE modules)
  endif()
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${modules} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    MOIRE_SHARED_DATA_DIR="${MOIRE_REAL_DATA_DIR}"
    MOIRE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    MOIRE_BIN_DIR="$<TARGET_FILE_DIR:moire_scan>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${arg_TIMEOUT})
endfunction()

moire_test(test_geometry)
# File checks only, no rendering: a few seconds bound every case, the hostile inputs included.
moire_test(test_rig_file TIMEOUT 10)
moire_test(test_stripe_edge_detector)
moire_test(test_virtual_rig)
moire_test(test_reconstruction)
moire_test(test_moire_scan)
add_dependencies(test_moire_scan moire_scan)
# Only the modules it uses: the ThreadSanitizer build (scripts/sanitize.sh) compiles no more.
moire_test(test_grabber MODULES grabber simulation)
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
moire_test(test_phase_stereo)
# HistogramPhaseUnwrapping: the spatial unwrapping the dense mode is compared against.
target_link_libraries(test_phase_stereo PRIVATE opencv_phase_unwrapping)
# Temporal multi-frequency unwrapping beside the stereo decision, on the same scenes.
moire_test(test_temporal_unwrapping)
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
moire_test(test_io_robustness TIMEOUT 10)
moire_test(test_random_scenes)
add_dependencies(test_random_scenes moire_eval moire_scan)
moire_test(test_family_quality)

# Command lines that must be refused: a clean non-zero exit (EXIT: the exact code; a crash has
# none), a clear message (the regex), no run over a few seconds (the TIMEOUT) and, with LEAVES_NO,
# no output file left behind. cli_rejects.cmake runs the command and checks all of it.
set(MOIRE_CLI_TIMEOUT 5)
function(moire_cli_rejects name app message)
  cmake_parse_arguments(PARSE_ARGV 3 arg "" "EXIT;LEAVES_NO;FIXTURE" "")
  string(REPLACE ";" "|" args "${arg_UNPARSED_ARGUMENTS}")
  math(EXPR run_timeout "${MOIRE_CLI_TIMEOUT} - 1")  # the script kills the app before CTest kills the script
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} "-DAPP=$<TARGET_FILE:${app}>" "-DARGS=${args}" "-DMESSAGE=${message}"
                                "-DEXIT=${arg_EXIT}" "-DLEAVES_NO=${arg_LEAVES_NO}" "-DTIMEOUT=${run_timeout}"
                                -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_rejects.cmake)
  set_tests_properties(${name} PROPERTIES TIMEOUT ${MOIRE_CLI_TIMEOUT})
  if(arg_FIXTURE)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED ${arg_FIXTURE})
  endif()
endfunction()
set(_cli_out ${CMAKE_CURRENT_BINARY_DIR}/cli_rejects)

# Bad numbers on the command line.
moire_cli_rejects(cli.moire_grab.negative_frames moire_grab "--frames must be >= 0, got -1" EXIT 2
  --simulate paper-env1 --frames -1 --out-dir ${_cli_out}/grab)
moire_cli_rejects(cli.moire_grab.negative_fps moire_grab "--fps must be >= 0" EXIT 2
  --simulate paper-env1 --fps -3 --out-dir ${_cli_out}/grab)
moire_cli_rejects(cli.moire_grab.too_many_workers moire_grab "--workers must be 1 to 8, got 9" EXIT 2
  --simulate paper-env1 --workers 9 --out-dir ${_cli_out}/grab LEAVES_NO ${_cli_out}/grab)
moire_cli_rejects(cli.moire_scan.negative_seed moire_scan "--seed must be >= 0" EXIT 2
  --simulate paper-plane --seed -1 --out ${_cli_out}/scan.pcd)
moire_cli_rejects(cli.moire_measure.negative_max_faces moire_measure "--max-faces must be >= 1" EXIT 2
  ${_cli_out}/none.pcd --max-faces -1)
moire_cli_rejects(cli.moire_experiments.zero_width_phases moire_experiments "--width-phases must be >= 1" EXIT 2
  --width-phases 0 --out ${_cli_out}/exp.md)
moire_cli_rejects(cli.moire_calibrate.negative_square moire_calibrate "--square must be > 0" EXIT 2
  projector --square -25)

# The ROS 1 component (docs/ros.md): bags written and read back, moire_grab --rosbag, the node
# without a master. Without it, --rosbag must be refused, not ignored.
if(TARGET moire_pcl_ros)
  moire_test(test_ros_bag TIMEOUT 60)
  target_link_libraries(test_ros_bag PRIVATE moire_pcl_ros)
  add_dependencies(test_ros_bag moire_grab moire_ros_node)
  target_compile_definitions(test_ros_bag PRIVATE MOIRE_ROS_HOME="${CMAKE_CURRENT_BINARY_DIR}/ros_home")
  find_program(MOIRE_ROSBAG_TOOL rosbag)  # python3-rosbag: `rosbag info` is checked when it is there
  mark_as_advanced(MOIRE_ROSBAG_TOOL)
  if(MOIRE_ROSBAG_TOOL)
    target_compile_definitions(test_ros_bag PRIVATE MOIRE_ROSBAG_TOOL="${MOIRE_ROSBAG_TOOL}")
  endif()
  find_program(MOIRE_ROSMASTER_TOOL rosmaster)  # python3-rosmaster: the node is run against it when there
  mark_as_advanced(MOIRE_ROSMASTER_TOOL)
  if(MOIRE_ROSMASTER_TOOL)
    target_compile_definitions(test_ros_bag PRIVATE MOIRE_ROSMASTER_TOOL="${MOIRE_ROSMASTER_TOOL}")
  endif()
else()
  moire_cli_rejects(cli.moire_grab.rosbag_without_ros moire_grab "--rosbag: this moire_grab was built without ROS 1"
    EXIT 2 --simulate paper-env1 --frames 1 --rosbag ${_cli_out}/x.bag LEAVES_NO ${_cli_out}/x.bag)
endif()

# The hostile-input battery (hostile_inputs.h, issue 13) through the apps: files written by
# make_hostile_inputs into ${_hostile} before the cases run.
add_executable(make_hostile_inputs make_hostile_inputs.cpp)
target_link_libraries(make_hostile_inputs PRIVATE moire_pcl)
set(_hostile ${_cli_out}/hostile)
add_test(NAME cli.hostile_inputs COMMAND make_hostile_inputs ${_hostile})
set_tests_properties(cli.hostile_inputs PROPERTIES FIXTURES_SETUP hostile_inputs TIMEOUT 30)

# Clouds that crashed PCL's reader, made it allocate for 18-28 s, or read as points of zeros.
foreach(case_message
    "count_negative|COUNT of field 'x' is '-1'"
    "width_height_wrap_to_zero_binary|WIDTH x HEIGHT = 65536 x 65536 = 4294967296, but POINTS is 0"
    "width_height_wrap_to_zero_ascii|WIDTH x HEIGHT = 65536 x 65536 = 4294967296, but POINTS is 0"
    "width_height_wrap_to_points|WIDTH x HEIGHT = 65537 x 65536"
    "compressed_sizes_zero|corrupt compressed data"
    "header_line_after_data|the data begin with a line PCL reads as header line COUNT"
    "header_blank_line|header line 1 holds only blanks"
    "oversize_binary|the file holds 1024"
    "oversize_ascii|cannot fit in 1020 bytes"
    "ascii_junk|'xx' is not a number")
  string(REPLACE "|" ";" cm "${case_message}")
  list(GET cm 0 case)
  list(GET cm 1 message)
  moire_cli_rejects(cli.moire_measure.pcd.${case} moire_measure "cannot read cloud .*${message}" EXIT 1
    ${_hostile}/${case}.pcd --out ${_cli_out}/${case}.txt LEAVES_NO ${_cli_out}/${case}.txt FIXTURE hostile_inputs)
endforeach()

# Rig numbers beyond physical bounds: runaway light-plane construction (bad_alloc after 60 s) or
# nonsense accepted.
foreach(case_message
    "period_1e-9|rig: 'pattern_period': must be at least 1 projector pixel"
    "period_1e-3|rig: 'pattern_period': must be at least 1 projector pixel"
    "too_many_fringes|rig: 'pattern_period': projector_width / pattern_period = 52428.8 fringes"
    "projector_width_huge|rig: 'projector_width': must be at most 65536, got 2147483647"
    "image_pixels_huge|rig: 'image_width': image_width x image_height = 4294967296 pixels"
    "steps_huge|rig: 'pattern_steps': phase shifting needs 3 to 64 steps"
    "reference_plane_far|rig: 'reference_plane': lies 1e\\+30 mm from the camera"
    "matrix_claims_gigabytes|rig: 'M2': rows x cols = 3 x 1000000000 does not match"
    "reference_plane_behind|rig: 'reference_plane': lies behind the cameras"
    # Rig texts that would hang OpenCV's YAML parser (hostile_inputs.h, hostileRigTexts).
    "yaml_hang_found|cannot parse rig file .*: line 2: .---. must stand alone"
    "yaml_hang_after_end|cannot parse rig file .*: line 5: nothing may follow the document's end marker"
    "gzip_compressed|cannot parse rig file .*: it is gzip-compressed; decompress it first")
  string(REPLACE "|" ";" cm "${case_message}")
  list(GET cm 0 case)
  list(GET cm 1 message)
  moire_cli_rejects(cli.moire_measure.rig.${case} moire_measure "${message}" EXIT 1
    ${_hostile}/box.pcd --rig ${_hostile}/${case}.yml --out ${_cli_out}/rig_${case}.txt
    LEAVES_NO ${_cli_out}/rig_${case}.txt FIXTURE hostile_inputs)
endforeach()
moire_cli_rejects(cli.moire_scan.rig.period_1e-9 moire_scan "rig: 'pattern_period': must be at least 1" EXIT 1
  --rig ${_hostile}/period_1e-9.yml --left ${_hostile}/none.png --right ${_hostile}/none.png --out ${_cli_out}/p.pcd
  LEAVES_NO ${_cli_out}/p.pcd FIXTURE hostile_inputs)
moire_cli_rejects(cli.moire_scan.simulated_period_too_fine moire_scan "rig: 'pattern_period': must be at least 1" EXIT 1
  --simulate paper-plane --fringe-width 1e-6 --out ${_cli_out}/fine.pcd LEAVES_NO ${_cli_out}/fine.pcd)

# Reference planes that mean nothing: 1e30 mm away (a 1e30 mm "thickness"), behind the cameras,
# through the camera. Bad options: exit code 2.
foreach(case_message
    "0,0,-1,1e30|lies 1e\\+30 mm from the camera, more than 1e\\+06 mm"
    "0,0,1,550|lies behind the cameras"
    "0,0,-2,-1100|lies behind the cameras"
    "0,0,-1,0|is not in front of the cameras")
  string(REPLACE "|" ";" cm "${case_message}")
  list(GET cm 0 plane)
  list(GET cm 1 message)
  string(REPLACE "," "_" case "${plane}")
  moire_cli_rejects(cli.moire_measure.reference_plane.${case} moire_measure "--reference-plane ${plane}: the plane ${message}"
    EXIT 2 ${_hostile}/box.pcd --reference-plane ${plane} --out ${_cli_out}/ref_${case}.txt
    LEAVES_NO ${_cli_out}/ref_${case}.txt FIXTURE hostile_inputs)
endforeach()

# Output extensions: PCD for .pcd, PLY for .ply, anything else refused before any work is done.
moire_cli_rejects(cli.moire_scan.out_extension_xyz moire_scan "unknown extension '.xyz' \\(use .pcd for PCD or .ply for PLY\\)"
  EXIT 2 --simulate paper-plane --out ${_cli_out}/scan.xyz LEAVES_NO ${_cli_out}/scan.xyz)
moire_cli_rejects(cli.moire_scan.out_extension_none moire_scan "unknown extension ''" EXIT 2
  --simulate paper-plane --out ${_cli_out}/scan LEAVES_NO ${_cli_out}/scan)
moire_cli_rejects(cli.moire_dataset.out_extension_txt moire_dataset "unknown extension '.txt'" EXIT 2
  --layout ${_cli_out}/none.yml --root ${_cli_out} --shot 1 --out ${_cli_out}/shot.txt LEAVES_NO ${_cli_out}/shot.txt)
# A disparity working range needs both ends, 0 < min < max; checked before any image is read.
moire_cli_rejects(cli.moire_dataset.disparity_range_reversed moire_dataset
  "--min-disparity and --max-disparity: both, 0 < min < max" EXIT 2
  --layout ${CMAKE_SOURCE_DIR}/data/layouts/feiran-bag-graycode-crop.yml --root ${_cli_out} --shot bit6
  --min-disparity 40 --max-disparity 8 --out ${_cli_out}/disp.pcd LEAVES_NO ${_cli_out}/disp.pcd)
moire_cli_rejects(cli.moire_dataset.disparity_range_one_end moire_dataset
  "--min-disparity and --max-disparity: both, 0 < min < max" EXIT 2
  --layout ${CMAKE_SOURCE_DIR}/data/layouts/feiran-bag-graycode-crop.yml --root ${_cli_out} --shot bit6
  --max-disparity 8 --out ${_cli_out}/disp.pcd LEAVES_NO ${_cli_out}/disp.pcd)
# A layout that rectifies from its codes, on a folder without the images: the missing file is named.
moire_cli_rejects(cli.moire_dataset.rectify_without_images moire_dataset "cannot open image .*/left/44.png" EXIT 1
  --layout ${CMAKE_SOURCE_DIR}/data/layouts/feiran-bag-graycode-crop.yml --root ${_cli_out} --shot bit6
  --out ${_cli_out}/rect.pcd LEAVES_NO ${_cli_out}/rect.pcd)

# What scripts/sanitize.sh checks under ASan+UBSan (CI runs it): these unit tests, longest first
# (it runs two at a time), and the apps the CLI battery runs, as one target so that make builds
# them in parallel (a list of --target goals would be built one after the other). Here, two at a
# time: 208 s in all, test_stripe_stereo 123 s the longest. The other binaries (`sanitize.sh
# extended` adds them) cost more than CI's time limit leaves: under ASan, test_family_quality took
# 566 s and test_reconstruction 257 s; their reconstruction paths run here through test_grabber,
# test_stripe_stereo and test_virtual_rig, and in fuzz_reconstruction.
set(MOIRE_ASAN_TESTS test_stripe_stereo test_stripe_edge_detector test_grabber test_virtual_rig test_filters
    test_measurement test_rig_file test_geometry test_io_robustness)
add_custom_target(sanitize_asan_targets)
add_dependencies(sanitize_asan_targets ${MOIRE_ASAN_TESTS} moire_scan moire_measure moire_dataset moire_grab make_hostile_inputs)
string(REPLACE ";" "\n" _asan_tests "${MOIRE_ASAN_TESTS}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/asan_tests.txt "${_asan_tests}\n")
# `sanitize.sh extended`: the library-level binaries CI leaves out, then the list above.
set(MOIRE_ASAN_EXTENDED_TESTS test_family_quality test_reconstruction test_phase_stereo test_calibration
    test_temporal_unwrapping test_random_scenes ${MOIRE_ASAN_TESTS})
add_custom_target(sanitize_asan_extended_targets)
add_dependencies(sanitize_asan_extended_targets ${MOIRE_ASAN_EXTENDED_TESTS} moire_scan moire_measure moire_dataset
                 moire_grab make_hostile_inputs)
string(REPLACE ";" "\n" _asan_extended_tests "${MOIRE_ASAN_EXTENDED_TESTS}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/asan_extended_tests.txt "${_asan_extended_tests}\n")

# Layering (issue 13): no module includes a header of a module it does not depend on
# (tests/layering.cmake), and the check does fail on such an include.
set(_layering_args -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DGRAPH=${PROJECT_BINARY_DIR}/moire_pcl_modules.txt)
add_test(NAME layering COMMAND ${CMAKE_COMMAND} ${_layering_args} -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
add_test(NAME layering.detects_an_upward_include COMMAND ${CMAKE_COMMAND} ${_layering_args}
  -DINJECT=fringe:moire_pcl/geometry/light_plane.h -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
set_tests_properties(layering.detects_an_upward_include PROPERTIES
  PASS_REGULAR_EXPRESSION "\\(injected\\) \\(module fringe\\) includes moire_pcl/geometry/light_plane.h, of module geometry")

# The installed package as a downstream project uses it (issue 13, packaging): cmake --install
# into a scratch prefix, a CXX-only consumer (tests/package_consumer) configured, built and run
# against it. package_consumer.cmake says what is checked. RUN_SERIAL: it builds with two jobs.
add_test(NAME package.consumer COMMAND ${CMAKE_COMMAND}
  -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package_consumer
  -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_consumer -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DGENERATOR=${CMAKE_GENERATOR} -DVERSION=${PROJECT_VERSION}
  -DINCLUDEDIR=${CMAKE_INSTALL_INCLUDEDIR} -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
  -DDATADIR=${CMAKE_INSTALL_DATADIR} -DDOCDIR=${CMAKE_INSTALL_DOCDIR}
  -P ${CMAKE_CURRENT_SOURCE_DIR}/package_consumer.cmake)
set_tests_properties(package.consumer PROPERTIES TIMEOUT 300 RUN_SERIAL ON)
