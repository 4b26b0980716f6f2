#include "moire_pcl/evaluation/disparity_comparison.h"

#include "moire_pcl/common/exceptions.h"

#include <algorithm>
#include <cmath>

namespace moire_pcl {

DisparityAgreement compareWithDisparity(const std::vector<EdgeMatch>& matches, const cv::Mat& disparity,
                                        double order_error_px) {
  if (disparity.type() != CV_32FC1)
    throw ImageError("disparity comparison: the reference disparity must be CV_32FC1 (x_L - x_R, NaN unknown)");
  if (!(order_error_px > 0)) throw ParameterError("disparity comparison: order_error_px must be > 0");
  DisparityAgreement a;
  a.matches = matches.size();
  std::vector<double> err;
  double sum = 0;
  auto ref = [&](int v, int u) {
    if (u < 0 || u >= disparity.cols || v < 0 || v >= disparity.rows) return std::nan("");
    const float d = disparity.at<float>(v, u);
    return std::isfinite(d) ? double(d) : std::nan("");
  };
  for (const EdgeMatch& m : matches) {
    const int u0 = static_cast<int>(std::floor(m.x_left));
    const double t = m.x_left - u0, r0 = ref(m.row, u0), r1 = ref(m.row, u0 + 1);
    double r;
    if (std::isfinite(r0) && std::isfinite(r1)) r = r0 + t * (r1 - r0);
    else if (std::isfinite(r0)) r = r0;
    else if (std::isfinite(r1)) r = r1;
    else continue;
    const double e = (m.x_left - m.x_right) - r;
    ++a.compared;
    sum += e;
    err.push_back(std::abs(e));
    if (std::abs(e) <= 1.0) ++a.within_1px;
    if (std::abs(e) > order_error_px) ++a.order_errors;
  }
  if (!err.empty()) {
    std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
    a.median_abs_px = err[err.size() / 2];
    a.mean_px = sum / err.size();
  }
  return a;
}

VisibleEdgeCoverage visibleEdgeCoverage(const StripeEdges& left, const StripeEdges& right,
                                        const std::vector<EdgeMatch>& matches, const cv::Mat& disparity) {
  if (disparity.type() != CV_32FC1 || disparity.rows < left.rows() || right.rows() != left.rows())
    throw ImageError("visible edge coverage: a CV_32FC1 reference disparity covering both views' rows is needed");
  std::vector<std::vector<float>> matched(static_cast<size_t>(right.rows()));
  for (const EdgeMatch& m : matches)
    if (m.row >= 0 && m.row < right.rows()) matched[static_cast<size_t>(m.row)].push_back(m.x_right);
  VisibleEdgeCoverage c;
  for (int v = 0; v < left.rows(); ++v)
    for (int i = 0; i < left.count(v); ++i) {
      const StripeEdge& el = left.row(v)[i];
      const int x = static_cast<int>(std::lround(el.x));
      if (x < 0 || x >= disparity.cols || !std::isfinite(disparity.at<float>(v, x))) continue;
      const float partner = el.x - disparity.at<float>(v, x);
      for (int j = 0; j < right.count(v); ++j) {
        const StripeEdge& er = right.row(v)[j];
        if (er.type != el.type || std::abs(partner - er.x) >= 1.0f) continue;
        ++c.visible;
        const auto& mv = matched[static_cast<size_t>(v)];
        c.found += std::any_of(mv.begin(), mv.end(), [&](float q) { return std::abs(q - er.x) < 0.01f; });
        break;
      }
    }
  return c;
}

}  // namespace moire_pcl
