#pragma once
/// \file Point cloud files: PCD or PLY written through a temporary file and a rename, so that a
/// failed write never leaves a partial cloud behind; PCD read with every header field checked.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <opencv2/core.hpp>

#include <string>

namespace moire_pcl {

enum class CloudFormat { PCD, PLY };

/// The format a cloud file name asks for: `.pcd` or `.ply` (any case). Throws ParameterError
/// naming the path for any other extension, so that apps refuse it before doing any work.
CloudFormat cloudFormatFor(const std::string& path);

/// Writes a cloud in the format its extension names (cloudFormatFor): PCD as savePCDAtomic does,
/// PLY through pcl::io::savePLYFile. Binary by default. Throws ParameterError for an unknown
/// extension (nothing is written), IoError when writing fails.
template <typename PointT>
void saveCloudAtomic(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary = true);

/// Writes a PCD file whatever the extension (binary by default, readable by pcl_viewer and every
/// PCD reader). Throws IoError. Instantiated for pcl::PointXYZ and pcl::PointXYZI.
template <typename PointT>
void savePCDAtomic(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary = true);

/// Reads a PCD file. Throws IoError naming the file when it is missing, empty, not a PCD file,
/// has no x/y/z fields or no points, or its data are truncated (never a silently empty cloud).
/// Every header field is checked before PCL allocates anything: VERSION, FIELDS/SIZE/TYPE/COUNT
/// (consistent, COUNT >= 1, the point type's own fields with its types), WIDTH x HEIGHT == POINTS
/// without wrap-around, at most 2^31 - 1 bytes of points, the sizes against the file's size
/// (binary), plausible compressed sizes (binary_compressed), and every ASCII value a number.
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr loadPCD(const std::string& path);

/// The z channel of an organized cloud as a CV_32F image (metres, NaN where no point).
template <typename PointT>
cv::Mat depthImage(const pcl::PointCloud<PointT>& cloud);

}  // namespace moire_pcl
