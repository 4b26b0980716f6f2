# libFuzzer targets (issue 13; fuzz/README.md, scripts/fuzz.sh): the rig file reader, the PCD
# reader and one frame of reconstruction, built with clang under ASan + UBSan.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOIRE_PCL_BUILD_FUZZ needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

# Only the library sources the targets reach: the geometry, the edge detector, the reconstruction
# and the cloud reader, taken from the library's own list so that a new file in those folders is
# fuzzed too. The rest (the scene renderer above all) would cost minutes to compile instrumented.
set(MOIRE_FUZZ_SOURCES ${MOIRE_PCL_SOURCES})
list(FILTER MOIRE_FUZZ_SOURCES INCLUDE REGEX "^src/(geometry|fringe|reconstruction)/|^src/common/|^src/io/cloud_io\\.cpp$")
list(FILTER MOIRE_FUZZ_SOURCES EXCLUDE REGEX "gray_code|moire_profilometry")  # no target reaches them
list(TRANSFORM MOIRE_FUZZ_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/)

# Coverage feedback from the library's code too (fuzzer-no-link), not just from the targets'.
# Eigen's own aligned allocator in instrumented code would meet Debian PCL's plain free() and ASan
# would report a bad free that is not one (scripts/sanitize.sh).
set(MOIRE_FUZZ_COMPILE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_library(moire_pcl_fuzz_core STATIC ${MOIRE_FUZZ_SOURCES})
target_include_directories(moire_pcl_fuzz_core PUBLIC ${PROJECT_SOURCE_DIR}/include ${PROJECT_BINARY_DIR}/include)
target_compile_features(moire_pcl_fuzz_core PUBLIC cxx_std_17)
target_compile_definitions(moire_pcl_fuzz_core PUBLIC EIGEN_MALLOC_ALREADY_ALIGNED=1)
target_compile_options(moire_pcl_fuzz_core PUBLIC ${MOIRE_FUZZ_COMPILE})
target_link_options(moire_pcl_fuzz_core INTERFACE -fsanitize=address,undefined)
target_link_libraries(moire_pcl_fuzz_core PUBLIC ${MOIRE_PCL_PCL_TARGETS} ${OpenCV_LIBS} Eigen3::Eigen)

add_custom_target(fuzz_targets)
foreach(target fuzz_rig_file fuzz_pcd fuzz_reconstruction)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE moire_pcl_fuzz_core)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_targets ${target})
endforeach()

# Writes the seed corpus (fuzz/corpus) from the hostile-input battery and a few rendered frames;
# run by hand when a seed is added (fuzz/README.md), never by CI.
add_executable(fuzz_make_seeds EXCLUDE_FROM_ALL make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE moire_pcl_fuzz_core)
target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests)
