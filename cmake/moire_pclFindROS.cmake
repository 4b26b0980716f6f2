# Finds the ROS 1 pieces the optional moire_pcl_ros component uses (Debian's packages
# libroscpp-dev, librosbag-storage-dev, libsensor-msgs-dev, libtf2-msgs-dev,
# libpcl-conversions-dev), and nothing more. Included by moire_pcl's CMakeLists.txt.
#
# Why not find_package(roscpp rosbag_storage ...) (catkin's CMake configs): on Debian,
# rosbag_storageConfig.cmake finds pluginlib, whose config is ROS 2's (ament) and runs a Python
# script that needs ament_package in the first python3 on PATH (it fails under pyenv). Nor plain
# pkg-config for all of it: rosbag_storage.pc requires a pluginlib.pc that Debian does not ship,
# and pcl_conversions.pc links VTK, OpenNI and Qt. So: roscpp through pkg-config (its .pc is
# complete), the message packages and pcl_conversions as headers (they are header-only), and
# rosbag_storage as one library plus the ROS 2 include folders its bag.h reaches through
# pluginlib (class_loader, ament_index_cpp, rcpputils, rcutils), each found by a header it
# includes.
#
# Sets MOIRE_PCL_ROS_FOUND, MOIRE_PCL_ROS_MISSING (what was not found, for the message) and, when
# found, the imported target moire_pcl_ros_deps (include folders and libraries to link).
set(MOIRE_PCL_ROS_FOUND FALSE)
set(MOIRE_PCL_ROS_MISSING)

find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(MOIRE_PCL_ROSCPP QUIET IMPORTED_TARGET roscpp)
endif()
if(NOT MOIRE_PCL_ROSCPP_FOUND)
  list(APPEND MOIRE_PCL_ROS_MISSING "roscpp (pkg-config; libroscpp-dev)")
endif()

# header | folder under the include root it may sit in | package that ships it
set(_moire_ros_headers
  "rosbag/bag.h||librosbag-storage-dev"
  "sensor_msgs/PointCloud2.h||libsensor-msgs-dev"
  "tf2_msgs/TFMessage.h||libtf2-msgs-dev"
  "pcl_conversions/pcl_conversions.h||libpcl-conversions-dev"
  "pluginlib/class_loader.hpp|pluginlib|pluginlib-dev"
  "class_loader/multi_library_class_loader.hpp|class_loader|libclass-loader-dev"
  "ament_index_cpp/get_resource.hpp|ament_index_cpp|libament-index-cpp-dev"
  "rcpputils/shared_library.hpp|rcpputils|librcpputils-dev"
  "rcutils/logging_macros.h|rcutils|librcutils-dev")
set(_moire_ros_include_dirs)
foreach(_moire_ros_entry IN LISTS _moire_ros_headers)
  string(REPLACE "|" ";" _moire_ros_entry "${_moire_ros_entry}")
  list(GET _moire_ros_entry 0 _moire_ros_header)
  list(GET _moire_ros_entry 1 _moire_ros_suffix)
  list(GET _moire_ros_entry 2 _moire_ros_package)
  string(MAKE_C_IDENTIFIER "${_moire_ros_header}" _moire_ros_var)
  if(_moire_ros_suffix)
    find_path(MOIRE_PCL_ROS_INCLUDE_${_moire_ros_var} ${_moire_ros_header} PATH_SUFFIXES ${_moire_ros_suffix})
  else()
    find_path(MOIRE_PCL_ROS_INCLUDE_${_moire_ros_var} ${_moire_ros_header})
  endif()
  mark_as_advanced(MOIRE_PCL_ROS_INCLUDE_${_moire_ros_var})
  if(MOIRE_PCL_ROS_INCLUDE_${_moire_ros_var})
    list(APPEND _moire_ros_include_dirs ${MOIRE_PCL_ROS_INCLUDE_${_moire_ros_var}})
  else()
    list(APPEND MOIRE_PCL_ROS_MISSING "${_moire_ros_header} (${_moire_ros_package})")
  endif()
endforeach()
list(REMOVE_DUPLICATES _moire_ros_include_dirs)

# bag.h's inline code logs through console_bridge: it is linked directly, not only through
# librosbag_storage.
find_library(MOIRE_PCL_ROSBAG_STORAGE_LIBRARY rosbag_storage)
find_library(MOIRE_PCL_CONSOLE_BRIDGE_LIBRARY console_bridge)
mark_as_advanced(MOIRE_PCL_ROSBAG_STORAGE_LIBRARY MOIRE_PCL_CONSOLE_BRIDGE_LIBRARY)
if(NOT MOIRE_PCL_ROSBAG_STORAGE_LIBRARY)
  list(APPEND MOIRE_PCL_ROS_MISSING "librosbag_storage (librosbag-storage-dev)")
endif()
if(NOT MOIRE_PCL_CONSOLE_BRIDGE_LIBRARY)
  list(APPEND MOIRE_PCL_ROS_MISSING "libconsole_bridge (libconsole-bridge-dev)")
endif()

if(NOT MOIRE_PCL_ROS_MISSING)
  set(MOIRE_PCL_ROS_FOUND TRUE)
  if(NOT TARGET moire_pcl_ros_deps)
    add_library(moire_pcl_ros_deps INTERFACE IMPORTED)
    # SYSTEM: ROS's headers are not ours to warn about.
    set_target_properties(moire_pcl_ros_deps PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${_moire_ros_include_dirs}"
      INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${_moire_ros_include_dirs}"
      INTERFACE_LINK_LIBRARIES "PkgConfig::MOIRE_PCL_ROSCPP;${MOIRE_PCL_ROSBAG_STORAGE_LIBRARY};${MOIRE_PCL_CONSOLE_BRIDGE_LIBRARY}")
  endif()
endif()
unset(_moire_ros_headers)
unset(_moire_ros_include_dirs)
