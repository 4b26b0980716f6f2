#include "moire_pcl/geometry/camera_model.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/calib3d.hpp>

#include <cmath>

namespace moire_pcl {

CameraModel::CameraModel(const Eigen::Matrix3d& K, std::vector<double> distortion, cv::Size size)
    : K_(K), dist_(std::move(distortion)), size_(size) {
  const auto n = dist_.size();
  if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
    throw ParameterError("camera distortion must have 0, 4, 5, 8, 12 or 14 coefficients, got " +
                         std::to_string(n));
  for (double d : dist_) has_distortion_ = has_distortion_ || d != 0.0;
}

cv::Matx33d CameraModel::cvK() const {
  cv::Matx33d k;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) k(r, c) = K_(r, c);
  return k;
}

cv::Mat CameraModel::cvDistortion() const {
  if (dist_.empty()) return cv::Mat();
  return cv::Mat(1, static_cast<int>(dist_.size()), CV_64F, const_cast<double*>(dist_.data())).clone();
}

Eigen::Vector2d CameraModel::distortNormalized(const Eigen::Vector2d& xy) const {
  if (!has_distortion_) return xy;
  if (dist_.size() == 14) {  // tilted sensor: let OpenCV do it
    std::vector<cv::Point3d> obj{{xy.x(), xy.y(), 1.0}};
    std::vector<cv::Point2d> img;
    cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Matx33d::eye(), cvDistortion(), img);
    return {img[0].x, img[0].y};
  }
  double k[12] = {0};
  for (size_t i = 0; i < dist_.size() && i < 12; ++i) k[i] = dist_[i];
  // OpenCV order: k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1 + k[0] * r2 + k[1] * r4 + k[4] * r6) / (1 + k[5] * r2 + k[6] * r4 + k[7] * r6);
  const double xd = x * radial + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x) + k[8] * r2 + k[9] * r4;
  const double yd = y * radial + k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y + k[10] * r2 + k[11] * r4;
  return {xd, yd};
}

bool CameraModel::project(const Eigen::Vector3d& X, Eigen::Vector2d& pixel) const {
  if (!(X.z() > 0)) return false;
  const Eigen::Vector2d d = distortNormalized({X.x() / X.z(), X.y() / X.z()});
  pixel.x() = K_(0, 0) * d.x() + K_(0, 1) * d.y() + K_(0, 2);
  pixel.y() = K_(1, 1) * d.y() + K_(1, 2);
  return true;
}

Eigen::Vector3d CameraModel::backproject(const Eigen::Vector2d& pixel) const {
  std::vector<Eigen::Vector3d> rays;
  backproject({cv::Point2d(pixel.x(), pixel.y())}, rays);
  return rays[0];
}

void CameraModel::backproject(const std::vector<cv::Point2d>& pixels,
                              std::vector<Eigen::Vector3d>& rays) const {
  rays.resize(pixels.size());
  // Undo K first (handles skew, which cv::undistortPoints ignores), then the distortion.
  const double fx = K_(0, 0), fy = K_(1, 1), s = K_(0, 1), cx = K_(0, 2), cy = K_(1, 2);
  std::vector<cv::Point2d> xd(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const double y = (pixels[i].y - cy) / fy;
    xd[i] = {(pixels[i].x - cx - s * y) / fx, y};
  }
  if (has_distortion_ && !pixels.empty()) {
    std::vector<cv::Point2d> xu;
    cv::undistortPoints(xd, xu, cv::Matx33d::eye(), cvDistortion(), cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
    xd.swap(xu);
  }
  for (size_t i = 0; i < pixels.size(); ++i) rays[i] = {xd[i].x, xd[i].y, 1.0};
}

}  // namespace moire_pcl
