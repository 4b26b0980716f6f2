#pragma once
/// \file A reconstructed stripe edge (EdgeMatch) and how matches become a PCL cloud.
#include "moire_pcl/common/stereo_frame.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>  // pcl::traits::has_intensity_v

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace moire_pcl {

/// One reconstructed edge point, in rectified image coordinates.
struct EdgeMatch {
  float x_left = 0, x_right = 0;  ///< sub-pixel columns of the two edges (x_right NaN: one camera)
  int row = 0;                    ///< image row (rectified)
  int plane = -1;                 ///< index into StereoMoireRig::lightPlanes(), -1 if none
  float residual_px = 0;          ///< observed minus predicted left position
  float tolerance_px = 0;         ///< the gate the residual passed
  float order_spacing_px = 0;     ///< distance in the left image to the next fringe order's prediction
  float intensity = 0;            ///< bright level of the edge (grey levels, 8-bit scale)
  Eigen::Vector3f point_mm = Eigen::Vector3f::Zero();  ///< left-camera frame
};

namespace detail {
template <typename PointT>
void setFromMatch(PointT& p, const EdgeMatch& m) {
  p.x = m.point_mm.x() * 1e-3f;
  p.y = m.point_mm.y() * 1e-3f;
  p.z = m.point_mm.z() * 1e-3f;
  if constexpr (pcl::traits::has_intensity_v<PointT>) p.intensity = m.intensity;
}
template <typename PointT>
void setInvalid(PointT& p) {
  p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
  if constexpr (pcl::traits::has_intensity_v<PointT>) p.intensity = 0.0f;
}
/// An organized grid-sized cloud of NaN points.
template <typename PointT>
void allInvalid(cv::Size grid, pcl::PointCloud<PointT>& cloud) {
  PointT invalid;
  setInvalid(invalid);
  cloud.points.assign(static_cast<size_t>(grid.width) * grid.height, invalid);
  cloud.width = static_cast<std::uint32_t>(grid.width);
  cloud.height = static_cast<std::uint32_t>(grid.height);
  cloud.is_dense = false;
}
/// Index of a match's pixel on the grid, -1 outside.
inline long gridIndex(const EdgeMatch& m, cv::Size grid) {
  const long u = std::lround(m.x_left);
  if (u < 0 || u >= grid.width || m.row < 0 || m.row >= grid.height) return -1;
  return static_cast<long>(m.row) * grid.width + u;
}
/// Writes the matches into an all-NaN organized cloud; two edges in one pixel: the first stays.
template <typename PointT>
void scatter(const std::vector<EdgeMatch>& matches, cv::Size grid, pcl::PointCloud<PointT>& cloud,
             std::vector<int>* written) {
  if (written) written->clear();
  for (const EdgeMatch& m : matches) {
    const long i = gridIndex(m, grid);
    if (i < 0 || std::isfinite(cloud.points[i].z)) continue;
    setFromMatch(cloud.points[i], m);
    if (written) written->push_back(static_cast<int>(i));
  }
}
}  // namespace detail

/// Writes matches into `cloud` in metres: organized on a `grid`-sized image (point at
/// (round(x_left), row), NaN elsewhere, is_dense = false), or as a plain list of points.
/// Intensity is set for point types that have it.
template <typename PointT>
void matchesToCloud(const std::vector<EdgeMatch>& matches, cv::Size grid, bool organized,
                    pcl::PointCloud<PointT>& cloud) {
  if (!organized) {
    cloud.points.resize(matches.size());
    for (size_t i = 0; i < matches.size(); ++i) detail::setFromMatch(cloud.points[i], matches[i]);
    cloud.width = static_cast<std::uint32_t>(matches.size());
    cloud.height = 1;
    cloud.is_dense = true;
    return;
  }
  detail::allInvalid(grid, cloud);
  detail::scatter(matches, grid, cloud, nullptr);
}

/// matchesToCloud(organized) for a cloud reused frame after frame: when `cloud` already has the
/// grid's shape, only the points the previous call wrote (`written`) are reset to NaN, so a frame
/// costs its matches rather than every pixel (a 640x480 XYZI cloud is 10 MB to refill). Pass an
/// empty `written` with a fresh cloud; it is updated. Between calls the cloud must not be
/// written by anything else (its points would not be in `written` and would stay).
template <typename PointT>
void updateOrganizedCloud(const std::vector<EdgeMatch>& matches, cv::Size grid, pcl::PointCloud<PointT>& cloud,
                          std::vector<int>& written) {
  const bool same_shape = cloud.width == static_cast<std::uint32_t>(grid.width) &&
                          cloud.height == static_cast<std::uint32_t>(grid.height) &&
                          cloud.size() == static_cast<size_t>(grid.width) * grid.height;
  if (same_shape) {
    for (int i : written) detail::setInvalid(cloud.points[i]);
    cloud.is_dense = false;
  } else {
    detail::allInvalid(grid, cloud);
  }
  detail::scatter(matches, grid, cloud, &written);
}

/// Stamp, sequence number, frame id and sensor pose of a frame, onto its cloud.
template <typename PointT>
void setCloudHeader(const FrameHeader& frame, const std::string& frame_id, pcl::PointCloud<PointT>& cloud) {
  cloud.header.stamp = frame.stamp_us;
  cloud.header.seq = frame.seq;
  cloud.header.frame_id = frame_id;
  cloud.sensor_origin_ = frame.sensor_origin;
  cloud.sensor_orientation_ = frame.sensor_orientation;
}
template <typename PointT>
void setCloudHeader(const StereoFrame& frame, const std::string& frame_id, pcl::PointCloud<PointT>& cloud) {
  setCloudHeader(headerOf(frame), frame_id, cloud);
}

}  // namespace moire_pcl
