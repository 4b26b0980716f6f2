// libFuzzer target: the PCD reader (loadPCD, src/io/cloud_io.cpp) on the input bytes as a file,
// for both point types the library instantiates. A cloud it returns must hold what its header
// claimed: WIDTH x HEIGHT points, at least one.
#include "fuzz_common.h"

#include "moire_pcl/io/cloud_io.h"

#include <pcl/console/print.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>

using namespace moire_pcl;

template <typename PointT>
void load(const std::string& path) {
  fuzz::expectOnlyLibraryErrors([&] {
    const auto cloud = loadPCD<PointT>(path);
    fuzz::require(cloud != nullptr, "loadPCD returned no cloud");
    fuzz::require(!cloud->empty(), "loadPCD returned an empty cloud");
    fuzz::require(static_cast<std::size_t>(cloud->width) * cloud->height == cloud->size(),
                  "loadPCD returned WIDTH x HEIGHT != its number of points");
    if (fuzz::verbose()) std::fprintf(stderr, "fuzz: read %zu points\n", cloud->size());
  });
}

// PCL's reader reports every refused header on stderr: thousands of lines a second.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (!fuzz::verbose()) pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fuzz::ScratchFile scratch(".pcd");
  scratch.write(data, size);
  load<pcl::PointXYZ>(scratch.path());
  load<pcl::PointXYZI>(scratch.path());
  return 0;
}
