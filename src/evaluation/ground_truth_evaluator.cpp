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

namespace moire_pcl {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

CorrespondenceTruth GroundTruthEvaluator::correspondenceOf(const EdgeMatch& m) const {
  CorrespondenceTruth t;
  if (!std::isfinite(m.x_right) || !std::isfinite(m.x_left)) return t;
  const Eigen::Matrix3d& R1 = rect_.rotation();
  const Eigen::Vector3d origin = vr_.rig().rightCentre();  // left frame
  const double y = (m.row - rect_.cy()) / rect_.fy();
  // The right edge's surface point; an edge on a silhouette may sit just off it, so half a
  // pixel to either side is tried before calling the match a point in empty space.
  Hit hit;
  bool found = false;
  for (const double dx : {0.0, -0.5, 0.5}) {
    const Eigen::Vector3d dr((m.x_right + dx - rect_.cxRight()) / rect_.fx(), y, 1.0);
    if (vr_.scene().intersect(Ray{origin, R1.transpose() * dr}, 1e-6, kInf, hit)) {
      found = true;
      break;
    }
  }
  if (!found || !vr_.isVisible(CameraId::Left, hit.point)) return t;
  const Eigen::Vector3d Xr = R1 * hit.point;
  if (!(Xr.z() > 0)) return t;
  t.surface = true;
  t.x_left = rect_.fx() * Xr.x() / Xr.z() + rect_.cxLeft();
  // Local period: projector columns of the same surface half a pixel to either side in the row.
  if (vr_.rig().hasProjector()) {
    const ProjectorModel& p = vr_.rig().projector();
    double col[2];
    bool ok = true;
    for (int k = 0; k < 2 && ok; ++k) {
      const Eigen::Vector3d dl((t.x_left + (k ? 0.5 : -0.5) - rect_.cxLeft()) / rect_.fx(), y, 1.0);
      Hit h;
      Eigen::Vector2d uv;
      ok = vr_.scene().intersect(Ray{Eigen::Vector3d::Zero(), R1.transpose() * dl}, 1e-6, kInf, h) &&
           h.surface == hit.surface && p.project(h.point, uv);
      if (ok) col[k] = uv.x();
    }
    const double du_dx = ok ? std::abs(col[1] - col[0]) : 0.0;
    if (du_dx > 1e-9) t.period_px = p.pattern().period_px / du_dx;
  }
  t.tolerance_px = std::isfinite(t.period_px) ? std::min(0.25 * t.period_px, 3.0) : 1.0;
  t.wrong = !(std::abs(m.x_left - t.x_left) <= t.tolerance_px);
  return t;
}

CorrespondenceReport GroundTruthEvaluator::evaluateCorrespondence(const std::vector<EdgeMatch>& matches) const {
  CorrespondenceReport r;
  r.matches = matches.size();
  std::vector<char> wrong(matches.size(), 0), no_surface(matches.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(matches.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const CorrespondenceTruth t = correspondenceOf(matches[i]);
      wrong[i] = t.wrong;
      no_surface[i] = !t.surface;
    }
  });
  for (size_t i = 0; i < matches.size(); ++i) {
    r.wrong += wrong[i];
    r.no_surface += no_surface[i];
  }
  // Coverage without planes: a truth edge is found when any match of its row lies within 1 px.
  const int H = rect_.imageSize().height;
  std::vector<std::vector<float>> xs(std::max(H, 0));
  for (const EdgeMatch& m : matches)
    if (m.row >= 0 && m.row < H) xs[m.row].push_back(m.x_left);
  for (auto& row : xs) std::sort(row.begin(), row.end());
  for (const TruthEdge& e : truthEdges()) {
    ++r.truth_edges;
    if (e.row < 0 || e.row >= H) continue;
    const auto& row = xs[e.row];
    const auto it = std::lower_bound(row.begin(), row.end(), static_cast<float>(e.x - 1.0));
    if (it != row.end() && std::abs(*it - e.x) < 1.0) ++r.truth_found;
  }
  return r;
}

DenseReport GroundTruthEvaluator::evaluateDense(const std::vector<EdgeMatch>& matches, const cv::Mat& left_mask,
                                               const cv::Mat& right_mask) const {
  DenseReport r;
  if (!vr_.rig().hasProjector()) return r;
  const cv::Size size = rect_.imageSize();
  const double period = vr_.rig().projector().pattern().period_px;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Truth per rectified left pixel: the projector column and surface of its first hit, NaN
  // where the projector does not light it or the right camera does not see it.
  cv::Mat column(size, CV_64F, cv::Scalar(nan)), surface(size, CV_32S, cv::Scalar(-1));
  cv::Mat eligible(size, CV_8U, cv::Scalar(0));
  const Eigen::Matrix3d R1t = rect_.rotation().transpose();
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      for (int x = 0; x < size.width; ++x) {
        const Eigen::Vector3d dr((x - rect_.cxLeft()) / rect_.fx(), (v - rect_.cy()) / rect_.fy(), 1.0);
        Ray ray{Eigen::Vector3d::Zero(), R1t * dr};
        Hit hit;
        if (!vr_.scene().intersect(ray, 1e-6, std::numeric_limits<double>::infinity(), hit)) continue;
        surface.at<int>(v, x) = hit.surface;
        // The column of the surface point even where it is shadowed: a pixel on a shadow
        // boundary, partly lit, gives a point of that surface, right if at the right depth.
        Eigen::Vector2d uv;
        if (!vr_.rig().projector().project(hit.point, uv)) continue;
        column.at<double>(v, x) = uv.x();
        if (!vr_.isLit(hit.point) || !vr_.isVisible(CameraId::Right, hit.point)) continue;
        bool ok = left_mask.empty() || left_mask.at<std::uint8_t>(v, x);
        if (ok && !right_mask.empty()) {
          // Where the right rectified image shows the point: same row, column from eq. (4).
          const Eigen::Vector3d Xr = rect_.rotation() * hit.point;
          const double xr = rect_.fx() * (Xr.x() - rect_.baseline()) / Xr.z() + rect_.cxRight();
          const long xi = std::lround(xr);
          ok = xi >= 0 && xi < size.width && right_mask.at<std::uint8_t>(v, static_cast<int>(xi));
        }
        eligible.at<std::uint8_t>(v, x) = ok ? 1 : 0;
      }
  });
  auto nearEdge = [&](int v, int x) {
    const int s0 = surface.at<int>(v, x);
    for (int dv = -3; dv <= 3; ++dv)
      for (int dx = -3; dx <= 3; ++dx) {
        const int a = v + dv, b = x + dx;
        if (a >= 0 && b >= 0 && a < size.height && b < size.width && surface.at<int>(a, b) != s0) return true;
      }
    return false;
  };
  std::vector<double> dist;
  dist.reserve(matches.size());
  double sum2 = 0;
  const ProjectorModel& proj = vr_.rig().projector();
  for (const EdgeMatch& m : matches) {
    const long gi = detail::gridIndex(m, size);
    if (gi < 0) continue;
    const int x = static_cast<int>(gi % size.width), v = m.row;
    ++r.points;
    const bool near = nearEdge(v, x);
    r.near_edge_points += near;
    Eigen::Vector2d uv, uq;
    double truth = column.at<double>(v, x);
    if (!std::isfinite(truth)) {
      // The pixel centre's ray misses everything, but the pixel may still cover an object's
      // rim: judge the point by the column of the surface point nearest to it.
      Eigen::Vector3d Q;
      vr_.scene().distance(m.point_mm.cast<double>(), nullptr, &Q);
      if (proj.project(Q, uq)) truth = uq.x();
    }
    const bool wrong = !std::isfinite(truth) || !proj.project(m.point_mm.cast<double>(), uv) ||
                       std::abs(uv.x() - truth) > 0.5 * period;
    if (wrong) {
      ++r.wrong_order;
      r.near_edge_wrong += near;
      continue;
    }
    if (eligible.at<std::uint8_t>(v, x)) ++r.found;
    const double d = vr_.scene().distance(m.point_mm.cast<double>());
    dist.push_back(d);
    sum2 += d * d;
  }
  r.eligible = static_cast<size_t>(cv::countNonZero(eligible));
  if (!dist.empty()) {
    std::sort(dist.begin(), dist.end());
    r.rms_mm = std::sqrt(sum2 / dist.size());
    r.median_mm = dist[dist.size() / 2];
    r.p99_mm = dist[std::min(dist.size() - 1, static_cast<size_t>(0.99 * dist.size()))];
    r.max_mm = dist.back();
  }
  return r;
}

}  // namespace moire_pcl
