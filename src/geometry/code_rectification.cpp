#include "moire_pcl/geometry/code_rectification.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace moire_pcl {

namespace {

struct CodePixel {
  std::int64_t key;
  float x, y;
};

struct Centroid {
  std::int64_t key;
  cv::Point2f p;
  int n;
};

void checkCodeMaps(const cv::Mat& columns, const cv::Mat& rows, const char* view) {
  if (columns.empty() || columns.type() != CV_32SC1 || rows.type() != CV_32SC1 || columns.size() != rows.size())
    throw ImageError(std::string("code matching: the ") + view +
                     " view needs a column and a row code map, CV_32SC1, of one size");
}

// Centroids of the pixels of each (column, row) code, sorted by code.
std::vector<Centroid> centroids(const cv::Mat& columns, const cv::Mat& rows) {
  std::vector<CodePixel> px;
  px.reserve(columns.total());
  for (int v = 0; v < columns.rows; ++v) {
    const int* c = columns.ptr<int>(v);
    const int* r = rows.ptr<int>(v);
    for (int u = 0; u < columns.cols; ++u)
      if (c[u] >= 0 && r[u] >= 0)
        px.push_back({(static_cast<std::int64_t>(c[u]) << 32) | static_cast<std::uint32_t>(r[u]), float(u), float(v)});
  }
  std::sort(px.begin(), px.end(), [](const CodePixel& a, const CodePixel& b) { return a.key < b.key; });
  std::vector<Centroid> out;
  for (std::size_t i = 0; i < px.size();) {
    std::size_t j = i;
    double sx = 0, sy = 0;
    for (; j < px.size() && px[j].key == px[i].key; ++j) {
      sx += px[j].x;
      sy += px[j].y;
    }
    const int n = static_cast<int>(j - i);
    out.push_back({px[i].key, cv::Point2f(float(sx / n), float(sy / n)), n});
    i = j;
  }
  return out;
}

double percentile(std::vector<double> v, double q) {
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

cv::Point2d apply(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

}  // namespace

CodeCorrespondences matchCodeCentroids(const cv::Mat& left_columns, const cv::Mat& left_rows,
                                       const cv::Mat& right_columns, const cv::Mat& right_rows, int min_pixels) {
  checkCodeMaps(left_columns, left_rows, "left");
  checkCodeMaps(right_columns, right_rows, "right");
  const std::vector<Centroid> l = centroids(left_columns, left_rows), r = centroids(right_columns, right_rows);
  CodeCorrespondences m;
  for (std::size_t i = 0, j = 0; i < l.size() && j < r.size();) {
    if (l[i].key < r[j].key) {
      ++i;
    } else if (r[j].key < l[i].key) {
      ++j;
    } else {
      if (l[i].n >= min_pixels && r[j].n >= min_pixels) {
        m.left.push_back(l[i].p);
        m.right.push_back(r[j].p);
      }
      ++i;
      ++j;
    }
  }
  return m;
}

UncalibratedRectification UncalibratedRectification::compute(const CodeCorrespondences& matches, cv::Size image_size,
                                                             const Params& p) {
  if (!(p.ransac_threshold_px > 0) || !(p.min_inlier_ratio > 0 && p.min_inlier_ratio <= 1) || p.min_matches < 8 ||
      !std::isfinite(p.min_disparity_px))
    throw ParameterError("uncalibrated rectification: ransac_threshold_px > 0, min_inlier_ratio in (0, 1], "
                         "min_matches >= 8, finite min_disparity_px");
  if (image_size.width < 2 || image_size.height < 2) throw ParameterError("uncalibrated rectification: empty image size");
  if (matches.left.size() != matches.right.size()) throw ParameterError("uncalibrated rectification: unpaired matches");
  UncalibratedRectification r;
  r.size_ = image_size;
  r.matches_ = matches.size();
  if (matches.size() < p.min_matches)
    throw CalibrationError("uncalibrated rectification: " + std::to_string(matches.size()) + " code matches, " +
                           std::to_string(p.min_matches) + " needed (is the code decoded in both views?)");
  std::vector<cv::Point2f> il, ir;
  try {
    cv::Mat mask;
    const cv::Mat F = cv::findFundamentalMat(matches.left, matches.right, cv::FM_RANSAC, p.ransac_threshold_px, 0.999, mask);
    if (F.rows != 3 || F.cols != 3) throw CalibrationError("uncalibrated rectification: no fundamental matrix fits the matches");
    r.f_ = cv::Matx33d(F);
    for (std::size_t i = 0; i < matches.size(); ++i)
      if (mask.at<unsigned char>(static_cast<int>(i))) {
        il.push_back(matches.left[i]);
        ir.push_back(matches.right[i]);
      }
    r.inliers_ = il.size();
    if (r.inliers_ < p.min_matches || r.inliers_ < p.min_inlier_ratio * r.matches_)
      throw CalibrationError("uncalibrated rectification: " + std::to_string(r.inliers_) + " of " +
                             std::to_string(r.matches_) + " code matches fit one epipolar geometry; too few");
    // RANSAC's F comes from its best minimal sample; the inliers, all of them, fix it better
    // (normalised eight-point least squares).
    const cv::Mat F_all = cv::findFundamentalMat(il, ir, cv::FM_8POINT);
    const cv::Mat Fr = F_all.rows == 3 && F_all.cols == 3 ? F_all : F;
    r.f_ = cv::Matx33d(Fr);
    cv::Mat H1, H2;
    if (!cv::stereoRectifyUncalibrated(il, ir, Fr, image_size, H1, H2))
      throw CalibrationError("uncalibrated rectification: OpenCV found no rectifying homographies");
    r.h_left_ = cv::Matx33d(H1);
    r.h_right_ = cv::Matx33d(H2);
  } catch (const cv::Exception& e) {
    throw CalibrationError("uncalibrated rectification: " + e.msg);
  }
  // Keep the images' handedness: Hartley's homographies may turn both views half round (or
  // mirror their rows), which would turn rising edges into falling ones and reverse the rows.
  const cv::Point2d a = apply(r.h_left_, il.front()), b = apply(r.h_left_, il.front() + cv::Point2f(1, 0));
  const cv::Point2d c = apply(r.h_left_, il.front() + cv::Point2f(0, 1));
  const double W = image_size.width - 1, H = image_size.height - 1;
  const bool turned = b.x < a.x;
  // Rows run upwards after the homographies and the turn (a turn reverses them): mirror them back.
  const bool rows_up = turned ? c.y > a.y : c.y < a.y;
  cv::Matx33d fix = cv::Matx33d::eye();
  if (turned) fix = cv::Matx33d(-1, 0, W, 0, -1, H, 0, 0, 1) * fix;  // half a turn about the image centre
  if (rows_up) fix = cv::Matx33d(1, 0, 0, 0, -1, H, 0, 0, 1) * fix;
  r.h_left_ = fix * r.h_left_;
  r.h_right_ = fix * r.h_right_;
  std::vector<double> disparity(il.size());
  double sq = 0;
  for (std::size_t i = 0; i < il.size(); ++i) {
    const cv::Point2d ql = apply(r.h_left_, il[i]), qr = apply(r.h_right_, ir[i]);
    disparity[i] = ql.x - qr.x;
    sq += (ql.y - qr.y) * (ql.y - qr.y);
  }
  r.vertical_rms_px_ = std::sqrt(sq / il.size());
  if (!(r.vertical_rms_px_ <= 2.0))
    throw CalibrationError("uncalibrated rectification: the rectified matches are " + std::to_string(r.vertical_rms_px_) +
                           " px RMS apart vertically (a bad epipolar geometry)");
  // Disparities positive: shift the right view along its rows.
  const double lo = percentile(disparity, 0.01), shift = lo - p.min_disparity_px;
  r.h_right_ = cv::Matx33d(1, 0, shift, 0, 1, 0, 0, 0, 1) * r.h_right_;
  r.min_disparity_px_ = lo - shift;
  r.max_disparity_px_ = percentile(disparity, 0.99) - shift;
  return r;
}

cv::Mat UncalibratedRectification::warp(const cv::Mat& image, const cv::Matx33d& h) const {
  if (empty()) throw ParameterError("uncalibrated rectification: compute() it first");
  if (image.size() != size_)
    throw ImageError("uncalibrated rectification: the image is " + std::to_string(image.cols) + "x" +
                     std::to_string(image.rows) + ", the rectification is for " + std::to_string(size_.width) + "x" +
                     std::to_string(size_.height));
  cv::Mat out;
  cv::warpPerspective(image, out, cv::Mat(h), size_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

cv::Mat UncalibratedRectification::warpLeft(const cv::Mat& image) const { return warp(image, h_left_); }
cv::Mat UncalibratedRectification::warpRight(const cv::Mat& image) const { return warp(image, h_right_); }
cv::Point2d UncalibratedRectification::rectifyLeft(const cv::Point2d& q) const { return apply(h_left_, q); }
cv::Point2d UncalibratedRectification::rectifyRight(const cv::Point2d& q) const { return apply(h_right_, q); }

}  // namespace moire_pcl
