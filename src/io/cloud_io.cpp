#include "moire_pcl/io/cloud_io.h"

#include "moire_pcl/common/exceptions.h"

#include <pcl/io/pcd_io.h>

#include <cstdio>
#include <fstream>

namespace moire_pcl {

template <typename PointT>
void savePCDAtomic(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary) {
  if (cloud.empty()) throw IoError("refusing to write an empty cloud to '" + path + "'");
  const std::string tmp = path + ".tmp.pcd";
  int rc = -1;
  try {
    pcl::PCDWriter w;
    rc = binary ? w.writeBinary(tmp, cloud) : w.writeASCII(tmp, cloud);
  } catch (const std::exception& e) {
    std::remove(tmp.c_str());
    throw IoError("cannot write cloud '" + path + "': " + e.what());
  }
  if (rc != 0 || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw IoError("cannot write cloud '" + path + "'");
  }
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr loadPCD(const std::string& path) {
  if (!std::ifstream(path)) throw IoError("cannot open cloud '" + path + "'");
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  int rc = -1;
  try {
    rc = pcl::io::loadPCDFile(path, *c);
  } catch (const std::exception& e) {
    throw IoError("cannot read cloud '" + path + "': " + e.what());
  }
  if (rc != 0) throw IoError("cannot read cloud '" + path + "'");
  return c;
}

template <typename PointT>
cv::Mat depthImage(const pcl::PointCloud<PointT>& cloud) {
  const int H = static_cast<int>(cloud.height), W = static_cast<int>(cloud.width);
  cv::Mat d(H, W, CV_32F);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) d.at<float>(v, u) = cloud.points[static_cast<size_t>(v) * W + u].z;
  return d;
}

#define MOIRE_INSTANTIATE_CLOUD_IO(T)                                                        \
  template void savePCDAtomic<T>(const std::string&, const pcl::PointCloud<T>&, bool);       \
  template pcl::PointCloud<T>::Ptr loadPCD<T>(const std::string&);                           \
  template cv::Mat depthImage<T>(const pcl::PointCloud<T>&);
MOIRE_INSTANTIATE_CLOUD_IO(pcl::PointXYZ)
MOIRE_INSTANTIATE_CLOUD_IO(pcl::PointXYZI)

}  // namespace moire_pcl
