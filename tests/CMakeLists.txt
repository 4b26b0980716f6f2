include(GoogleTest)
set(MOIRE_TEST_TIMEOUT 600)

function(moire_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE moire_pcl GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    MOIRE_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data/real"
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
moire_test(test_measurement)
