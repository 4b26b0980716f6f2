#include "moire_pcl/geometry/rectification.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

namespace moire_pcl {

StereoRectification::StereoRectification(const StereoMoireRig& rig) : StereoRectification(rig, Params()) {}

StereoRectification::StereoRectification(const StereoMoireRig& rig, const Params& params)
    : size_(rig.left().imageSize()) {
  if (rig.isRowAligned(params.row_aligned_tolerance)) {
    identity_ = true;
    fx_ = rig.left().fx();
    fy_ = rig.left().fy();
    cx_l_ = rig.left().cx();
    cx_r_ = rig.right().cx();
    cy_ = rig.left().cy();
    baseline_ = -rig.T().x();
    if (!(baseline_ > 0))
      throw RigError("T", "the right camera must be to the right of the left camera (T.x < 0)");
    return;
  }
  identity_ = false;
  cv::Mat R(3, 3, CV_64F), T(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    T.at<double>(r) = rig.T()[r];
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = rig.R()(r, c);
  }
  const cv::Mat K1(rig.left().cvK()), K2(rig.right().cvK());
  const cv::Mat D1 = rig.left().cvDistortion(), D2 = rig.right().cvDistortion();
  cv::Mat R1, R2, P1, P2, Q;
  // OpenCV reports a degenerate rig (singular K, bad distortion vector, empty image size) as a
  // cv::Exception; the library's callers catch its own typed errors only.
  try {
    cv::stereoRectify(K1, D1, K2, D2, size_, R, T, R1, R2, P1, P2, Q, 0, params.alpha, size_);
  } catch (const cv::Exception& e) {
    throw RigError("M1", std::string("the cameras cannot be rectified (M1, D1, M2, D2, R, T): ") + e.what());
  }
  if (std::abs(P2.at<double>(1, 3)) > std::abs(P2.at<double>(0, 3)))
    throw RigError("T", "the baseline is mostly vertical; the reconstruction needs a horizontal one");
  fx_ = P1.at<double>(0, 0);
  fy_ = P1.at<double>(1, 1);
  cx_l_ = P1.at<double>(0, 2);
  cx_r_ = P2.at<double>(0, 2);
  cy_ = P1.at<double>(1, 2);
  baseline_ = -P2.at<double>(0, 3) / P2.at<double>(0, 0);
  if (!(baseline_ > 0))
    throw RigError("T", "the right camera must be to the right of the left camera (rectified T.x < 0)");
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R1_(r, c) = R1.at<double>(r, c);
  try {
    cv::initUndistortRectifyMap(K1, D1, R1, P1, size_, CV_16SC2, map_l1_, map_l2_);
    cv::initUndistortRectifyMap(K2, D2, R2, P2, size_, CV_16SC2, map_r1_, map_r2_);
  } catch (const cv::Exception& e) {
    throw RigError("M1", std::string("no rectification maps for the cameras (M1, D1, M2, D2): ") + e.what());
  }
}

namespace {
void remapChecked(const cv::Mat& in, cv::Mat& out, const cv::Mat& m1, const cv::Mat& m2, const char* camera) {
  try {
    cv::remap(in, out, m1, m2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  } catch (const cv::Exception& e) {
    throw ImageError(std::string("the ") + camera + " image cannot be rectified: " + e.what());
  }
}
}  // namespace

void StereoRectification::rectifyLeft(const cv::Mat& in, cv::Mat& out) const {
  if (identity_) out = in;
  else remapChecked(in, out, map_l1_, map_l2_, "left");
}

void StereoRectification::rectifyRight(const cv::Mat& in, cv::Mat& out) const {
  if (identity_) out = in;
  else remapChecked(in, out, map_r1_, map_r2_, "right");
}

Eigen::Vector4d StereoRectification::planeToRectified(const Eigen::Vector4d& p) const {
  Eigen::Vector4d q;
  q.head<3>() = R1_ * p.head<3>();  // rotation about the left camera centre keeps d
  q[3] = p[3];
  return q;
}

void StereoRectification::checkImage(const cv::Mat& m, const std::string& what) const {
  if (m.empty()) throw ImageError(what + " is empty");
  if (m.channels() != 1 || (m.depth() != CV_8U && m.depth() != CV_16U))
    throw ImageError(what + " must be 8- or 16-bit grayscale");
  if (m.size() != size_)
    throw ImageError(what + " is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + " but the rig's cameras are " +
                     std::to_string(size_.width) + "x" + std::to_string(size_.height));
}

void StereoRectification::checkPair(const cv::Mat& left, const cv::Mat& right) const {
  checkImage(left, "left image");
  checkImage(right, "right image");
  if (left.depth() != right.depth()) throw ImageError("left and right images must have the same bit depth");
}

}  // namespace moire_pcl
