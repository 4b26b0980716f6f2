cmake_minimum_required(VERSION 3.16)
# CXX only: PCL is found without VTK (cmake/moire_pclFindPCL.cmake), so VTK's MPI::MPI_C, which
# needs C, is never configured; a consumer's `project(X CXX)` works the same way.
project(moire_pcl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
include(GNUInstallDirs)

# The library is static by default; -DBUILD_SHARED_LIBS=ON builds libmoire_pcl.so (all code is
# position-independent either way, so the static library links into shared objects too).
option(BUILD_SHARED_LIBS "Build moire_pcl as a shared library" OFF)
if(BUILD_SHARED_LIBS)
  # Installed apps find the installed libmoire_pcl.so next to them, wherever the prefix is.
  file(RELATIVE_PATH _moire_pcl_bin_to_lib /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
  set(CMAKE_INSTALL_RPATH "$ORIGIN/${_moire_pcl_bin_to_lib}")
endif()
option(MOIRE_PCL_BUILD_TESTS "Build the unit and end-to-end tests" ON)
option(MOIRE_PCL_BUILD_APPS "Build the moire_* command-line apps" ON)
option(MOIRE_PCL_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(MOIRE_PCL_BUILD_EXAMPLES "Build the example programs" ON)
# libFuzzer targets (clang only; scripts/fuzz.sh configures a build of just those).
option(MOIRE_PCL_BUILD_FUZZ "Build the libFuzzer targets in fuzz/" OFF)

include(cmake/moire_pclFindPCL.cmake)  # only the PCL components used, without VTK/OpenNI
moire_pcl_find_pcl(REQUIRED)
set(MOIRE_PCL_OPENCV_COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(OpenCV 4 REQUIRED COMPONENTS ${MOIRE_PCL_OPENCV_COMPONENTS})
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost REQUIRED COMPONENTS program_options)

# ---------------------------------------------------------------------------------------------
# The library: one target per module (folder), as PCL has one per component, each linking only
# the modules below it, so that an include of a higher module's header fails to link (shared
# builds link with --no-undefined) and fails the `layering` test (tests/layering.cmake, which
# reads the graph written below). moire_pcl (moire_pcl::moire_pcl) is all of them.
#   common       exceptions, edge types, rig bounds, atomic file writes
#   fringe       image-only analysis: stripe edges, phase shifting, Gray code (no geometry)
#   geometry     cameras, projector, light planes, rectification, the rig and its file
#   io           images, clouds, frame sources, datasets (no reconstruction, no renderer)
#   reconstruction   images + rig -> cloud (the paper's matcher, stereo, dense, moire)
#   simulation   the virtual rig (scenes, rendering) and its frame source
#   filters, measurement   PCL-style filters; RANSAC shape measurement
#   grabber      pcl::Grabber: a frame source composed with a reconstructor
#   calibration  from images to a rig file
#   evaluation   ground truth, the paper's experiments, the scene family
set(MOIRE_PCL_MODULES)
set(MOIRE_PCL_SOURCES)  # every module's sources (fuzz/ picks its part from it)
set(MOIRE_PCL_MODULE_GRAPH "")
function(moire_pcl_add_module name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;DEPENDS")
  set(target moire_pcl_${name})
  if(arg_SOURCES)
    add_library(${target} ${arg_SOURCES})
    set(scope PUBLIC)
    set_target_properties(${target} PROPERTIES VERSION ${PROJECT_VERSION}
      SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
    if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
      target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
      # A shared module must find every symbol in the modules it declares (sanitized builds are
      # static: their runtime lives in the executable).
      if(BUILD_SHARED_LIBS AND NOT CMAKE_BUILD_TYPE STREQUAL "Sanitize")
        target_link_options(${target} PRIVATE -Wl,--no-undefined)
      endif()
    endif()
  else()
    add_library(${target} INTERFACE)
    set(scope INTERFACE)
  endif()
  add_library(moire_pcl::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  foreach(dep ${arg_DEPENDS})
    target_link_libraries(${target} ${scope} moire_pcl_${dep})
  endforeach()
  set(MOIRE_PCL_MODULES ${MOIRE_PCL_MODULES} ${name} PARENT_SCOPE)
  set(MOIRE_PCL_SOURCES ${MOIRE_PCL_SOURCES} ${arg_SOURCES} PARENT_SCOPE)
  set(MOIRE_PCL_MODULE_GRAPH "${MOIRE_PCL_MODULE_GRAPH}${name}: ${arg_DEPENDS}\n" PARENT_SCOPE)
endfunction()

moire_pcl_add_module(common SOURCES src/common/atomic_file.cpp)
# moire_pcl/version.h, generated from the project version.
configure_file(cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/moire_pcl/version.h @ONLY)
target_include_directories(moire_pcl_common PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The public headers use C++17 (std::optional, structured bindings): users are raised to it too.
target_compile_features(moire_pcl_common PUBLIC cxx_std_17)
# Only the PCL components the library uses (their include directories and definitions come with
# the targets): not ${PCL_LIBRARIES}, which adds VTK, Qt and OpenNI to every program. PUBLIC:
# the headers include PCL's io, filters and common headers, and the templates' impl/*.hpp
# (PCL_NO_PRECOMPILE) those of sample_consensus, segmentation, features and search.
target_link_libraries(moire_pcl_common PUBLIC ${MOIRE_PCL_PCL_TARGETS} ${OpenCV_LIBS} Eigen3::Eigen)

moire_pcl_add_module(fringe DEPENDS common SOURCES
  src/fringe/stripe_edge_detector.cpp
  src/fringe/phase_shift_decoder.cpp
  src/fringe/temporal_phase_unwrapper.cpp
  src/fringe/gray_code_decoder.cpp)
# The phase decoder's row loops vectorize only when sqrt need not set errno and float compares
# may be turned into selects (no FP exceptions are ever read here); not -ffast-math: NaN and
# rounding stay IEEE.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/fringe/phase_shift_decoder.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
endif()
moire_pcl_add_module(geometry DEPENDS common SOURCES
  src/geometry/camera_model.cpp
  src/geometry/projector_model.cpp
  src/geometry/stereo_moire_rig.cpp
  src/geometry/rectification.cpp
  src/geometry/projector_column_triangulator.cpp
  src/geometry/code_rectification.cpp)
moire_pcl_add_module(io DEPENDS fringe geometry SOURCES
  src/io/image_io.cpp
  src/io/cloud_io.cpp
  src/io/frame_source.cpp
  src/io/dataset.cpp
  src/io/dataset_layout.cpp
  src/io/video_capture_source.cpp)
moire_pcl_add_module(reconstruction DEPENDS fringe geometry SOURCES
  src/reconstruction/phase_stereo_reconstructor.cpp
  src/reconstruction/stereo_moire_reconstructor.cpp
  src/reconstruction/moire_profilometry.cpp
  src/reconstruction/stripe_stereo_reconstructor.cpp
  src/reconstruction/gray_code_stereo.cpp
  src/reconstruction/temporal_correlation_stereo.cpp
  src/reconstruction/stereo_reconstructor.cpp
  src/reconstruction/triangulation.cpp
  src/reconstruction/edge_curves.cpp)
moire_pcl_add_module(simulation DEPENDS geometry io SOURCES
  src/simulation/scene.cpp
  src/simulation/virtual_rig.cpp
  src/simulation/paper_scenes.cpp
  src/simulation/calibration_targets.cpp
  src/simulation/random_scenes.cpp
  src/simulation/simulated_source.cpp)
moire_pcl_add_module(filters DEPENDS geometry SOURCES src/filters/filters.cpp)
moire_pcl_add_module(measurement DEPENDS common SOURCES
  src/measurement/plane_measurement.cpp
  src/measurement/cylinder_measurement.cpp
  src/measurement/width_measurement.cpp
  src/measurement/shape_measurement.cpp)
moire_pcl_add_module(grabber DEPENDS io reconstruction SOURCES
  src/grabber/grabber_base.cpp
  src/grabber/stereo_moire_grabber.cpp
  src/grabber/stereo_moire_file_grabber.cpp)
moire_pcl_add_module(calibration DEPENDS fringe geometry io reconstruction SOURCES
  src/calibration/stereo_calibrator.cpp
  src/calibration/projector_calibrator.cpp)
moire_pcl_add_module(evaluation DEPENDS io reconstruction simulation measurement SOURCES
  src/evaluation/ground_truth_evaluator.cpp
  src/evaluation/disparity_comparison.cpp
  src/evaluation/paper_experiments.cpp
  src/evaluation/family_evaluation.cpp
  src/evaluation/experiment_report.cpp
  src/evaluation/row_picture.cpp)

# Sanitizer builds (scripts/sanitize.sh) are -O1. The renderer's ray casting is small Eigen
# expressions that only inlining makes fast: at -O1 under ASan it took nearly all of the
# instrumented tests' time (test_stripe_stereo 10 min). Those two files are built at -O2, still
# instrumented.
if(CMAKE_BUILD_TYPE STREQUAL "Sanitize")
  set_source_files_properties(src/simulation/scene.cpp src/simulation/virtual_rig.cpp PROPERTIES COMPILE_OPTIONS "-O2;-mllvm;-inline-threshold=2000")
endif()

# All modules: what apps, tests and most consumers link.
add_library(moire_pcl INTERFACE)
add_library(moire_pcl::moire_pcl ALIAS moire_pcl)
foreach(m ${MOIRE_PCL_MODULES})
  target_link_libraries(moire_pcl INTERFACE moire_pcl_${m})
endforeach()

# ---------------------------------------------------------------------------------------------
# The optional ROS 1 component (docs/ros.md): moire_pcl_ros (cloud, images and rig as ROS
# messages, bags written without a master), moire_ros_node, moire_grab --rosbag. AUTO builds it
# when Debian's ROS 1 packages are found; without them nothing else changes.
set(MOIRE_PCL_WITH_ROS AUTO CACHE STRING "Build the ROS 1 component: AUTO (when found), ON (required), OFF")
set_property(CACHE MOIRE_PCL_WITH_ROS PROPERTY STRINGS AUTO ON OFF)
set(MOIRE_PCL_HAVE_ROS FALSE)
if(NOT MOIRE_PCL_WITH_ROS STREQUAL "OFF")
  include(cmake/moire_pclFindROS.cmake)
  if(MOIRE_PCL_ROS_FOUND)
    set(MOIRE_PCL_HAVE_ROS TRUE)
    message(STATUS "ROS 1 found: building moire_pcl_ros, moire_ros_node and moire_grab --rosbag")
  else()
    string(REPLACE ";" ", " _moire_ros_missing "${MOIRE_PCL_ROS_MISSING}")
    if(MOIRE_PCL_WITH_ROS STREQUAL "ON")
      message(FATAL_ERROR "MOIRE_PCL_WITH_ROS=ON but not found: ${_moire_ros_missing}")
    endif()
    message(STATUS "ROS 1 not found (${_moire_ros_missing}): the ROS component is skipped")
  endif()
endif()
if(MOIRE_PCL_HAVE_ROS)
  add_library(moire_pcl_ros src/ros/ros_frames.cpp src/ros/ros1_messages.cpp src/ros/ros1_bag_writer.cpp)
  add_library(moire_pcl::moire_pcl_ros ALIAS moire_pcl_ros)
  # PUBLIC: ros1_messages.h shows ROS's message types.
  target_link_libraries(moire_pcl_ros PUBLIC moire_pcl_geometry moire_pcl_ros_deps)
  target_compile_definitions(moire_pcl_ros PUBLIC MOIRE_PCL_HAVE_ROS=1)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(moire_pcl_ros PRIVATE -Wall -Wextra -Wno-unused-parameter)
  endif()
  # Not exported (no headers installed): the shared library only, for the installed apps.
  if(BUILD_SHARED_LIBS)
    install(TARGETS moire_pcl_ros LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  endif()
endif()

# The module graph the layering test checks the includes against (the ROS component's module is
# declared here too, built or not: its sources are checked either way).
file(WRITE ${CMAKE_BINARY_DIR}/moire_pcl_modules.txt "${MOIRE_PCL_MODULE_GRAPH}ros: geometry\n")

# ---------------------------------------------------------------------------------------------
if(MOIRE_PCL_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(MOIRE_PCL_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(MOIRE_PCL_BUILD_TESTS)
  if(NOT MOIRE_PCL_BUILD_APPS)
    message(FATAL_ERROR "MOIRE_PCL_BUILD_TESTS needs MOIRE_PCL_BUILD_APPS (the end-to-end tests run the apps)")
  endif()
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MOIRE_PCL_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(MOIRE_PCL_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: bench/ is skipped")
  endif()
endif()

# ---------------------------------------------------------------------------------------------
# Install and export (find_package(moire_pcl) for downstream projects; README "Use it from your
# project"; tested by the package.consumer test)
include(CMakePackageConfigHelpers)
set(MOIRE_PCL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/moire_pcl)
set(_moire_pcl_module_targets ${MOIRE_PCL_MODULES})
list(TRANSFORM _moire_pcl_module_targets PREPEND moire_pcl_)
install(TARGETS moire_pcl ${_moire_pcl_module_targets} EXPORT moire_pclTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The ROS headers are left out: moire_pcl_ros is built for this tree's apps and tests, not yet
# installed or exported (docs/ros.md).
install(DIRECTORY include/moire_pcl DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN ros EXCLUDE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/moire_pcl/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/moire_pcl)
install(EXPORT moire_pclTargets NAMESPACE moire_pcl:: DESTINATION ${MOIRE_PCL_CMAKE_DIR})
configure_package_config_file(cmake/moire_pclConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/moire_pclConfig.cmake
  INSTALL_DESTINATION ${MOIRE_PCL_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/moire_pclConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/moire_pclConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/moire_pclConfigVersion.cmake
  cmake/moire_pclFindPCL.cmake
  DESTINATION ${MOIRE_PCL_CMAKE_DIR})
# Data and documentation: the dataset layouts (moire_dataset --layout), the rig-file reference and
# the other docs, the README, and the examples' sources (examples/CMakeLists.txt also builds them
# against the installed package: cmake -S <prefix>/share/doc/moire_pcl/examples).
install(DIRECTORY data/layouts DESTINATION ${CMAKE_INSTALL_DATADIR}/moire_pcl)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES examples/CMakeLists.txt examples/grabber_lambda.cpp examples/moire_mapping.cpp
  DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
