# A downstream project built against the installed package (the package.consumer test,
# tests/package_consumer.cmake): CXX only, as a plain C++ project declares itself, and C++14 by
# its own setting, so that only moire_pcl's exported cxx_std_17 can raise it to what the headers
# need. The test sets CMAKE_C_COMPILER to a path that does not exist, so anything that enables C
# (VTK's MPI::MPI_C did) fails the configure.
cmake_minimum_required(VERSION 3.16)
project(consumer CXX)
set(CMAKE_CXX_STANDARD 14)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(moire_pcl REQUIRED)

add_executable(consumer consumer.cpp header_only_pcl.cpp header_only_moire.cpp)
# The modules it uses, not all of them (moire_pcl::moire_pcl): the exported module targets must
# bring what their headers need, each with the modules below it.
target_link_libraries(consumer PRIVATE moire_pcl::grabber moire_pcl::simulation moire_pcl::filters
                      moire_pcl::measurement)
target_compile_definitions(consumer PRIVATE EXPECTED_VERSION="${moire_pcl_VERSION}")
# Header-only instantiation for point types the library is not compiled for, one file per define.
set_source_files_properties(header_only_pcl.cpp PROPERTIES COMPILE_DEFINITIONS PCL_NO_PRECOMPILE)
set_source_files_properties(header_only_moire.cpp PROPERTIES COMPILE_DEFINITIONS MOIRE_PCL_NO_PRECOMPILE)
