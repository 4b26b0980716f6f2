#include "moire_pcl/geometry/projector_column_triangulator.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace moire_pcl {

ProjectorColumnTriangulator::ProjectorColumnTriangulator(const StereoMoireRig& rig)
    : projector_(rig.projector()), size_(rig.left().imageSize()) {
  std::vector<cv::Point2d> pixels;
  pixels.reserve(static_cast<std::size_t>(size_.area()));
  for (int y = 0; y < size_.height; ++y)
    for (int x = 0; x < size_.width; ++x) pixels.emplace_back(x, y);
  std::vector<Eigen::Vector3d> rays;
  rig.left().backproject(pixels, rays);
  rays_.create(size_, CV_64FC3);
  for (int y = 0; y < size_.height; ++y) {
    cv::Vec3d* row = rays_.ptr<cv::Vec3d>(y);
    for (int x = 0; x < size_.width; ++x) {
      const Eigen::Vector3d& d = rays[static_cast<std::size_t>(y) * size_.width + x];
      row[x] = cv::Vec3d(d.x() / d.z(), d.y() / d.z(), 1.0);
    }
  }
}

Eigen::Vector3d ProjectorColumnTriangulator::ray(int x, int y) const {
  const cv::Vec3d& d = rays_.at<cv::Vec3d>(y, x);
  return {d[0], d[1], d[2]};
}

void ProjectorColumnTriangulator::depth(const cv::Mat& column, cv::Mat& depth_mm) const {
  if (column.size() != size_ || (column.type() != CV_32F && column.type() != CV_64F))
    throw ImageError("projector column map must be CV_32F or CV_64F of the left image's size (" +
                     std::to_string(size_.width) + "x" + std::to_string(size_.height) + ")");
  depth_mm.create(size_, CV_32F);
  const bool dbl = column.type() == CV_64F;
  const Eigen::Matrix3d& R = projector_.R();
  const Eigen::Vector3d& T = projector_.T();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::parallel_for_(cv::Range(0, size_.height), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      const cv::Vec3d* rays = rays_.ptr<cv::Vec3d>(y);
      float* out = depth_mm.ptr<float>(y);
      for (int x = 0; x < size_.width; ++x) {
        const double u = dbl ? column.ptr<double>(y)[x] : column.ptr<float>(y)[x];
        out[x] = nan;
        if (!std::isfinite(u)) continue;
        const Eigen::Vector4d plane = projector_.columnPlane(u);
        const Eigen::Vector3d d(rays[x][0], rays[x][1], rays[x][2]);
        const double den = plane.head<3>().dot(d);
        if (!(std::abs(den) > 1e-12)) continue;  // the ray lies in the plane
        const double t = -plane[3] / den;        // the ray's z is 1: t is the depth
        // In front of the camera and of the projector (the plane also holds the column's
        // points behind the projector).
        if (!(t > 0) || !((R * (t * d) + T).z() > 0)) continue;
        out[x] = static_cast<float>(t);
      }
    }
  });
}

}  // namespace moire_pcl
