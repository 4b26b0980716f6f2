#include "moire_pcl/io/cloud_io.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/io/atomic_file.h"

#include <pcl/io/pcd_io.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace moire_pcl {

template <typename PointT>
void savePCDAtomic(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary) {
  if (cloud.empty()) throw IoError("refusing to write an empty cloud to '" + path + "'");
  const std::string tmp = temporaryPathFor(path, ".pcd");  // same directory: the rename stays atomic
  int rc = -1;
  try {
    pcl::PCDWriter w;
    rc = binary ? w.writeBinary(tmp, cloud) : w.writeASCII(tmp, cloud);
  } catch (const std::exception& e) {
    std::remove(tmp.c_str());
    throw IoError("cannot write cloud '" + path + "': " + e.what());
  }
  if (rc != 0) {
    std::remove(tmp.c_str());
    throw IoError("cannot write cloud '" + path + "'");
  }
  commitTemporaryFile(tmp, path);
}

namespace {
// PCL's reader trusts its input: a zero-byte file crashes it, and junk can reach its parsers. So
// the header is checked here first, just enough to know that PCL is handed a PCD file.
void checkPCDHeader(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw IoError("cannot open cloud '" + path + "': no such file");
  if (!fs::is_regular_file(st)) throw IoError("cannot open cloud '" + path + "': not a file");
  const auto bytes = fs::file_size(path, ec);
  if (ec) throw IoError("cannot open cloud '" + path + "': " + ec.message());
  if (bytes == 0) throw IoError("cloud '" + path + "' is empty (0 bytes)");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("cannot open cloud '" + path + "'");
  static const std::set<std::string> keys = {"VERSION", "FIELDS", "COLUMNS", "SIZE",   "TYPE",  "COUNT",
                                             "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  bool fields_xyz = false;
  std::string line;
  // The header is a few hundred bytes; a "line" of more than 4 KiB is binary junk.
  for (int n = 0; n < 64 && std::getline(f, line) && line.size() < 4096; ++n) {
    std::istringstream in(line);
    std::string key;
    if (!(in >> key) || key[0] == '#') continue;
    if (!keys.count(key))
      throw IoError("cloud '" + path + "' is not a PCD file (unexpected header line '" + line.substr(0, 40) + "')");
    if (key == "FIELDS" || key == "COLUMNS") {
      std::set<std::string> names;
      for (std::string name; in >> name;) names.insert(name);
      fields_xyz = names.count("x") && names.count("y") && names.count("z");
    }
    if (key == "DATA") {
      if (!fields_xyz) throw IoError("cloud '" + path + "' has no x, y, z fields");
      return;
    }
  }
  throw IoError("cloud '" + path + "' is not a PCD file (no complete header)");
}
}  // namespace

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr loadPCD(const std::string& path) {
  checkPCDHeader(path);
  pcl::PCDReader reader;
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  try {
    pcl::PCLPointCloud2 header;
    if (reader.readHeader(path, header) != 0) throw IoError("cannot read cloud '" + path + "': invalid PCD header");
    const std::size_t expected = static_cast<std::size_t>(header.width) * header.height;
    if (expected == 0) throw IoError("cloud '" + path + "' has no points");
    if (reader.read(path, *c) != 0 || c->size() != expected)
      throw IoError("cannot read cloud '" + path + "': truncated or corrupt data");
  } catch (const IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw IoError("cannot read cloud '" + path + "': " + e.what());
  }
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
