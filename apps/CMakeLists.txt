# Thin command-line front ends: parse options, call the library, report.
foreach(app moire_scan moire_grab moire_calibrate moire_measure moire_experiments moire_dataset moire_eval)
  add_executable(${app} ${app}.cpp)
  target_link_libraries(${app} PRIVATE moire_pcl Boost::program_options)
endforeach()
install(TARGETS moire_scan moire_grab moire_calibrate moire_measure moire_experiments moire_dataset moire_eval RUNTIME DESTINATION bin)

# The ROS 1 component (docs/ros.md): moire_grab --rosbag, and the node. Without it, --rosbag is
# refused with a message (MOIRE_PCL_HAVE_ROS is not defined).
if(TARGET moire_pcl_ros)
  target_link_libraries(moire_grab PRIVATE moire_pcl_ros)
  add_executable(moire_ros_node moire_ros_node.cpp)
  target_link_libraries(moire_ros_node PRIVATE moire_pcl moire_pcl_ros Boost::program_options)
  install(TARGETS moire_ros_node RUNTIME DESTINATION bin)
endif()
