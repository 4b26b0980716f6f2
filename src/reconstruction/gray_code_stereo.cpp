#include "moire_pcl/reconstruction/gray_code_stereo.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/reconstruction/triangulation.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <unordered_map>

namespace moire_pcl {

GrayCodeStereo::GrayCodeStereo(const StereoMoireRig& rig) : GrayCodeStereo(rig, Params()) {}

GrayCodeStereo::GrayCodeStereo(const StereoMoireRig& rig, const Params& params) : rig_(rig), params_(params) {
  rig_.validate();
  rect_ = StereoRectification(rig_, params.rectification);
}

GrayCodeSequence GrayCodeStereo::rectified(const GrayCodeSequence& s, bool left) const {
  GrayCodeSequence o;
  auto r = [&](const cv::Mat& in) {
    if (in.empty()) return cv::Mat();
    if (in.size() != rect_.imageSize())
      throw ImageError("Gray code image is " + std::to_string(in.cols) + "x" + std::to_string(in.rows) +
                       ", the rig's cameras are " + std::to_string(rect_.imageSize().width) + "x" +
                       std::to_string(rect_.imageSize().height));
    cv::Mat out;
    if (left) rect_.rectifyLeft(in, out);
    else rect_.rectifyRight(in, out);
    return out;
  };
  for (const auto& m : s.normal) o.normal.push_back(r(m));
  for (const auto& m : s.inverse) o.inverse.push_back(r(m));
  o.white = r(s.white);
  o.black = r(s.black);
  return o;
}

cv::Mat GrayCodeStereo::disparity(const GrayCodeSequence& left_in, const GrayCodeSequence& right_in) const {
  const GrayCodeSequence L = rectified(left_in, true), R = rectified(right_in, false);
  const GrayCodeDecoder dec(params_.decoder);
  const cv::Mat cl = dec.decode(L.normal, L.inverse, L.white, L.black);
  const cv::Mat cr = dec.decode(R.normal, R.inverse, R.white, R.black);
  if (params_.method == Params::Method::CodeCentroid) return centroidDisparity(cl, cr);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat disp(cl.size(), CV_32F, cv::Scalar(nan));
  const float max_gap = static_cast<float>(params_.max_gap_px);
  const float max_jump = 0.5f, max_slope = 0.5f;  // px, and px of disparity per px along the row
  for (int v = 0; v < cl.rows; ++v) {
    const auto bl = dec.boundaries(cl, L.normal, L.inverse, v);
    const auto br = dec.boundaries(cr, R.normal, R.inverse, v);
    // Right boundaries by id; an id seen twice in a row (noise) is not trusted.
    std::unordered_map<long, float> right;
    std::unordered_map<long, int> seen;
    auto id = [](const CodeBoundary& b) { return (static_cast<long>(std::min(b.code_before, b.code_after)) << 1) | (b.code_after > b.code_before); };
    for (const auto& b : br) {
      right[id(b)] = b.x;
      ++seen[id(b)];
    }
    struct Pt {
      float x, d;
      long id;
    };
    std::vector<Pt> pts;  // matched boundaries of this row
    for (const auto& b : bl) {
      const auto it = right.find(id(b));
      if (it != right.end() && seen[id(b)] == 1) pts.push_back({b.x, b.x - it->second, id(b)});
    }
    // Bridge two boundaries when at most a few codes are missing between them (a pixel too weak
    // to decode removes its code) and the disparity changes smoothly: never across a jump.
    float* row = disp.ptr<float>(v);
    for (size_t k = 0; k + 1 < pts.size(); ++k) {
      const Pt& p0 = pts[k];
      const Pt& p1 = pts[k + 1];
      const float gap = p1.x - p0.x;
      const long codes = std::abs((p1.id >> 1) - (p0.id >> 1));
      if (codes < 1 || codes > 4 || gap > max_gap || gap <= 0) continue;
      if (std::abs(p1.d - p0.d) > max_jump + max_slope * gap) continue;
      for (int x = static_cast<int>(std::ceil(p0.x)); x <= static_cast<int>(std::floor(p1.x)); ++x)
        row[x] = p0.d + (p1.d - p0.d) * (x - p0.x) / gap;
    }
  }
  return disp;
}

cv::Mat GrayCodeStereo::centroidDisparity(const cv::Mat& cl, const cv::Mat& cr) const {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat disp(cl.size(), CV_32F, cv::Scalar(0));
  std::unordered_map<int, std::pair<double, int>> sum;  // code -> (sum of x, count) in the right row
  for (int v = 0; v < cl.rows; ++v) {
    sum.clear();
    const int* r = cr.ptr<int>(v);
    for (int x = 0; x < cr.cols; ++x)
      if (r[x] >= 0) {
        auto& e = sum[r[x]];
        e.first += x;
        ++e.second;
      }
    const int* l = cl.ptr<int>(v);
    float* d = disp.ptr<float>(v);
    for (int x = 0; x < cl.cols; ++x) {
      if (l[x] < 0) continue;
      const auto it = sum.find(l[x]);
      if (it != sum.end()) d[x] = static_cast<float>(x - it->second.first / it->second.second);
    }
  }
  cv::Mat filtered;
  cv::medianBlur(disp, filtered, 5);  // as the classic pipelines do; 0 = unknown
  for (int v = 0; v < filtered.rows; ++v)
    for (int x = 0; x < filtered.cols; ++x)
      if (disp.at<float>(v, x) == 0 || filtered.at<float>(v, x) == 0) filtered.at<float>(v, x) = nan;
  return filtered;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr GrayCodeStereo::cloud(const cv::Mat& disp) const {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>(disp.cols, disp.rows));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Triangulation tri(rect_);
  for (int v = 0; v < disp.rows; ++v)
    for (int u = 0; u < disp.cols; ++u) {
      auto& p = c->at(u, v);
      const double w = tri.disparityInverseDepth(disp.at<float>(v, u));  // eq. (4)
      if (!(w > 0)) {
        p.x = p.y = p.z = nan;
        continue;
      }
      const Eigen::Vector3d P = tri.pointOnLeftRay(u, v, w);
      p.x = static_cast<float>(P.x() * 1e-3);
      p.y = static_cast<float>(P.y() * 1e-3);
      p.z = static_cast<float>(P.z() * 1e-3);
    }
  c->is_dense = false;
  return c;
}

}  // namespace moire_pcl
