# Example programs. grabber_lambda includes only the public headers; moire_mapping needs OctoMap.
# Built with the project, or on their own against the installed package (they are installed into
# <prefix>/share/doc/moire_pcl/examples):
#   cmake -S <prefix>/share/doc/moire_pcl/examples -B build-examples -DCMAKE_PREFIX_PATH=<prefix>
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.16)
  project(moire_pcl_examples CXX)
  find_package(moire_pcl REQUIRED)
  find_package(Boost REQUIRED COMPONENTS program_options)
endif()

add_executable(grabber_lambda grabber_lambda.cpp)
target_link_libraries(grabber_lambda PRIVATE moire_pcl::moire_pcl)

find_package(octomap QUIET)
if(octomap_FOUND OR OCTOMAP_FOUND)
  add_executable(moire_mapping moire_mapping.cpp)
  target_include_directories(moire_mapping SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(moire_mapping PRIVATE moire_pcl::moire_pcl Boost::program_options ${OCTOMAP_LIBRARIES})
  if(NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
    set(MOIRE_HAVE_OCTOMAP ON PARENT_SCOPE)
    set(OCTOMAP_INCLUDE_DIRS ${OCTOMAP_INCLUDE_DIRS} PARENT_SCOPE)
    set(OCTOMAP_LIBRARIES ${OCTOMAP_LIBRARIES} PARENT_SCOPE)
  endif()
else()
  message(STATUS "OctoMap not found: the moire_mapping example is skipped")
endif()
