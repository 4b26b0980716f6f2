#include "moire_pcl/evaluation/ground_truth_evaluator.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace moire_pcl {

GroundTruthEvaluator::GroundTruthEvaluator(const VirtualRig& rig, const StereoRectification& rect)
    : vr_(rig), rect_(rect) {}

PointTruth GroundTruthEvaluator::truthOf(const EdgeMatch& m) const {
  PointTruth t;
  const Eigen::Vector3d P = m.point_mm.cast<double>();
  Eigen::Vector3d Q;
  t.distance_mm = vr_.scene().distance(P, &t.surface, &Q);
  Eigen::Vector2d px;
  Hit hit;
  if (vr_.rig().left().project(P, px) && vr_.castPixel(CameraId::Left, px, hit) && hit.surface == t.surface)
    t.depth_error_mm = P.z() - hit.point.z();
  const auto& planes = vr_.rig().lightPlanes();
  Eigen::Vector2d uv;
  if (vr_.rig().hasProjector() && m.plane >= 0 && m.plane < static_cast<int>(planes.size()) &&
      vr_.rig().projector().project(Q, uv))
    t.column_error_px = uv.x() - planes[m.plane].column;
  return t;
}

const std::vector<TruthEdge>& GroundTruthEvaluator::truthEdges() const {
  if (truth_ready_) return truth_edges_;
  const cv::Size size = rect_.imageSize();
  const auto& planes = vr_.rig().lightPlanes();
  std::vector<std::vector<TruthEdge>> rows(size.height);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& range) {
    std::vector<double> col(size.width);
    std::vector<int> surf(size.width);
    for (int v = range.start; v < range.end; ++v) {
      for (int x = 0; x < size.width; ++x) {
        col[x] = std::numeric_limits<double>::quiet_NaN();
        surf[x] = -1;
        const Eigen::Vector3d dr((x - rect_.cxLeft()) / rect_.fx(), (v - rect_.cy()) / rect_.fy(), 1.0);
        Ray ray{Eigen::Vector3d::Zero(), rect_.rotation().transpose() * dr};
        Hit hit;
        if (!vr_.scene().intersect(ray, 1e-6, std::numeric_limits<double>::infinity(), hit)) continue;
        double c;
        if (!vr_.isLit(hit.point, &c) || !vr_.isVisible(CameraId::Right, hit.point)) continue;
        col[x] = c;
        surf[x] = hit.surface;
      }
      for (int x = 0; x + 1 < size.width; ++x) {
        if (!std::isfinite(col[x]) || !std::isfinite(col[x + 1]) || surf[x] != surf[x + 1]) continue;
        const double lo = std::min(col[x], col[x + 1]), hi = std::max(col[x], col[x + 1]);
        for (const LightPlane& lp : planes) {
          if (!(lp.column > lo && lp.column <= hi)) continue;
          TruthEdge e;
          e.row = v;
          e.x = x + (lp.column - col[x]) / (col[x + 1] - col[x]);
          e.plane = lp.index;
          e.surface = surf[x];
          rows[v].push_back(e);
        }
      }
    }
  });
  truth_edges_.clear();
  for (auto& r : rows) truth_edges_.insert(truth_edges_.end(), r.begin(), r.end());
  truth_ready_ = true;
  return truth_edges_;
}

AccuracyReport GroundTruthEvaluator::evaluate(const std::vector<EdgeMatch>& matches, const std::set<int>& surfaces) const {
  AccuracyReport r;
  const double period = vr_.rig().hasProjector() ? vr_.rig().projector().pattern().period_px : 0.0;
  std::vector<double> dist;
  dist.reserve(matches.size());
  double sum2 = 0, bias = 0;
  size_t nbias = 0;
  for (const EdgeMatch& m : matches) {
    const PointTruth t = truthOf(m);
    if (!surfaces.empty() && !surfaces.count(t.surface)) continue;
    ++r.points;
    dist.push_back(t.distance_mm);
    sum2 += t.distance_mm * t.distance_mm;
    if (std::isfinite(t.depth_error_mm)) {
      bias += t.depth_error_mm;
      ++nbias;
    }
    if (period > 0 && std::isfinite(t.column_error_px)) {
      const double a = std::abs(t.column_error_px);
      if (a > 0.25 * period) ++r.wrong_order;
      else if (a > 0.02 * period) ++r.off_plane;
    }
  }
  if (r.points) {
    r.rms_mm = std::sqrt(sum2 / r.points);
    std::sort(dist.begin(), dist.end());
    r.median_mm = dist[dist.size() / 2];
    r.p99_mm = dist[std::min(dist.size() - 1, static_cast<size_t>(0.99 * dist.size()))];
    r.max_mm = dist.back();
  }
  if (nbias) r.mean_depth_error_mm = bias / nbias;
  // Coverage.
  std::map<std::pair<int, int>, std::vector<float>> found;  // (row, plane) -> x_left
  for (const EdgeMatch& m : matches) found[{m.row, m.plane}].push_back(m.x_left);
  for (const TruthEdge& e : truthEdges()) {
    if (!surfaces.empty() && !surfaces.count(e.surface)) continue;
    ++r.truth_edges;
    const auto it = found.find({e.row, e.plane});
    if (it == found.end()) continue;
    for (float x : it->second)
      if (std::abs(x - e.x) < 1.0) {
        ++r.truth_found;
        break;
      }
  }
  return r;
}

}  // namespace moire_pcl
