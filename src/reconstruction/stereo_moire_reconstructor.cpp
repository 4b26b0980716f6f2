#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/reconstruction/impl/stereo_moire_reconstructor.hpp"

#include <opencv2/core/utility.hpp>

#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace moire_pcl {

std::string toString(DepthMode m) {
  switch (m) {
    case DepthMode::Fused: return "fused";
    case DepthMode::Projector: return "projector";
    case DepthMode::Stereo: return "stereo";
  }
  return "?";
}

DepthMode depthModeFromString(const std::string& s) {
  if (s == "fused") return DepthMode::Fused;
  if (s == "projector") return DepthMode::Projector;
  if (s == "stereo") return DepthMode::Stereo;
  throw ParameterError("depth mode must be 'fused', 'projector' or 'stereo', got '" + s + "'");
}

StereoMoireReconstructor::StereoMoireReconstructor(const StereoMoireRig& rig) : StereoMoireReconstructor(rig, Params()) {}

StereoMoireReconstructor::StereoMoireReconstructor(const StereoMoireRig& rig, const Params& params)
    : rig_(rig), params_(params), detector_(params.edges) {
  if (!(params.min_depth_mm > 0) || !(params.max_depth_mm > params.min_depth_mm))
    throw ParameterError("working range must satisfy 0 < min_depth_mm < max_depth_mm");
  if (!(params.gate_sigmas > 0) || params.min_tolerance_px < 0 || !(params.max_tolerance_px >= params.min_tolerance_px))
    throw ParameterError("gate: gate_sigmas > 0 and 0 <= min_tolerance_px <= max_tolerance_px");
  if (!(params.max_level_ratio >= 1)) throw ParameterError("max_level_ratio must be >= 1");
  if (!(params.max_gate_fraction > 0 && params.max_gate_fraction <= 0.5))
    throw ParameterError("gate: max_gate_fraction must lie in (0, 0.5]");
  rig_.validate();
  if (rig_.hasProjector() && rig_.projector().pattern().type == PatternType::Sinusoid)
    throw RigError("pattern_type", "a sinusoid pattern has no stripe edges; the single-shot reconstruction needs "
                                   "pattern_type: stripes (phase-shift frames are not reconstructed yet)");
  if (rig_.lightPlanes().empty())
    throw RigError("light_planes", "the stereo-moire reconstruction needs a stripe projector (pinhole model with a "
                                   "stripes pattern, or light_planes)");
  rect_ = StereoRectification(rig_, params.rectification);
  w_min_ = 1.0 / params.max_depth_mm;
  w_max_ = 1.0 / params.min_depth_mm;
  w_max_above_ = std::nextafter(w_max_, 1e30);
  dcx_ = rect_.cxRight() - rect_.cxLeft();
  const double fx = rect_.fx(), fy = rect_.fy(), cxL = rect_.cxLeft(), cy = rect_.cy(), B = rect_.baseline();
  for (const LightPlane& lp : rig_.lightPlanes()) {
    const Eigen::Vector4d q = rect_.planeToRectified(lp.coefficients);
    PlaneCoeffs c;
    c.nx = q[0];
    c.ny = q[1];
    c.nz = q[2];
    c.d = q[3];
    // A plane containing the x direction cannot be triangulated against a horizontal baseline.
    if (std::abs(c.nx) < 0.05)
      throw RigError("light_planes", "light plane " + std::to_string(lp.index) +
                                         " is nearly parallel to the baseline (stripes must cross the image rows)");
    if (std::abs(c.d) < 1e-6)
      throw RigError("light_planes", "light plane " + std::to_string(lp.index) + " passes through the left camera centre");
    // On the plane, X/Z = -(ny Y/Z + nz + d w) / nx with Y/Z = (v - cy) / fy, so
    // x_L = cxL + fx X/Z = pL(v) + qL w and x_R = x_L + dcx - fx B w.
    const double pL_a = cxL - fx * (c.nz - c.ny * cy / fy) / c.nx;
    const double pL_b = -fx * c.ny / (fy * c.nx);
    c.a = pL_a + dcx_;
    c.b = pL_b;
    c.qL = -fx * c.d / c.nx;
    c.qR = c.qL - fx * B;
    if (std::abs(c.qR) < 1e-9)
      throw RigError("light_planes", "light plane " + std::to_string(lp.index) + " contains the right camera centre");
    c.inv_qR = 1.0 / c.qR;
    c.index = lp.index;
    // Edge type as the images see it: columns grow with image x when nx > 0.
    const EdgeType image_type = (c.nx > 0) == (lp.edge == EdgeType::Rising) ? EdgeType::Rising : EdgeType::Falling;
    planes_[image_type == EdgeType::Rising ? 1 : 0].push_back(c);
  }
  // The matcher's binary search needs each type's planes in the order a ray crosses them: sort
  // by the right-image column each predicts at mid-image, mid-range (the rig lists them in that
  // order already; this keeps the search independent of how the rig was built).
  const double v_mid = cy, w_mid = 0.5 * (w_min_ + w_max_);
  for (auto& list : planes_)
    std::sort(list.begin(), list.end(), [&](const PlaneCoeffs& p, const PlaneCoeffs& q) {
      return p.a + p.b * v_mid + p.qR * w_mid < q.a + q.b * v_mid + q.qR * w_mid;
    });
}

void StereoMoireReconstructor::match(const cv::Mat& left_in, const cv::Mat& right_in, Workspace& ws) const {
  const cv::Size size = rect_.imageSize();
  rect_.checkPair(left_in, right_in);

  rect_.rectifyLeft(left_in, ws.left_);
  rect_.rectifyRight(right_in, ws.right_);
  detector_.detect(ws.left_, ws.left_edges_);
  detector_.detect(ws.right_, ws.right_edges_);

  const int H = size.height, cap = ws.right_edges_.capacity();
  if (ws.row_matches_.size() != static_cast<size_t>(H) * cap) ws.row_matches_.resize(static_cast<size_t>(H) * cap);
  ws.row_count_.assign(H, 0);
  ws.row_stats_.assign(H, Workspace::RowCounts{0, 0, 0});
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) matchRow(v, ws);
  });

  // Gather (rows stay in order, so matches are sorted by row, then x).
  ws.matches_.clear();
  ReconstructionStats& s = ws.stats_;
  s = ReconstructionStats{};
  s.left_edges = ws.left_edges_.total();
  s.right_edges = ws.right_edges_.total();
  s.noise_left_gl = ws.left_edges_.noiseSigma();
  s.noise_right_gl = ws.right_edges_.noiseSigma();
  for (int v = 0; v < H; ++v) {
    const EdgeMatch* m = ws.row_matches_.data() + static_cast<size_t>(v) * cap;
    ws.matches_.insert(ws.matches_.end(), m, m + ws.row_count_[v]);
    const auto& c = ws.row_stats_[v];
    s.ambiguous += c.ambiguous;
    s.unconfirmed += c.unconfirmed;
    s.out_of_range += c.out_of_range;
  }
  // Whole edge curves first (conflict resolution below would cut them into pieces), then the
  // per-row constraints on what is left.
  if (params_.max_curve_bias_fraction > 0) s.biased_curves = rejectBiasedCurves(ws);
  auto& m = ws.matches_;
  size_t out = 0;
  RowConflicts rc;
  for (size_t i = 0; i < m.size();) {
    size_t j = i;
    while (j < m.size() && m[j].row == m[i].row) ++j;
    const int kept = enforceRowConstraints(m.data() + i, static_cast<int>(j - i), params_.enforce_ordering, rc,
                                           ws.drop_, ws.kept_);
    std::copy(m.begin() + i, m.begin() + i + kept, m.begin() + out);
    out += kept;
    i = j;
  }
  m.resize(out);
  s.order_conflicts += rc.order;
  s.shared_conflicts += rc.shared;
  s.matched = m.size();
}

size_t StereoMoireReconstructor::rejectBiasedCurves(Workspace& ws) const {
  // Link matches of one light plane in neighbouring rows into edge curves (one skipped row is
  // bridged), then test each curve's mean residual. A light-plane edge is seen where the plane
  // predicts it, so its residuals average out; a shadow or occlusion boundary that happens to
  // lie near a plane stays off by a fixed amount along its whole length.
  auto& m = ws.matches_;
  const size_t K = rig_.lightPlanes().size();
  // A plane may cross several surfaces, so it keeps a few open curves.
  constexpr int kOpen = Workspace::kOpenCurves;
  ws.open_.assign(K * kOpen, Workspace::OpenCurve{-10, 0.f, -1});
  ws.curve_of_.resize(m.size());
  ws.curves_.clear();
  const double link_px = 1.5;
  for (size_t i = 0; i < m.size(); ++i) {
    Workspace::OpenCurve* open = ws.open_.data() + static_cast<size_t>(m[i].plane) * kOpen;
    int slot = -1, stalest = 0;
    double best = 1e30;
    for (int q = 0; q < kOpen; ++q) {
      const int gap = m[i].row - open[q].row;
      const double dx = std::abs(m[i].x_left - open[q].x);
      if (gap >= 1 && gap <= 2 && dx <= link_px * gap && dx < best) {
        best = dx;
        slot = q;
      }
      if (open[q].row < open[stalest].row) stalest = q;
    }
    if (slot < 0) {
      slot = stalest;
      open[slot].curve = static_cast<int>(ws.curves_.size());
      ws.curves_.push_back({0, 0.0, 0.0, 0.0});
    }
    auto& cv = ws.curves_[open[slot].curve];
    const double sigma = m[i].tolerance_px / params_.gate_sigmas;
    cv.n += 1;
    cv.sum_r += m[i].residual_px;
    cv.sum_s2 += sigma * sigma;
    cv.sum_spacing += m[i].order_spacing_px;
    ws.curve_of_[i] = open[slot].curve;
    open[slot].row = m[i].row;
    open[slot].x = m[i].x_left;
  }
  // The bias is judged against the distance to the next fringe order: a non-light-plane edge
  // that far off its plane gives a depth error of that fraction of an order, while true edges
  // seen at grazing angles may be biased by ~0.1 px however far apart the orders are.
  const double fraction = params_.max_curve_bias_fraction, floor_px = params_.min_curve_bias_px;
  const double zmax = params_.curve_bias_sigmas;
  size_t kept = 0, dropped = 0;
  for (size_t i = 0; i < m.size(); ++i) {
    const auto& cv = ws.curves_[ws.curve_of_[i]];
    const double mean = cv.sum_r / cv.n, se = std::sqrt(cv.sum_s2) / cv.n;
    const double spacing = cv.sum_spacing / cv.n;
    const double bias = std::max(floor_px, fraction * (spacing > 0 ? spacing : 1e9));
    if (cv.n >= 3 && std::abs(mean) > bias && std::abs(mean) > zmax * se) {
      ++dropped;
      continue;
    }
    m[kept++] = m[i];
  }
  m.resize(kept);
  return dropped;
}

void StereoMoireReconstructor::matchRow(int v, Workspace& ws) const {
  const StripeEdges& LE = ws.left_edges_;
  const StripeEdges& RE = ws.right_edges_;
  const StripeEdge* le = LE.row(v);
  const int nl = LE.count(v);
  const StripeEdge* re = RE.row(v);
  const int nr = RE.count(v);
  const int cap = RE.capacity();
  EdgeMatch* out = ws.row_matches_.data() + static_cast<size_t>(v) * cap;
  auto& counts = ws.row_stats_[v];
  int n = 0;
  if (nl == 0 || nr == 0) {
    ws.row_count_[v] = 0;
    return;
  }
  const float gainL = StripeEdges::kPositionGain * LE.noiseSigma();
  const float gainR = StripeEdges::kPositionGain * RE.noiseSigma();
  const double W1 = rect_.imageSize().width - 1;
  const double gate = params_.gate_sigmas, tmin = params_.min_tolerance_px, tmax = params_.max_tolerance_px;
  const float ratio = static_cast<float>(params_.max_level_ratio);
  const int max_keep = cap;

  const double fb = rect_.fx() * rect_.baseline();
  for (int j = 0; j < nr; ++j) {
    const StripeEdge& er = re[j];
    const double xr = er.x;
    const double sr = gainR / er.slope;
    const auto& planes = planes_[er.type == EdgeType::Rising ? 1 : 0];
    const int K = static_cast<int>(planes.size());
    int confirmed = 0, best_left = -1;
    double best_score = 1e30, best_res = 0, best_tol = 0;
    double best_spacing = std::numeric_limits<double>::infinity();
    const PlaneCoeffs* best_plane = nullptr;
    // The ray of this edge meets the same-type planes at inverse depths w_k, monotonic in k (it
    // crosses the projector's fan in order), and a plane predicts the left edge at
    // x_L = x_R - dcx + f B w_k. So instead of testing every plane, each left edge of the same
    // type inside the working range's window is put among the planes by binary search on its
    // stereo inverse depth; only its two neighbouring planes can confirm it.
    auto wk = [&](int k) {
      const PlaneCoeffs& c = planes[k];
      return (xr - (c.a + c.b * v)) * c.inv_qR;
    };
    if (K == 0) {
      ++counts.out_of_range;
      continue;
    }
    const bool inc = wk(K - 1) >= wk(0);
    auto plane = [&](int s) { return inc ? s : K - 1 - s; };  // s: position in increasing-w order
    auto firstAtLeast = [&](double w) {
      int lo = 0, hi = K;
      while (lo < hi) {
        const int mid = (lo + hi) / 2;
        if (wk(plane(mid)) < w) lo = mid + 1;
        else hi = mid;
      }
      return lo;
    };
    const int s_lo = firstAtLeast(w_min_), s_hi = firstAtLeast(w_max_above_) - 1;
    if (s_lo > s_hi) {
      ++counts.out_of_range;
      continue;
    }
    const double xmin = xr - dcx_ + fb * wk(plane(s_lo)) - tmax, xmax = xr - dcx_ + fb * wk(plane(s_hi)) + tmax;
    if (xmax < 0 || xmin > W1) {  // every prediction falls outside the left image
      ++counts.out_of_range;
      continue;
    }
    const StripeEdge* first = std::lower_bound(le, le + nl, xmin, [](const StripeEdge& e, double x) { return e.x < x; });
    for (int i = static_cast<int>(first - le); i < nl && le[i].x <= xmax; ++i) {
      const StripeEdge& el = le[i];
      if (el.type != er.type) continue;
      // The paper's intensity check: a Lambertian point looks alike from both cameras.
      if (el.contrast > ratio * er.contrast || er.contrast > ratio * el.contrast || el.bright > ratio * er.bright ||
          er.bright > ratio * el.bright)
        continue;
      const double sl = gainL / el.slope;
      const int s = firstAtLeast((el.x - xr + dcx_) / fb);
      for (int t = std::max(s_lo, s - 1); t <= std::min(s_hi, s); ++t) {
        const int k = plane(t);
        const PlaneCoeffs& c = planes[k];
        const double xlp = xr - dcx_ + fb * wk(k);
        const double res = el.x - xlp;
        if (std::abs(res) > tmax) continue;
        const double g = c.qL * c.inv_qR;  // d x_L,pred / d x_R
        const double tol = std::max(tmin, gate * std::sqrt(sl * sl + g * g * sr * sr));
        if (tol > tmax || std::abs(res) > tol) continue;  // edges this uncertain are not trusted
        ++confirmed;
        const double score = std::abs(res) / tol;
        if (score < best_score) {
          best_score = score;
          best_left = i;
          best_res = res;
          best_tol = tol;
          best_plane = &c;
          // Distance to the next fringe order's prediction (the neighbouring same-type planes):
          // the gate must stay well inside half of it or it cannot tell orders apart.
          best_spacing = std::numeric_limits<double>::infinity();
          for (int nb : {k - 1, k + 1})
            if (nb >= 0 && nb < K) best_spacing = std::min(best_spacing, fb * std::abs(wk(nb) - wk(k)));
        }
      }
    }
    const bool in_range = true;  // some plane predicts inside the working range and the image
    if (confirmed == 0) {
      (in_range ? counts.unconfirmed : counts.out_of_range)++;
      continue;
    }
    if (confirmed > 1 || best_tol > params_.max_gate_fraction * best_spacing) {
      ++counts.ambiguous;
      continue;
    }
    if (n >= max_keep) break;
    const StripeEdge& el = le[best_left];
    const PlaneCoeffs& c = *best_plane;
    EdgeMatch& m = out[n];
    m.x_left = el.x;
    m.x_right = er.x;
    m.row = v;
    m.plane = c.index;
    m.residual_px = static_cast<float>(best_res);
    m.tolerance_px = static_cast<float>(best_tol);
    m.order_spacing_px = static_cast<float>(std::isfinite(best_spacing) ? best_spacing : 0.0);
    m.intensity = el.bright;
    // Depth.
    const double pR = c.a + c.b * v, pL = pR - dcx_;
    double w;
    switch (params_.depth) {
      case DepthMode::Stereo:
        w = (el.x - er.x + dcx_) / (rect_.fx() * rect_.baseline());
        break;
      case DepthMode::Projector:
        w = (xr - pR) * c.inv_qR;
        break;
      case DepthMode::Fused:
      default: {
        const double sl = gainL / el.slope;
        const double il = 1.0 / (sl * sl), ir = 1.0 / (sr * sr);
        w = (c.qL * (el.x - pL) * il + c.qR * (xr - pR) * ir) / (c.qL * c.qL * il + c.qR * c.qR * ir);
        break;
      }
    }
    // Eq. (4) alone can leave the working range (or go behind the cameras) on a noisy edge pair
    // that the plane confirmed; such a point is not reported.
    if (!(w > 0) || !std::isfinite(w) || (params_.depth == DepthMode::Stereo && (w < w_min_ || w > w_max_))) {
      ++counts.out_of_range;
      continue;
    }
    const double Z = 1.0 / w, Y = (v - rect_.cy()) / rect_.fy() * Z;
    const double X = params_.depth == DepthMode::Stereo ? (el.x - rect_.cxLeft()) / rect_.fx() * Z
                                                        : -(c.ny * Y + c.nz * Z + c.d) / c.nx;
    const Eigen::Vector3d P = rect_.pointToLeft(Eigen::Vector3d(X, Y, Z));
    m.point_mm = P.cast<float>();
    ++n;
  }

  ws.row_count_[v] = n;
}

int StereoMoireReconstructor::enforceRowConstraints(EdgeMatch* m, int n, bool ordering, RowConflicts& counts,
                                                    std::vector<char>& drop, std::vector<int>& kept) {
  if (n <= 0) return 0;
  drop.assign(n, 0);
  // Uniqueness: a left edge claimed by two right edges is trusted for neither. Left partners of
  // a row usually increase already, and then no two can be equal.
  bool increasing = true;
  for (int i = 0; i + 1 < n && increasing; ++i) increasing = m[i].x_left < m[i + 1].x_left;
  if (!increasing)
    for (int i = 0; i < n; ++i)
      for (int k = i + 1; k < n; ++k)
        if (m[k].x_left == m[i].x_left) {
          counts.shared += !drop[i] + !drop[k];
          drop[i] = drop[k] = 1;
        }
  // One light plane does not make two consecutive edges along a row (between two crossings of a
  // surface with a plane the surface crosses its neighbours): of such a pair, the one further
  // from its prediction (in sigmas) is not a light-plane edge. Compared with the last match kept
  // so far, so that a dropped one in between does not hide a pair.
  auto score = [&](int i) { return std::abs(m[i].residual_px) / m[i].tolerance_px; };
  kept.clear();
  for (int j = 0; j < n; ++j) {
    if (drop[j]) continue;
    while (!kept.empty() && m[kept.back()].plane == m[j].plane) {
      ++counts.shared;
      if (score(kept.back()) > score(j)) {
        drop[kept.back()] = 1;
        kept.pop_back();
      } else {
        drop[j] = 1;
        break;
      }
    }
    if (!drop[j]) kept.push_back(j);
  }
  // Ordering (C2): right edges are in increasing x; their kept left partners must be as well.
  if (ordering) {
    kept.clear();
    for (int j = 0; j < n; ++j) {
      if (drop[j]) continue;
      if (!kept.empty() && !(m[kept.back()].x_left < m[j].x_left)) {
        drop[kept.back()] = drop[j] = 1;
        kept.pop_back();
        counts.order += 2;
        continue;
      }
      kept.push_back(j);
    }
  }
  int out = 0;
  for (int i = 0; i < n; ++i)
    if (!drop[i]) m[out++] = m[i];
  return out;
}

// Explicit instantiations.
template void StereoMoireReconstructor::reconstruct<pcl::PointXYZ>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZ>&, Workspace&) const;
template void StereoMoireReconstructor::reconstruct<pcl::PointXYZI>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZI>&, Workspace&) const;
template pcl::PointCloud<pcl::PointXYZ>::Ptr StereoMoireReconstructor::reconstruct<pcl::PointXYZ>(const StereoFrame&, ReconstructionStats*) const;
template pcl::PointCloud<pcl::PointXYZI>::Ptr StereoMoireReconstructor::reconstruct<pcl::PointXYZI>(const StereoFrame&, ReconstructionStats*) const;
template void StereoMoireReconstructor::toCloud<pcl::PointXYZ>(const Workspace&, pcl::PointCloud<pcl::PointXYZ>&) const;
template void StereoMoireReconstructor::toCloud<pcl::PointXYZI>(const Workspace&, pcl::PointCloud<pcl::PointXYZI>&) const;

}  // namespace moire_pcl
