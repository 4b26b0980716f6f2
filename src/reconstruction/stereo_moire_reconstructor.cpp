#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

namespace moire_pcl {

void StereoMoireParams::validate() const {
  if (!(gate_sigmas > 0) || !(min_model_sigma_px > 0) || !(max_model_sigma_px >= min_model_sigma_px) ||
      !(max_residual_px > 0))
    throw ParameterError("gate: gate_sigmas > 0, 0 < min_model_sigma_px <= max_model_sigma_px, max_residual_px > 0");
  if (!(min_margin_edges >= 0) || !(margin_fraction >= 0) || min_curve_edges < 1 || !(paired_support_fraction > 0))
    throw ParameterError("order assignment: min_margin_edges >= 0, margin_fraction >= 0, min_curve_edges >= 1, "
                         "paired_support_fraction > 0");
  if (!(segment_margin_fraction >= 0)) throw ParameterError("segment_margin_fraction must be >= 0");
  if (min_votes < 1 || !(min_vote_share > 0.5 && min_vote_share <= 1) || propagation_passes < 0)
    throw ParameterError("order propagation: min_votes >= 1, min_vote_share in (0.5, 1], propagation_passes >= 0");
  if (!(curve_bias_sigmas >= 0) || !(max_curve_bias_fraction >= 0) ||
      !(max_false_plane_rate > 0 && max_false_plane_rate <= 1))
    throw ParameterError("curve bias test: curve_bias_sigmas, max_curve_bias_fraction >= 0, max_false_plane_rate in (0, 1]");
  if (!(region_min_margin_edges >= 0) || !(region_margin_fraction >= 0))
    throw ParameterError("region vote: region_min_margin_edges, region_margin_fraction >= 0");
  if (border_periods < 0 || border_periods > 64) throw ParameterError("border_periods must be in [0, 64]");
  if (!(min_residual_offset_px >= 0)) throw ParameterError("min_residual_offset_px must be >= 0");
}

StereoMoireReconstructor::StereoMoireReconstructor(const StereoMoireRig& rig) : StereoMoireReconstructor(rig, Params()) {}

StereoMoireReconstructor::StereoMoireReconstructor(const StereoMoireRig& rig, const Params& params)
    : StereoReconstructor(rig, params), params_(params), detector_(params.edges) {
  params.StereoMoireParams::validate();
  requireStripePattern(rig_);
  if (rig_.lightPlanes().empty())
    throw RigError("light_planes", "the stereo-moire reconstruction needs a stripe projector (pinhole model with a "
                                   "stripes pattern, or light_planes)");
  w_min_ = 1.0 / params.max_depth_mm;
  w_max_ = 1.0 / params.min_depth_mm;
  w_max_above_ = std::nextafter(w_max_, 1e30);
  dcx_ = tri_.dcx();
  // The light-plane fan in the rectified frame (triangulation.h), by the edge type the images
  // see. A plane that does not cross the part of the left camera's view inside the working range
  // lights nothing the cameras can match (the outer planes of a wide fan, aimed away from the
  // view); it is left out rather than refused, however it lies to the baseline.
  const cv::Size view = rect_.imageSize();
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 8; ++i) {
    const double u = (i & 1) ? view.width - 0.5 : -0.5, v = (i & 2) ? view.height - 0.5 : -0.5;
    const double z = (i & 4) ? params.max_depth_mm : params.min_depth_mm;
    corners[i] = Eigen::Vector3d((u - rect_.cxLeft()) / rect_.fx() * z, (v - rect_.cy()) / rect_.fy() * z, z);
  }
  for (const LightPlane& lp : rig_.lightPlanes()) {
    const Eigen::Vector4d q = rect_.planeToRectified(lp.coefficients);
    int above = 0;
    for (const Eigen::Vector3d& X : corners) above += q.head<3>().dot(X) + q[3] > 0;
    if (above == 0 || above == 8) {
      ++planes_outside_view_;
      continue;
    }
    EdgeType image_type;
    const PlaneCoeffs c = tri_.rectify(lp, image_type);
    planes_[image_type == EdgeType::Rising ? 1 : 0].push_back(c);
  }
  if (planes_[0].empty() && planes_[1].empty())
    throw RigError("light_planes", "none of the rig's " + std::to_string(rig_.lightPlanes().size()) +
                                       " light planes crosses the left camera's view within the working range " +
                                       std::to_string(params.min_depth_mm) + "-" + std::to_string(params.max_depth_mm) +
                                       " mm");
  // The matcher's binary search needs each type's planes in the order a ray crosses them: sort
  // by the right-image column each predicts at mid-image, mid-range (the rig lists them in that
  // order already; this keeps the search independent of how the rig was built).
  const double v_mid = rect_.cy(), w_mid = 0.5 * (w_min_ + w_max_);
  for (auto& list : planes_)
    std::sort(list.begin(), list.end(), [&](const PlaneCoeffs& p, const PlaneCoeffs& q) {
      return p.a + p.b * v_mid + p.qR * w_mid < q.a + q.b * v_mid + q.qR * w_mid;
    });
  // Both types merged in the same order: along a row across one continuous surface, stripe
  // edges follow this sequence one by one.
  by_rank_.clear();
  if (planes_[0].size() >= 65536 || planes_[1].size() >= 65536)
    throw RigError("light_planes", "more than 65535 light planes of one edge type");
  for (int t = 0; t < 2; ++t)
    for (int k = 0; k < static_cast<int>(planes_[t].size()); ++k) by_rank_.push_back(t * 65536 + k);
  auto column = [&](int code) {
    const PlaneCoeffs& p = planes_[code / 65536][code % 65536];
    return p.a + p.b * v_mid + p.qR * w_mid;
  };
  std::sort(by_rank_.begin(), by_rank_.end(), [&](int a, int b) { return column(a) < column(b); });
  for (int t = 0; t < 2; ++t) rank_[t].assign(planes_[t].size(), 0);
  for (int r = 0; r < static_cast<int>(by_rank_.size()); ++r) rank_[by_rank_[r] / 65536][by_rank_[r] % 65536] = r;
}

std::string StereoMoireReconstructor::methodName() const {
  return "stereo-moire (" + toString(params_.depth) + " depth)";
}

std::string StereoMoireReconstructor::searchSummary() const {
  std::ostringstream o;
  o << planes_[0].size() + planes_[1].size() << " light planes cross the view within the working range";
  if (planes_outside_view_ > 0) o << " (" << planes_outside_view_ << " of the rig's do not and are left out)";
  return o.str();
}

std::string StereoMoireReconstructor::summary(const StereoReconstructor::Workspace& base) const {
  const Stats& s = dynamic_cast<const Workspace&>(base).stats();
  std::ostringstream o;
  o << "edges: " << s.left_edges << " left, " << s.right_edges << " right; matched " << s.matched << " ("
    << s.region_edges << " by region vote), ambiguous "
    << s.ambiguous << ", unconfirmed " << s.unconfirmed << ", out of range " << s.out_of_range << ", order conflicts "
    << s.order_conflicts << ", shared " << s.shared_conflicts << ", off-plane curves " << s.biased_curves
    << ", weak run ends " << s.weak_ends << "; noise " << s.noise_left_gl << "/" << s.noise_right_gl << " gl";
  if (s.residual_offset_px != 0) o << "; common residual offset " << s.residual_offset_px << " px removed";
  return o.str();
}

void StereoMoireReconstructor::computeFrame(const StereoFrame& frame, StereoReconstructor::Workspace& ws) const {
  requireSingleShot(frame, "the stereo-moire reconstruction");
  match(frame.left.front(), frame.right.front(), own<Workspace>(ws, "stereo-moire reconstruction"));
}

namespace {
constexpr unsigned char kOutOfRange = 0, kUnconfirmed = 1, kAmbiguous = 2, kBiased = 3, kMatched = 4, kWeakEnd = 5,
                        kRegion = 6;  // labelled by the region vote, not yet checked against its curve
// Region vote: two curves join when at least this many of the row links between them, and this
// share of them, agree on the order step; an undecided edge takes part when its neighbouring
// orders lie this many sigmas apart in the left image (see voteRegions).
constexpr int kMinRowLinks = 3;
constexpr double kRowLinkShare = 0.8;
constexpr double kResolvableSigmas = 0.75;
// Virtual edges past the left image's border (candidatesOfRow): not closer to it than an edge
// the detector finds, and a stripe period that drifts by 2 % a period (perspective, slant).
constexpr double kVirtualMarginPx = 2.0, kVirtualDrift = 0.02;

// Residual cost of a candidate under the frame's noise model, r^2 / 2(s^2 + m^2): it explains
// its edge when the cost is below the gate's g^2 / 2.
template <typename Candidate>
double residualCost(const Candidate& c, double model2) {
  const double s2 = c.sigma2 + model2, r = c.residual;
  return 0.5 * r * r / s2;
}

double median(std::vector<float>& v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// The frame's noise figures are medians over every decided edge (tens of thousands): a regular
// sample of at most kMedianSamples of them (in `scratch`) estimates each to ~2 % (a median's
// standard error, 1.25 / sqrt(n) of the spread), far below what the gates resolve, from a tenth
// of the values or fewer. The residual offset's robust fit samples its edges the same way.
constexpr std::size_t kMedianSamples = 4000;
double sampledMedian(std::vector<float>& v, std::vector<float>& scratch) {
  if (v.size() <= kMedianSamples) return median(v);
  const std::size_t stride = (v.size() + kMedianSamples - 1) / kMedianSamples;
  scratch.clear();
  for (std::size_t k = 0; k < v.size(); k += stride) scratch.push_back(v[k]);
  return median(scratch);
}
}  // namespace

void StereoMoireReconstructor::match(const cv::Mat& left_in, const cv::Mat& right_in, Workspace& ws) const {
  const cv::Size size = rect_.imageSize();
  rect_.checkPair(left_in, right_in);

  rect_.rectifyLeft(left_in, ws.left_);
  rect_.rectifyRight(right_in, ws.right_);
  detector_.detect(ws.left_, ws.left_edges_);
  detector_.detect(ws.right_, ws.right_edges_);

  const int H = size.height, cap = ws.right_edges_.capacity();
  const size_t N = static_cast<size_t>(H) * cap;
  if (ws.cands_.size() != N * Workspace::kMaxCandidates) ws.cands_.resize(N * Workspace::kMaxCandidates);
  ws.ncand_.resize(N);
  ws.label_.resize(N);
  ws.fate_.resize(N);
  if (ws.row_matches_.size() != N) ws.row_matches_.resize(N);
  ws.row_count_.assign(H, 0);

  // 1. Candidates per right edge, 2. curves across rows (both row-parallel).
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) candidatesOfRow(v, ws);
  });
  ws.curves_.link(ws.right_edges_, params_.curves);

  // 3. Order assignment, twice: a first pass with a provisional model error measures the
  // frame's residual spread and curve biases on the curves it decides; the second decides with
  // what was measured (and applies the curve-bias test).
  Stats& s = ws.stats_;
  s = Stats{};
  const double m0 = std::clamp(0.1, params_.min_model_sigma_px, params_.max_model_sigma_px);
  Noise noise{m0 * m0, 0.0, 0.0, false};
  ws.est_r2_.clear();
  ws.est_s2_.clear();
  ws.est_bias_.clear();
  ws.est_se2_.clear();
  ws.est_r_.clear();
  assignOrders(ws, noise, true);
  if (params_.remove_residual_offset) s.residual_offset_px = static_cast<float>(removeResidualOffset(ws, noise.model2));
  const double floor2 = params_.min_model_sigma_px * params_.min_model_sigma_px;
  const double ceil2 = params_.max_model_sigma_px * params_.max_model_sigma_px;
  if (ws.est_r2_.size() >= 50) {
    // Median of a chi-square(1) variable is 0.455 of its mean.
    const double r2 = sampledMedian(ws.est_r2_, ws.median_scratch_) / 0.455;
    const double s2 = sampledMedian(ws.est_s2_, ws.median_scratch_);
    noise.model2 = std::clamp(r2 - s2, floor2, ceil2);
  } else {
    noise.model2 = ceil2;  // too little to measure: assume the worst model the gate allows
  }
  noise.bias_test = params_.curve_bias_sigmas > 0 && params_.max_curve_bias_fraction > 0;
  if (ws.est_bias_.size() >= 10) {
    noise.bias_center = median(ws.est_bias_);
    for (float& b : ws.est_bias_) b = std::abs(b - static_cast<float>(noise.bias_center));
    const double mad = 1.4826 * median(ws.est_bias_);
    noise.bias2 = std::max(mad * mad - median(ws.est_se2_), 0.0625 * floor2);
  } else {
    noise.bias2 = noise.model2;
  }
  s.decided_curves = assignOrders(ws, noise, false);
  // What stays ambiguous is decided region by region where the region's evidence allows.
  s.region_edges = voteRegions(ws, noise);
  // Rows carry decided orders into ambiguous neighbours; every newly decided curve is an anchor
  // for the next pass.
  resetPerEdge(ws.proposal_, ws.right_edges_, static_cast<signed char>(-1));
  // Rows one after the other: a pass is a few microseconds of label lookups, less than waking
  // the thread pool after the serial order assignment costs (paper-env2, two threads: 78 us in
  // parallel, 30 us so).
  for (int pass = 0; pass < params_.propagation_passes; ++pass) {
    for (int v = 0; v < H; ++v) proposeRow(v, ws, noise);
    const size_t added = acceptProposals(ws, noise);
    if (added == 0) break;
    s.decided_curves += added;
  }
  s.curves = ws.curves_.linkedCurveCount();
  s.model_sigma_px = static_cast<float>(std::sqrt(noise.model2));
  s.curve_bias_sigma_px = static_cast<float>(std::sqrt(noise.bias2));
  ws.model2_ = noise.model2;

  // Points of the labelled edges.
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) pointsOfRow(v, ws);
  });

  // Gather (rows stay in order, so matches are sorted by row, then x).
  ws.matches_.clear();
  s.left_edges = ws.left_edges_.total();
  s.right_edges = ws.right_edges_.total();
  s.noise_left_gl = ws.left_edges_.noiseSigma();
  s.noise_right_gl = ws.right_edges_.noiseSigma();
  for (int v = 0; v < H; ++v) {
    const EdgeMatch* m = ws.row_matches_.data() + static_cast<size_t>(v) * cap;
    ws.matches_.insert(ws.matches_.end(), m, m + ws.row_count_[v]);
    const int nr = ws.right_edges_.count(v);
    const unsigned char* fate = ws.fate_.data() + static_cast<size_t>(v) * cap;
    for (int j = 0; j < nr; ++j) {
      switch (fate[j]) {
        case kOutOfRange: ++s.out_of_range; break;
        case kUnconfirmed: ++s.unconfirmed; break;
        case kAmbiguous: ++s.ambiguous; break;
        case kBiased: ++s.biased_curves; break;
        case kWeakEnd: ++s.weak_ends; break;
        default: break;
      }
    }
  }
  // 4. Per-row constraints.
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

void StereoMoireReconstructor::candidatesOfRow(int v, Workspace& ws) const {
  const StripeEdges& LE = ws.left_edges_;
  const StripeEdges& RE = ws.right_edges_;
  const StripeEdge* le = LE.row(v);
  const int nl = LE.count(v);
  const StripeEdge* re = RE.row(v);
  const int nr = RE.count(v);
  const size_t base = static_cast<size_t>(v) * RE.capacity();
  constexpr int kC = Workspace::kMaxCandidates;
  const float gainL = StripeEdges::kPositionGain * LE.noiseSigma();
  const float gainR = StripeEdges::kPositionGain * RE.noiseSigma();
  const double W1 = rect_.imageSize().width - 1;
  const double rmax = params_.max_residual_px;
  const float ratio = static_cast<float>(params_.max_level_ratio);
  const double fb = rect_.fx() * rect_.baseline();

  for (int j = 0; j < nr; ++j) {
    const size_t e = base + j;
    ws.ncand_[e] = 0;
    ws.label_[e] = -1;
    ws.fate_[e] = kOutOfRange;
    Workspace::Candidate* cand = ws.cands_.data() + e * kC;
    const StripeEdge& er = re[j];
    const double xr = er.x;
    const double sr = gainR / er.slope;
    const auto& planes = planes_[er.type == EdgeType::Rising ? 1 : 0];
    const int K = static_cast<int>(planes.size());
    if (K == 0 || nl == 0) continue;
    // The ray of this edge meets the same-type planes at inverse depths w_k, monotonic in k (it
    // crosses the projector's fan in order), and a plane predicts the left edge at
    // x_L = x_R - dcx + f B w_k. So instead of testing every plane, each left edge of the same
    // type inside the working range's window is put among the planes by binary search on its
    // stereo inverse depth; only its two neighbouring planes can be its evidence.
    auto wk = [&](int k) {
      const PlaneCoeffs& c = planes[k];
      return (xr - (c.a + c.b * v)) * c.inv_qR;
    };
    const bool inc = wk(K - 1) >= wk(0);
    auto plane = [&](int t) { return inc ? t : K - 1 - t; };  // t: position in increasing-w order
    auto firstAtLeast = [&](double w) {
      int lo = 0, hi = K;
      while (lo < hi) {
        const int mid = (lo + hi) / 2;
        if (wk(plane(mid)) < w) lo = mid + 1;
        else hi = mid;
      }
      return lo;
    };
    const int t_lo = firstAtLeast(w_min_), t_hi = firstAtLeast(w_max_above_) - 1;
    if (t_lo > t_hi) continue;
    const double xmin = xr - dcx_ + fb * wk(plane(t_lo)) - rmax, xmax = xr - dcx_ + fb * wk(plane(t_hi)) + rmax;
    if (xmax < 0 || xmin > W1) continue;  // every prediction falls outside the left image
    ws.fate_[e] = kUnconfirmed;
    int n = 0;
    // Evidence of a left edge at xl (variance sl2 of its position; index i, -1 for a virtual one)
    // for the one or two planes either side of its stereo inverse depth.
    auto evidence = [&](double xl, double sl2, int i) {
      const int t0 = firstAtLeast((xl - xr + dcx_) / fb);
      for (int t = std::max(t_lo, t0 - 1); t <= std::min(t_hi, t0); ++t) {
        const int k = plane(t);
        const PlaneCoeffs& c = planes[k];
        const double res = xl - (xr - dcx_ + fb * wk(k));
        // Distance to the next fringe order's prediction (the curve-bias test weighs offsets
        // against it). Evidence for neighbouring orders is kept even when they are closer than
        // the edges' uncertainty: the likelihood then finds no margin, and the curve is left out.
        double spacing = std::numeric_limits<double>::infinity();
        for (int nb : {k - 1, k + 1})
          if (nb >= 0 && nb < K) spacing = std::min(spacing, fb * std::abs(wk(nb) - wk(k)));
        if (std::abs(res) > rmax) continue;
        const double g = c.qL * c.inv_qR;  // d x_L,pred / d x_R
        Workspace::Candidate cd{static_cast<float>(res), static_cast<float>(sl2 + g * g * sr * sr),
                                static_cast<float>(std::isfinite(spacing) ? spacing : 1e6), k, i};
        // One candidate per plane (the nearer left edge), at most kC (the nearest ones).
        int slot = -1;
        for (int q = 0; q < n && slot < 0; ++q)
          if (cand[q].plane == k) slot = q;
        if (slot >= 0) {
          if (std::abs(cand[slot].residual) <= std::abs(cd.residual)) slot = -1;
        } else if (n < kC) {
          slot = n++;
        } else {
          int worst = 0;
          for (int q = 1; q < n; ++q)
            if (std::abs(cand[q].residual) > std::abs(cand[worst].residual)) worst = q;
          if (std::abs(cand[worst].residual) > std::abs(cd.residual)) slot = worst;
        }
        if (slot >= 0) cand[slot] = cd;
      }
    };
    const StripeEdge* first = std::lower_bound(le, le + nl, xmin, [](const StripeEdge& a, double x) { return a.x < x; });
    for (int i = static_cast<int>(first - le); i < nl && le[i].x <= xmax; ++i) {
      const StripeEdge& el = le[i];
      if (el.type != er.type || !levelsAlike(el, er, ratio)) continue;
      const double sl = gainL / el.slope;
      evidence(el.x, sl * sl, i);
    }
    // Beyond the left image's border. Where the window reaches past it, the true partner may lie
    // there, and an alias of it a period inside then fits alone (no other plane has evidence):
    // the stripes are continued past the border by their last period there, as virtual edges
    // that compete for the curve like real ones but are never matched. Only where the stripes
    // run up to the border (the last same-type period ends within two periods of it).
    for (int side = 0; side < 2 && params_.border_periods > 0; ++side) {
      if (side == 0 ? xmax <= W1 - kVirtualMarginPx : xmin >= kVirtualMarginPx) continue;
      const int dir = side == 0 ? -1 : 1;  // direction of the scan for the last two edges
      int a = -1, b = -1;
      for (int i = side == 0 ? nl - 1 : 0; i >= 0 && i < nl; i += dir)
        if (le[i].type == er.type) {
          if (b < 0) b = i;
          else {
            a = i;
            break;
          }
        }
      if (a < 0) continue;
      const double period = std::abs(le[b].x - le[a].x), last = le[b].x;
      const double gap = side == 0 ? W1 - last : last;
      if (!(period > 0) || gap > 2 * period) continue;
      const double sl = gainL / le[b].slope;
      for (int q = 1; q <= params_.border_periods; ++q) {
        const double xv = last - dir * q * period;
        if (side == 0 ? xv > xmax : xv < xmin) break;
        if (side == 0 ? xv < W1 - kVirtualMarginPx : xv > kVirtualMarginPx) continue;  // would have been seen
        const double drift = kVirtualDrift * q * period;
        evidence(xv, sl * sl + drift * drift, -1);
      }
    }
    ws.ncand_[e] = static_cast<unsigned char>(n);
  }
}

double StereoMoireReconstructor::removeResidualOffset(Workspace& ws, double model2) const {
  // A calibration error (the projector's pose or focal length a little off, the cameras'
  // rectification) moves every prediction by about the same amount. The curve-bias test already
  // centres on the frame's median curve bias; here that common offset leaves every residual
  // before the orders are decided, so that the gates need not widen to hold it. Measured as a
  // robust mean (Tukey's biweight) of the first pass's decided residuals, whose few wrong orders
  // are its outliers. Only a constant: a field that varies across the image can also absorb an
  // alias's vernier, which does vary, and then make a whole alias region fit (family seed 73,
  // the projector yawed 0.03 deg: 119 -> 30 845 wrong points with an affine field; see
  // docs/architecture.md, "Calibration error").
  const std::size_t n = ws.est_r_.size();
  constexpr std::size_t kMinSamples = 200;
  constexpr int kIterations = 6;
  if (n < kMinSamples) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, n / kMedianSamples);
  auto& z = ws.offset_scratch_;
  z.clear();
  for (std::size_t k = 0; k < n; k += stride) z.push_back(ws.est_r_[k]);
  double a = median(z);
  // Each sample's inverse standard deviation once (a root and a divide per sample; the
  // iterations below are then multiply-adds), and the scale once, from the median absolute
  // deviation about the median.
  auto& wt = ws.offset_weights_;
  wt.clear();
  z.clear();
  for (std::size_t k = 0; k < n; k += stride) {
    const double r = ws.est_r_[k], inv_s = 1.0 / std::sqrt(ws.est_s2_[k] + model2);
    wt.push_back({r, inv_s * inv_s, inv_s});
    z.push_back(static_cast<float>(std::abs(r - a) * inv_s));
  }
  const double inv_tukey = 1.0 / (4.685 * std::max(1e-6, 1.4826 * static_cast<double>(median(z))));
  for (auto& t : wt) t[2] *= inv_tukey;
  for (int it = 0; it < kIterations; ++it) {
    // Four partial sums: one running sum is a chain of dependent adds, the loop's bottleneck.
    double sw[4] = {0, 0, 0, 0}, swr[4] = {0, 0, 0, 0};
    const std::size_t m = wt.size();
    for (std::size_t k = 0; k < m; ++k) {
      const auto& [r, w0, scale] = wt[k];
      const double u = (r - a) * scale, q = 1 - u * u;
      const double w = std::abs(u) < 1.0 ? w0 * q * q : 0.0;
      sw[k & 3] += w;
      swr[k & 3] += w * r;
    }
    const double sum_w = (sw[0] + sw[1]) + (sw[2] + sw[3]);
    if (!(sum_w > 0)) return 0.0;
    const double next = ((swr[0] + swr[1]) + (swr[2] + swr[3])) / sum_w;
    const bool converged = std::abs(next - a) < 1e-4;  // px: far below any edge's noise
    a = next;
    if (converged) break;
  }
  a = std::clamp(a, -0.5 * params_.max_residual_px, 0.5 * params_.max_residual_px);
  if (!(std::abs(a) >= params_.min_residual_offset_px)) return 0.0;
  const StripeEdges& RE = ws.right_edges_;
  constexpr int kC = Workspace::kMaxCandidates;
  // The first pass's curves may cover only part of the frame: the offset must bring the whole
  // frame closer to its light planes, the median over the right edges of its nearest
  // candidate's |residual| falling by 10 % (over a regular sample of them, as sampledMedian).
  {
    auto& before = ws.offset_scratch_;
    auto& after = ws.offset_scratch2_;
    before.clear();
    after.clear();
    const std::size_t stride = std::max<std::size_t>(1, (RE.total() + kMedianSamples - 1) / kMedianSamples);
    std::size_t seen = 0;
    for (int v = 0; v < RE.rows(); ++v)
      for (int i = 0; i < RE.count(v); ++i) {
        const std::size_t e = static_cast<std::size_t>(v) * RE.capacity() + i;
        if (ws.ncand_[e] == 0 || seen++ % stride) continue;
        const Workspace::Candidate* cand = ws.cands_.data() + e * kC;
        float b = std::numeric_limits<float>::infinity(), b2 = b;
        for (int c = 0; c < ws.ncand_[e]; ++c) {
          b = std::min(b, std::abs(cand[c].residual));
          b2 = std::min(b2, std::abs(cand[c].residual - static_cast<float>(a)));
        }
        before.push_back(b);
        after.push_back(b2);
      }
    if (before.empty() || !(median(after) <= 0.9 * median(before))) return 0.0;
  }
  // Remove it from every candidate, from the samples (the model error is measured on them next)
  // and from the curve biases.
  const float af = static_cast<float>(a);
  cv::parallel_for_(cv::Range(0, RE.rows()), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      for (int i = 0; i < RE.count(v); ++i) {
        const std::size_t e = static_cast<std::size_t>(v) * RE.capacity() + i;
        Workspace::Candidate* cand = ws.cands_.data() + e * kC;
        for (int c = 0; c < ws.ncand_[e]; ++c) cand[c].residual -= af;
      }
  });
  for (std::size_t k = 0; k < n; ++k) {
    ws.est_r_[k] -= af;
    ws.est_r2_[k] = ws.est_r_[k] * ws.est_r_[k];
  }
  for (float& b : ws.est_bias_) b -= af;
  return a;
}

size_t StereoMoireReconstructor::assignOrders(Workspace& ws, const Noise& noise, bool estimate) const {
  const StripeEdges& RE = ws.right_edges_;
  const int H = RE.rows(), cap = RE.capacity();
  std::fill(ws.label_.begin(), ws.label_.end(), static_cast<signed char>(-1));
  size_t decided = 0;
  for (int v = 0; v < H; ++v) {
    const int nr = RE.count(v);
    for (int j = 0; j < nr; ++j) {
      const size_t head = static_cast<size_t>(v) * cap + j;
      if (ws.curves_.up(head) >= 0) continue;
      // The curve starting here, row by row.
      ws.curves_.curveFrom(head, ws.chain_);
      const int n = static_cast<int>(ws.chain_.size());
      for (int e : ws.chain_)
        if (ws.fate_[e] != kOutOfRange) ws.fate_[e] = ws.ncand_[e] ? kUnconfirmed : ws.fate_[e];
      const size_t before = decided;
      decideRun(ws, ws.chain_.data(), n, noise, estimate, decided);
      if (decided == before) continue;
      // Split: the edges the curve's plane does not explain, in runs along the curve, are
      // decided again on their own (the curve crossed a depth or shadow boundary).
      for (int a = 0; a < n;) {
        if (ws.label_[ws.chain_[a]] >= 0 || ws.ncand_[ws.chain_[a]] == 0) {
          ++a;
          continue;
        }
        int b = a;
        while (b < n && ws.label_[ws.chain_[b]] < 0 && ws.ncand_[ws.chain_[b]] > 0) ++b;
        decideRun(ws, ws.chain_.data() + a, b - a, noise, estimate, decided);
        a = b;
      }
    }
  }
  return decided;
}

void StereoMoireReconstructor::markOutvoted(Workspace& ws, const int* edges, int n, int plane, const Noise& noise,
                                            bool real_only) const {
  // A curve that crosses a depth edge can carry its plane onto the other surface, where an alias
  // of that surface's own plane happens to continue it: the whole curve then fits, and nothing
  // splits. But the part beyond the edge fits its own plane better. For each other plane with
  // evidence on the curve, the contiguous part that prefers it most (the maximum-sum run of
  // per-edge cost differences) is left to be decided on its own when it prefers it by the
  // margin: `min_margin_edges`, and `segment_margin_fraction` of its edges, in edges' worth.
  constexpr int kC = Workspace::kMaxCandidates;
  const double cout = 0.5 * params_.gate_sigmas * params_.gate_sigmas;
  auto& excl = ws.excl_;
  excl.assign(n, 0);
  if (!(params_.segment_margin_fraction > 0)) return;
  auto costOf = [&](int q, int pl) {
    const Workspace::Candidate* cand = ws.cands_.data() + static_cast<size_t>(edges[q]) * kC;
    for (int c = 0; c < ws.ncand_[edges[q]]; ++c)
      if (cand[c].plane == pl && !(real_only && cand[c].left < 0)) return std::min(cout, residualCost(cand[c], noise.model2));
    return cout;
  };
  auto& others = ws.others_;
  others.clear();
  for (int q = 0; q < n; ++q) {
    const Workspace::Candidate* cand = ws.cands_.data() + static_cast<size_t>(edges[q]) * kC;
    for (int c = 0; c < ws.ncand_[edges[q]]; ++c)
      if (cand[c].plane != plane && !(real_only && cand[c].left < 0) &&
          std::find(others.begin(), others.end(), cand[c].plane) == others.end())
        others.push_back(cand[c].plane);
  }
  for (int other : others) {
    double run = 0, top = 0;
    int a = 0, ta = 0, tb = -1;
    for (int q = 0; q < n; ++q) {
      if (run <= 0) {
        run = 0;
        a = q;
      }
      run += costOf(q, plane) - costOf(q, other);
      if (run > top) {
        top = run;
        ta = a;
        tb = q;
      }
    }
    if (tb < ta) continue;
    int m = 0;
    for (int q = ta; q <= tb; ++q) m += ws.ncand_[edges[q]] > 0;
    if (top / cout >= std::max(params_.min_margin_edges, params_.segment_margin_fraction * m))
      for (int q = ta; q <= tb; ++q) excl[q] = 1;
  }
}

void StereoMoireReconstructor::decideRun(Workspace& ws, const int* edges, int n, const Noise& noise, bool estimate,
                                         size_t& decided) const {
  constexpr int kC = Workspace::kMaxCandidates;
  const double g = params_.gate_sigmas, cout = 0.5 * g * g;
  auto& sc = ws.scores_;
  sc.clear();
  for (int q = 0; q < n; ++q) {
    const int e = edges[q];
    const Workspace::Candidate* cand = ws.cands_.data() + static_cast<size_t>(e) * kC;
    for (int c = 0; c < ws.ncand_[e]; ++c) {
      const double s2 = cand[c].sigma2 + noise.model2, r = cand[c].residual;
      const double cost = residualCost(cand[c], noise.model2);
      if (cost >= cout) continue;
      auto it = std::find_if(sc.begin(), sc.end(), [&](const Workspace::LabelScore& l) { return l.plane == cand[c].plane; });
      if (it == sc.end()) {
        sc.push_back({cand[c].plane, 0, 0.0, 0.0, 0.0, 0.0});
        it = sc.end() - 1;
      }
      it->n += 1;
      it->gain += cost;  // summed costs for now; the gain is formed below
      it->sw += 1.0 / s2;
      it->swr += r / s2;
      it->spacing += cand[c].spacing;
    }
  }
  if (sc.empty()) return;  // no plane explains any edge: they stay unconfirmed
  // Gain of a plane over "no plane": cout for each edge it has evidence at (whether a left edge
  // is there at all is independent from edge to edge), less the residual costs. Residuals of one
  // curve share its bias (slant, blur, calibration), so they are not independent: with a bias
  // spread sigma_b, n residuals weigh as n / (1 + sigma_b^2 sum 1/s_i^2) independent ones, at
  // most s^2 / sigma_b^2 however long the curve, and two planes that both have evidence all
  // along a curve are told apart no better than the frame's bias spread allows.
  for (auto& l : sc) l.gain = l.n * cout - l.gain / (1.0 + noise.bias2 * l.sw);
  int best = 0;
  for (int l = 1; l < static_cast<int>(sc.size()); ++l)
    if (sc[l].gain > sc[best].gain) best = l;
  double second = 0.0;  // "no plane" is always a runner-up
  for (int l = 0; l < static_cast<int>(sc.size()); ++l)
    if (l != best) second = std::max(second, sc[l].gain);
  const auto& B = sc[best];

  auto mark = [&](unsigned char fate) {
    for (int q = 0; q < n; ++q)
      if (ws.ncand_[edges[q]]) ws.fate_[edges[q]] = fate;
  };
  if (B.n < params_.min_curve_edges) return;
  const double margin = (B.gain - second) / cout;
  if (margin < std::max(params_.min_margin_edges, params_.margin_fraction * B.n / (1.0 + noise.bias2 * B.sw))) {
    mark(kAmbiguous);
    return;
  }
  // Paired test: where the runner-up plane has evidence on much of the winner's support, the
  // winner must beat it on those common edges too. Otherwise the win comes from edges whose left
  // partner only the winner can see (an occlusion, the left image's border): an alias pair that
  // fits alike wherever both are seen is ambiguous, however long the curve.
  if (params_.paired_support_fraction <= 1.0) {
    int runner = -1;
    for (int l = 0; l < static_cast<int>(sc.size()); ++l)
      if (l != best && (runner < 0 || sc[l].gain > sc[runner].gain)) runner = l;
    if (runner >= 0) {
      int nc = 0;
      double cb = 0, cs = 0, swb = 0, sws = 0;
      for (int q = 0; q < n; ++q) {
        const Workspace::Candidate* cand = ws.cands_.data() + static_cast<size_t>(edges[q]) * kC;
        double kb = -1, ks = -1, wb = 0, wr = 0;
        for (int c = 0; c < ws.ncand_[edges[q]]; ++c) {
          const double s2 = cand[c].sigma2 + noise.model2, cost = residualCost(cand[c], noise.model2);
          if (cost >= cout) continue;
          if (cand[c].plane == B.plane) kb = cost, wb = 1.0 / s2;
          if (cand[c].plane == sc[runner].plane) ks = cost, wr = 1.0 / s2;
        }
        if (kb < 0 || ks < 0) continue;
        ++nc, cb += kb, cs += ks, swb += wb, sws += wr;
      }
      if (nc >= params_.paired_support_fraction * B.n) {
        const double paired = (cs / (1.0 + noise.bias2 * sws) - cb / (1.0 + noise.bias2 * swb)) / cout;
        if (paired < std::max(params_.min_margin_edges, params_.margin_fraction * nc / (1.0 + noise.bias2 * swb))) {
          mark(kAmbiguous);
          return;
        }
      }
    }
  }
  // Resolvability: an edge that is not a light-plane edge (a shadow boundary) lies at a random
  // offset within the order spacing s of the nearest plane, and passes the bias test below when
  // that offset is within z sigma_c (sigma_c: the curve's bias uncertainty), which happens with
  // probability 2 z sigma_c / s. Where that chance exceeds max_false_plane_rate, the rig cannot
  // tell such an edge from a light-plane edge here, and no order is trusted.
  const double sigma_c = std::sqrt(1.0 / B.sw + noise.bias2);
  if (noise.bias_test && 2.0 * params_.curve_bias_sigmas * sigma_c > params_.max_false_plane_rate * B.spacing / B.n) {
    mark(kAmbiguous);
    return;
  }
  // Curve bias: a light-plane edge is seen where its plane predicts it, so its curve's mean
  // residual stays within the frame's spread of curve biases; a shadow or silhouette edge near a
  // plane keeps a fixed offset along its whole length.
  const double bias = B.swr / B.sw - noise.bias_center, se2 = 1.0 / B.sw, spacing = B.spacing / B.n;
  if (noise.bias_test && std::abs(bias) > params_.curve_bias_sigmas * std::sqrt(se2 + noise.bias2) &&
      std::abs(bias) > params_.max_curve_bias_fraction * spacing) {
    mark(kBiased);
    return;
  }
  markOutvoted(ws, edges, n, B.plane, noise);
  if (estimate && B.n >= 5) {
    ws.est_bias_.push_back(static_cast<float>(B.swr / B.sw));
    ws.est_se2_.push_back(static_cast<float>(se2));
  }
  for (int q = 0; q < n; ++q) {
    const int e = edges[q];
    if (ws.excl_[q]) continue;  // decided on its own (assignOrders' split)
    const Workspace::Candidate* cand = ws.cands_.data() + static_cast<size_t>(e) * kC;
    for (int c = 0; c < ws.ncand_[e]; ++c) {
      if (cand[c].plane != B.plane) continue;
      const double r = cand[c].residual;
      if (residualCost(cand[c], noise.model2) >= cout) break;
      if (cand[c].left < 0) {  // its partner lies past the left image's border
        ws.fate_[e] = kOutOfRange;
        break;
      }
      ws.label_[e] = static_cast<signed char>(c);
      ws.fate_[e] = kMatched;
      if (estimate && B.n >= 5) {
        ws.est_r2_.push_back(static_cast<float>(r * r));
        ws.est_s2_.push_back(cand[c].sigma2);
        ws.est_r_.push_back(static_cast<float>(r));
      }
      break;
    }
  }
  ++decided;
}

void StereoMoireReconstructor::proposeRow(int v, Workspace& ws, const Noise& noise) const {
  const StripeEdges& RE = ws.right_edges_;
  const StripeEdge* re = RE.row(v);
  const int nr = RE.count(v);
  const size_t base = static_cast<size_t>(v) * RE.capacity();
  constexpr int kC = Workspace::kMaxCandidates;
  const double cout = 0.5 * params_.gate_sigmas * params_.gate_sigmas;
  auto rankOf = [&](int j) {
    const size_t e = base + j;
    const int t = re[j].type == EdgeType::Rising ? 1 : 0;
    return rank_[t][ws.cands_[e * kC + ws.label_[e]].plane];
  };
  int ja = -1;
  for (int jb = 0; jb < nr; ++jb) {
    if (ws.label_[base + jb] < 0) continue;
    // Between two decided edges whose planes are exactly as many positions apart as there are
    // edges between them, the row crosses one surface edge by edge (a depth step or a missed
    // edge breaks the count, and nothing is proposed).
    if (ja >= 0 && jb - ja > 1 && rankOf(jb) - rankOf(ja) == jb - ja) {
      const int ra = rankOf(ja);
      for (int j = ja + 1; j < jb; ++j) {
        const size_t e = base + j;
        if (ws.fate_[e] != kAmbiguous) continue;
        const int code = by_rank_[ra + (j - ja)];
        if (code / 65536 != (re[j].type == EdgeType::Rising ? 1 : 0)) break;  // types disagree: not one surface
        const Workspace::Candidate* cand = ws.cands_.data() + e * kC;
        for (int c = 0; c < ws.ncand_[e]; ++c)
          if (cand[c].plane == code % 65536 && cand[c].left >= 0 && residualCost(cand[c], noise.model2) < cout)
            ws.proposal_[e] = static_cast<signed char>(c);
      }
    }
    ja = jb;
  }
}

size_t StereoMoireReconstructor::acceptProposals(Workspace& ws, const Noise& noise) const {
  const StripeEdges& RE = ws.right_edges_;
  const int H = RE.rows(), cap = RE.capacity();
  constexpr int kC = Workspace::kMaxCandidates;
  const double cout = 0.5 * params_.gate_sigmas * params_.gate_sigmas;
  size_t decided = 0;
  auto& votes = ws.votes_;
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t head = static_cast<size_t>(v) * cap + j;
      if (ws.curves_.up(head) >= 0) continue;
      ws.curves_.curveFrom(head, ws.chain_);
      votes.clear();
      int total = 0, first = -1, last = -1;
      for (int q = 0; q < static_cast<int>(ws.chain_.size()); ++q) {
        const int e = ws.chain_[q];
        if (ws.proposal_[e] < 0) continue;
        if (first < 0) first = q;
        last = q;
        const int plane = ws.cands_[static_cast<size_t>(e) * kC + ws.proposal_[e]].plane;
        ws.proposal_[e] = -1;
        auto it = std::find_if(votes.begin(), votes.end(), [&](const Workspace::Vote& x) { return x.plane == plane; });
        if (it == votes.end()) votes.push_back({plane, 1});
        else ++it->n;
        ++total;
      }
      if (votes.empty()) continue;
      const auto B = *std::max_element(votes.begin(), votes.end(),
                                       [](const Workspace::Vote& a, const Workspace::Vote& b) { return a.n < b.n; });
      if (B.n < params_.min_votes || B.n < params_.min_vote_share * total) continue;
      markOutvoted(ws, ws.chain_.data(), static_cast<int>(ws.chain_.size()), B.plane, noise);
      // Only the part of the curve between its first and last proposal: beyond, the curve may
      // have crossed onto another surface where an alias of the plane continues it.
      for (int q = first; q <= last; ++q) {
        const int e = ws.chain_[q];
        if (ws.fate_[e] != kAmbiguous || ws.excl_[q]) continue;
        const Workspace::Candidate* cand = ws.cands_.data() + static_cast<size_t>(e) * kC;
        for (int c = 0; c < ws.ncand_[e]; ++c)
          if (cand[c].plane == B.plane && cand[c].left >= 0 && residualCost(cand[c], noise.model2) < cout) {
            ws.label_[e] = static_cast<signed char>(c);
            ws.fate_[e] = kMatched;
            break;
          }
      }
      ++decided;
    }
  return decided;
}

namespace {
// Union-find with an order offset per link: after find(), offset[a] is a's order less its root's.
int findRegion(std::vector<int>& parent, std::vector<int>& offset, int a) {
  int root = a, acc = 0;
  while (parent[root] != root) {
    acc += offset[root];
    root = parent[root];
  }
  while (parent[a] != root) {  // path compression, keeping the offsets to the root
    const int next = parent[a], o = offset[a];
    parent[a] = root;
    offset[a] = acc;
    acc -= o;
    a = next;
  }
  return root;
}
}  // namespace

size_t StereoMoireReconstructor::voteRegions(Workspace& ws, const Noise& noise) const {
  if (!(params_.region_margin_fraction > 0)) return 0;
  const StripeEdges& RE = ws.right_edges_;
  const int H = RE.rows(), cap = RE.capacity();
  const size_t N = static_cast<size_t>(H) * cap;
  constexpr int kC = Workspace::kMaxCandidates;
  constexpr int kNone = std::numeric_limits<int>::min();
  const double cout = 0.5 * params_.gate_sigmas * params_.gate_sigmas;
  // The frame's edges in row-major order (a row holds far fewer edges than its `cap` slots, so
  // passes over the edges, not over all slots).
  auto forEachEdge = [&](auto&& f) {
    for (int v = 0; v < H; ++v) {
      const size_t base = static_cast<size_t>(v) * cap;
      for (int j = 0; j < RE.count(v); ++j) f(base + j);
    }
  };
  auto typeOf = [&](size_t e) { return RE.row(static_cast<int>(e / cap))[e % cap].type == EdgeType::Rising ? 1 : 0; };
  auto rankOf = [&](size_t e, int c) { return rank_[typeOf(e)][ws.cands_[e * kC + c].plane]; };

  // Regions: union-find over the decided and the ambiguous edges, with each edge's order offset
  // to its root; `order` holds a root's order where a decided edge fixes it (kNone otherwise).
  auto& parent = ws.region_parent_;
  auto& offset = ws.region_offset_;
  auto& order = ws.region_order_;
  // Only where neighbouring orders lie kResolvableSigmas apart in the left image: closer, an
  // edge's candidates (the planes either side of its left partners' depths) need not hold its
  // own order, and a region's order steps stand for nothing. Measured, not fitted to a scene: on
  // the family (300 scenes) every value from 0 to 0.75 gives the same points, 1.0 loses 17 000
  // right points in 4 scenes and 1.5 (the first choice) 59 000 in 21, 200 of them wrong; orders
  // 0.1 px apart (AmbiguousEdgesAreCountedNotGuessed, shadow boundaries then pass for light-plane
  // edges) are guessed below 0.35 (441 wrong of 7 904 points at 0.25).
  auto undecidedEdge = [&](size_t e) {
    if (ws.fate_[e] != kAmbiguous || ws.ncand_[e] == 0) return false;
    const Workspace::Candidate* cand = ws.cands_.data() + e * kC;
    for (int c = 0; c < ws.ncand_[e]; ++c)
      if (cand[c].spacing < kResolvableSigmas * std::sqrt(cand[c].sigma2 + noise.model2)) return false;
    return true;
  };
  bool any = false;  // most frames of a well-posed rig have nothing to vote on: no pass over N then
  for (int v = 0; v < H && !any; ++v)
    for (int j = 0; j < RE.count(v) && !any; ++j) any = undecidedEdge(static_cast<size_t>(v) * cap + j);
  if (!any) return 0;
  parent.assign(N, -1);
  offset.assign(N, 0);
  order.assign(N, kNone);
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      const bool undecided = undecidedEdge(e);
      if (!undecided && ws.label_[e] < 0) continue;
      parent[e] = static_cast<int>(e);
      if (!undecided) order[e] = rankOf(e, ws.label_[e]);
    }
  // The candidates an edge stands for in the votes: a decided edge its own, an undecided one each
  // inside the gate; with `all`, every one inside the gate (the links' test). f(candidate, rank,
  // residual cost).
  auto each = [&](size_t e, auto&& f, bool all) {
    const Workspace::Candidate* cand = ws.cands_.data() + e * kC;
    const int t = typeOf(e);
    const bool one = ws.label_[e] >= 0 && !all;
    const int c0 = one ? ws.label_[e] : 0, c1 = one ? c0 + 1 : ws.ncand_[e];
    for (int c = c0; c < c1; ++c) {
      const double cost = residualCost(cand[c], noise.model2);
      if (cost < cout) f(cand[c], rank_[t][cand[c].plane], cost);
    }
  };
  // Links, order(b) - order(a) = d. A link that would contradict a cycle or the decided edges of
  // the two regions is dropped: it crossed a depth edge.
  auto unite = [&](int a, int b, int d) {
    const int ra = findRegion(parent, offset, a), rb = findRegion(parent, offset, b);
    if (ra == rb) return;
    const int o = d + offset[a] - offset[b];  // order(rb) - order(ra)
    if (order[ra] != kNone && order[rb] != kNone && order[rb] != order[ra] + o) return;
    parent[rb] = ra;
    offset[rb] = o;
    if (order[ra] == kNone && order[rb] != kNone) order[ra] = order[rb] - o;
    return;
  };
  // A link holds when every order of the edge with fewer continues on the other: on one surface
  // all aliases continue alike, across a depth edge rarely all. Across the row the next edge lies
  // on the next light plane (either type), its left partner further right; along the curve on
  // the same plane.
  auto& links = ws.region_links_;  // per edge: 1 linked to the next in the row, 2 to the next on the curve
  links.assign(N, 0);
  // Hypotheses are left edges (each brings the one or two planes either side of its depth): a
  // hypothesis of e continues on f when f has a candidate on the next left edge (row) or the same
  // one's row below (curve) whose plane is d positions on. Virtual candidates are not counted.
  auto linked = [&](size_t e, size_t f, int d, bool row) {
    int lefts_e[kC], lefts_f[kC], na = 0, nb = 0, pairs = 0;
    each(e, [&](const Workspace::Candidate& x, int, double) {
      if (x.left >= 0 && std::find(lefts_e, lefts_e + na, x.left) == lefts_e + na) lefts_e[na++] = x.left;
    }, true);
    each(f, [&](const Workspace::Candidate& y, int, double) {
      if (y.left >= 0 && std::find(lefts_f, lefts_f + nb, y.left) == lefts_f + nb) lefts_f[nb++] = y.left;
    }, true);
    for (int h = 0; h < na; ++h) {
      bool cont = false;
      each(e, [&](const Workspace::Candidate& x, int rx, double) {
        if (x.left != lefts_e[h]) return;
        each(f, [&](const Workspace::Candidate& y, int ry, double) {
          cont |= ry == rx + d && y.left >= 0 && (!row || y.left == x.left + 1);
        }, true);
      }, true);
      pairs += cont;
    }
    return pairs >= 1 && pairs >= std::min(na, nb);
  };
  // First the curves (their edges one after the other), then the row links between two curves,
  // which must agree: at least kMinRowLinks of them and kRowLinkShare of those between the two
  // give the same order step. One row that crosses a depth edge where an alias continues the
  // surface does not join the two; strongest first.
  for (int v = 0; v + 1 < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      const int d = ws.curves_.down(e);
      const size_t f = static_cast<size_t>(v + 1) * cap + d;
      if (parent[e] >= 0 && d >= 0 && parent[f] >= 0 && linked(e, f, 0, false)) {
        unite(static_cast<int>(e), static_cast<int>(f), 0);
        links[e] |= 2;
      }
    }
  auto& steps = ws.region_steps_;
  steps.clear();
  // A row link whose two edges both continue, linked, from the two edges of a link in the row
  // above joins the same two regions with the same step: it adds to that entry's count instead of
  // a new entry (one entry per run of such rows, not one per row, to sort below).
  auto& step_above = ws.region_step_above_;  // per edge slot of the row above: its entry, -1 none
  auto& step_here = ws.region_step_here_;
  step_above.assign(cap, -1);
  step_here.assign(cap, -1);
  for (int v = 0; v < H; ++v) {
    const int nv = RE.count(v);
    for (int j = 0; j < nv; ++j) step_here[j] = -1;
    for (int j = 0; j + 1 < nv; ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      if (parent[e] < 0 || parent[e + 1] < 0 || !linked(e, e + 1, 1, true)) continue;
      links[e] |= 1;
      const int ra = findRegion(parent, offset, static_cast<int>(e)), rb = findRegion(parent, offset, static_cast<int>(e + 1));
      if (ra == rb) continue;
      const int step = 1 + offset[e] - offset[e + 1];  // order(rb) - order(ra)
      const Workspace::RegionStep st = ra < rb ? Workspace::RegionStep{ra, rb, step, 1} : Workspace::RegionStep{rb, ra, -step, 1};
      int above = -1;
      if (v > 0) {
        const size_t u = static_cast<size_t>(v - 1) * cap;
        const int ua = ws.curves_.up(e), ub = ws.curves_.up(e + 1);
        if (ua >= 0 && ub == ua + 1 && (links[u + ua] & 2) && (links[u + ub] & 2)) above = step_above[ua];
      }
      if (above >= 0 && steps[above].a == st.a && steps[above].b == st.b && steps[above].step == st.step) {
        ++steps[above].n;
        step_here[j] = above;
      } else {
        step_here[j] = static_cast<int>(steps.size());
        steps.push_back(st);
      }
    }
    std::swap(step_above, step_here);
  }
  std::sort(steps.begin(), steps.end(), [](const Workspace::RegionStep& x, const Workspace::RegionStep& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.step < y.step;
  });
  size_t kept = 0;
  for (size_t a = 0; a < steps.size();) {
    size_t b = a, best = a;
    int total = 0, best_n = 0;
    while (b < steps.size() && steps[b].a == steps[a].a && steps[b].b == steps[a].b) {
      size_t c = b;
      int n = 0;
      while (c < steps.size() && steps[c].a == steps[b].a && steps[c].b == steps[b].b && steps[c].step == steps[b].step)
        n += steps[c++].n;
      total += n;
      if (n > best_n) best_n = n, best = b;
      b = c;
    }
    if (best_n >= kMinRowLinks && best_n >= kRowLinkShare * total) steps[kept++] = {steps[best].a, steps[best].b, steps[best].step, best_n};
    a = b;
  }
  steps.resize(kept);
  std::stable_sort(steps.begin(), steps.end(), [](const Workspace::RegionStep& x, const Workspace::RegionStep& y) { return x.n > y.n; });
  for (const auto& st : steps) unite(st.a, st.b, st.step);
  forEachEdge([&](size_t e) {  // row links the regions kept
    if ((links[e] & 1) && !(findRegion(parent, offset, static_cast<int>(e)) == findRegion(parent, offset, static_cast<int>(e + 1)) &&
                            offset[e + 1] - offset[e] == 1))
      links[e] &= ~1;
  });

  // Votes: each candidate for the region order it implies, weighted by its evidence (the gate's
  // cost less its own). `votes` holds (group, order, evidence) of one kind of group at a time.
  auto& votes = ws.region_votes_;
  auto& undecided = ws.region_undecided_;  // per root (then per part root): undecided edges
  auto& evidence = ws.region_order_evidence_;  // the group's orders and their evidence
  // decide(group, best order, its evidence, the runner-up's, of(order), paired margin, common
  // edges); `evidence` then lists every order of the group.
  auto tally = [&](auto&& decide) {
    std::sort(votes.begin(), votes.end(), [](const Workspace::RegionVote& x, const Workspace::RegionVote& y) {
      return x.root != y.root ? x.root < y.root : x.order != y.order ? x.order < y.order : x.edge < y.edge;
    });
    for (size_t a = 0; a < votes.size();) {
      const int g = votes[a].root;
      const size_t begin = a;
      evidence.clear();
      double best = 0, second = 0;
      int best_order = kNone;
      size_t best_at = a, second_at = a, best_end = a, second_end = a;
      while (a < votes.size() && votes[a].root == g) {
        const int o = votes[a].order;
        const size_t at = a;
        double sum = 0;
        for (; a < votes.size() && votes[a].root == g && votes[a].order == o; ++a) sum += votes[a].evidence;
        evidence.emplace_back(o, sum);
        if (sum > best) {
          second = best, second_at = best_at, second_end = best_end;
          best = sum, best_order = o, best_at = at, best_end = a;
        } else if (sum > second) {
          second = sum, second_at = at, second_end = a;
        }
      }
      // The paired margin: the best against the runner-up on the edges both explain (a win that
      // comes from edges only the best explains is an occlusion's or a border's, not evidence).
      double paired = 0;
      int common = 0;
      for (size_t p = best_at, q = second_at; second_end > second_at && p < best_end && q < second_end;) {
        if (votes[p].edge < votes[q].edge) ++p;
        else if (votes[q].edge < votes[p].edge) ++q;
        else paired += votes[p++].evidence - votes[q++].evidence, ++common;
      }
      // Of one order: its evidence, and whether its real candidates' mean residual is off the
      // frame's centre beyond the spread of curve biases (the alias of a surface whose true
      // order is hidden, occluded or missing fits with the constant offset of its vernier).
      auto of = [&](int o) {
        double sum = 0, sw = 0, swr = 0;
        for (size_t q = begin; q < a; ++q)
          if (votes[q].order == o) sum += votes[q].evidence, sw += votes[q].w, swr += votes[q].wr;
        const double bias = sw > 0 ? swr / sw - noise.bias_center : 0.0;
        const bool off = noise.bias_test && sw > 0 &&
                         std::abs(bias) > params_.curve_bias_sigmas * std::sqrt(1.0 / sw + noise.bias2);
        return std::make_pair(sum, off);
      };
      decide(g, best_order, best, second, of, paired, common);
    }
  };
  auto vote = [&](int group, int o, int edge, const Workspace::Candidate& c, double cost) {
    const float w = c.left >= 0 ? 1.0f / static_cast<float>(c.sigma2 + noise.model2) : 0.0f;
    return Workspace::RegionVote{group, o, edge, static_cast<float>(cout - cost), w, w * c.residual};
  };
  votes.clear();
  undecided.assign(N, 0);
  forEachEdge([&](size_t e) {
    if (parent[e] >= 0 && ws.label_[e] < 0) ++undecided[findRegion(parent, offset, static_cast<int>(e))];
  });
  forEachEdge([&](size_t e) {
    if (parent[e] < 0) return;
    const int root = findRegion(parent, offset, static_cast<int>(e)), off = offset[e];
    if (undecided[root] == 0) return;
    each(e, [&](const Workspace::Candidate& c, int r, double cost) { votes.push_back(vote(root, r - off, static_cast<int>(e), c, cost)); }, false);
  });
  // A region takes its best order when that beats the runner-up by the margin and agrees with
  // its decided edges; `order` is then the region's order, kNone where it is not decided.
  tally([&](int root, int best_order, double best, double second, auto&& of, double paired, int common) {
    const double need = std::max(params_.region_min_margin_edges, params_.region_margin_fraction * undecided[root]);
    if (order[root] != kNone) {
      // Decided edges fix the order; the region's evidence must not contradict them.
      const auto anchor = of(order[root]);
      if (anchor.second || (best_order != order[root] && (best - anchor.first) / cout >= need)) order[root] = kNone;
      return;
    }
    const bool paired_ok = common < params_.paired_support_fraction * undecided[root] ||
                           paired / cout >= params_.region_min_margin_edges;
    bool clear = (best - second) / cout >= need && paired_ok;
    // Where the aliases lie a fraction of a sigma from the truth (a vernier of 0.1-0.2 px against
    // edges of 0.3-0.4 px) a large region's evidence is a small share of its edges, yet each alias
    // carries its vernier as a constant mean residual, far beyond the curve-bias spread: the share
    // is waived when every order within it is off and the best is not (the absolute margin and the
    // paired test still hold). Family, 300 scenes: +33 000 points in two (seed 120: 7.4 -> 51.6 %
    // coverage, the runner-up 30 sigmas off), 4 more wrong; seeds 301-450: no change.
    if (!clear && params_.region_alias_bias_test && noise.bias_test && paired_ok &&
        (best - second) / cout >= params_.region_min_margin_edges) {
      clear = true;
      for (const auto& [o, sum] : evidence)
        if (o != best_order && (best - sum) / cout < need && !of(o).second) {
          clear = false;
          break;
        }
    }
    order[root] = clear && !of(best_order).second ? best_order : kNone;
  });

  // The undecided parts of a decided region (linked among themselves), each on its own: a part
  // whose own evidence prefers another order than the region's by the margin a curve's part
  // needs (markOutvoted) joined it across a depth edge, and is left out. Virtual candidates are
  // no evidence here: the region has decided what lies past the border.
  auto& part = ws.region_part_;
  auto& part_offset = ws.region_part_offset_;  // parts share their region's offsets: all 0
  part.assign(N, -1);
  part_offset.assign(N, 0);
  forEachEdge([&](size_t e) {
    if (parent[e] >= 0 && ws.label_[e] < 0 && order[parent[e]] != kNone) part[e] = static_cast<int>(e);
  });
  auto joinParts = [&](int a, int b) {
    a = findRegion(part, part_offset, a);
    b = findRegion(part, part_offset, b);
    if (a != b) part[std::max(a, b)] = std::min(a, b);
  };
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t e = static_cast<size_t>(v) * cap + j;
      if (part[e] < 0) continue;
      if ((links[e] & 1) && part[e + 1] >= 0) joinParts(static_cast<int>(e), static_cast<int>(e + 1));
      if (links[e] & 2) {
        const size_t f = static_cast<size_t>(v + 1) * cap + ws.curves_.down(e);
        if (part[f] >= 0) joinParts(static_cast<int>(e), static_cast<int>(f));
      }
    }
  votes.clear();
  undecided.assign(N, 0);
  forEachEdge([&](size_t e) {
    if (part[e] < 0) return;
    const int p = findRegion(part, part_offset, static_cast<int>(e));
    ++undecided[p];
    each(e, [&](const Workspace::Candidate& c, int r, double cost) {
      if (c.left >= 0) votes.push_back(vote(p, r - offset[e], static_cast<int>(e), c, cost));
    }, false);
  });
  auto& outvoted = ws.region_outvoted_;  // per part root
  outvoted.assign(N, 0);
  tally([&](int p, int, double best, double, auto&& of, double, int) {
    const auto own = of(order[parent[p]]);
    outvoted[p] = own.second ||
                  (best - own.first) / cout >= std::max(params_.min_margin_edges, params_.segment_margin_fraction * undecided[p]);
  });

  // Labels: the candidate of the region's order, inside the gate and inside the left image; then
  // each curve's own evidence checks them, as in the curve decisions.
  size_t labelled = 0;
  forEachEdge([&](size_t e) {
    if (part[e] < 0 || outvoted[part[e]]) return;  // (part[e] is its part's root now)
    const int want = order[parent[e]];
    const Workspace::Candidate* cand = ws.cands_.data() + e * kC;
    for (int c = 0; c < ws.ncand_[e]; ++c)
      if (rankOf(e, c) - offset[e] == want && cand[c].left >= 0 && residualCost(cand[c], noise.model2) < cout) {
        ws.label_[e] = static_cast<signed char>(c);
        ws.fate_[e] = kRegion;
        ++labelled;
        break;
      }
  });
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < RE.count(v); ++j) {
      const size_t head = static_cast<size_t>(v) * cap + j;
      if (ws.curves_.up(head) >= 0) continue;
      ws.curves_.curveFrom(head, ws.chain_);
      const int n = static_cast<int>(ws.chain_.size());
      for (int a = 0; a < n;) {
        const int ea = ws.chain_[a];
        if (ws.fate_[ea] != kRegion) {
          ++a;
          continue;
        }
        const int plane = ws.cands_[static_cast<size_t>(ea) * kC + ws.label_[ea]].plane;
        int b = a;
        while (b < n && ws.fate_[ws.chain_[b]] == kRegion &&
               ws.cands_[static_cast<size_t>(ws.chain_[b]) * kC + ws.label_[ws.chain_[b]]].plane == plane)
          ++b;
        markOutvoted(ws, ws.chain_.data() + a, b - a, plane, noise, true);
        // The curve-bias test on the run: a shadow or silhouette edge keeps its offset.
        double sw = 0, swr = 0;
        for (int q = a; q < b; ++q) {
          const Workspace::Candidate& c = ws.cands_[static_cast<size_t>(ws.chain_[q]) * kC + ws.label_[ws.chain_[q]]];
          const double w = 1.0 / (c.sigma2 + noise.model2);
          sw += w, swr += w * c.residual;
        }
        const bool biased = noise.bias_test && std::abs(swr / sw - noise.bias_center) >
                                                   params_.curve_bias_sigmas * std::sqrt(1.0 / sw + noise.bias2);
        // The run's first and last edge are left out as well: where a region's run ends on its
        // curve, a silhouette or a shadow boundary usually cuts the stripe (family seeds 1-120:
        // 10 % fewer wrong points for 0.5 % fewer points).
        for (int q = a; q < b; ++q) {
          const int e = ws.chain_[q];
          if (biased || ws.excl_[q - a] || q == a || q == b - 1) {
            ws.label_[e] = -1;
            ws.fate_[e] = kAmbiguous;
            --labelled;
          } else {
            ws.fate_[e] = kMatched;
          }
        }
        a = b;
      }
    }
  return labelled;
}

std::vector<StereoMoireReconstructor::CandidateInfo> StereoMoireReconstructor::candidates(const Workspace& ws, int v,
                                                                                           int j) const {
  std::vector<CandidateInfo> out;
  const StripeEdges& RE = ws.right_edges_;
  if (v < 0 || v >= RE.rows() || j < 0 || j >= RE.count(v) || ws.ncand_.empty()) return out;
  const size_t e = static_cast<size_t>(v) * RE.capacity() + j;
  const int t = RE.row(v)[j].type == EdgeType::Rising ? 1 : 0;
  const Workspace::Candidate* cand = ws.cands_.data() + e * Workspace::kMaxCandidates;
  for (int c = 0; c < ws.ncand_[e]; ++c) {
    CandidateInfo ci;
    ci.plane = planes_[t][cand[c].plane].index;
    ci.x_left = cand[c].left >= 0 ? ws.left_edges_.row(v)[cand[c].left].x : std::numeric_limits<float>::quiet_NaN();
    ci.residual_px = cand[c].residual;
    ci.tolerance_px = static_cast<float>(params_.gate_sigmas * std::sqrt(cand[c].sigma2 + ws.model2_));
    ci.assigned = ws.label_[e] == c;
    out.push_back(ci);
  }
  return out;
}

void StereoMoireReconstructor::pointsOfRow(int v, Workspace& ws) const {
  const StripeEdges& LE = ws.left_edges_;
  const StripeEdges& RE = ws.right_edges_;
  const StripeEdge* le = LE.row(v);
  const StripeEdge* re = RE.row(v);
  const int nr = RE.count(v), cap = RE.capacity();
  constexpr int kC = Workspace::kMaxCandidates;
  const size_t base = static_cast<size_t>(v) * cap;
  EdgeMatch* out = ws.row_matches_.data() + base;
  const float gainL = StripeEdges::kPositionGain * LE.noiseSigma();
  const float gainR = StripeEdges::kPositionGain * RE.noiseSigma();
  const double g = params_.gate_sigmas;
  int n = 0;
  for (int j = 0; j < nr; ++j) {
    const size_t e = base + j;
    if (ws.label_[e] < 0) continue;
    const Workspace::Candidate& cd = ws.cands_[e * kC + ws.label_[e]];
    const StripeEdge& er = re[j];
    const StripeEdge& el = le[cd.left];
    // Labels are final here and only read, so rows are tested in parallel.
    if (ws.curves_.isWeakRunEnd(RE, v, j, params_.curves, [&](int row, int i) {
          const size_t f = static_cast<size_t>(row) * cap + i;
          return ws.label_[f] >= 0 && ws.cands_[f * kC + ws.label_[f]].plane == cd.plane;
        })) {
      ws.fate_[e] = kWeakEnd;
      continue;
    }
    const PlaneCoeffs& c = planes_[er.type == EdgeType::Rising ? 1 : 0][cd.plane];
    const double xr = er.x;
    EdgeMatch& m = out[n];
    m.x_left = el.x;
    m.x_right = er.x;
    m.row = v;
    m.plane = c.index;
    m.residual_px = cd.residual;
    m.tolerance_px = static_cast<float>(g * std::sqrt(cd.sigma2 + ws.model2_));
    m.order_spacing_px = cd.spacing < 1e6f ? cd.spacing : 0.0f;
    m.intensity = el.bright;
    // Depth (triangulation.h).
    double w;
    switch (params_.depth) {
      case DepthMode::Stereo:
        w = tri_.stereoInverseDepth(el.x, er.x);
        break;
      case DepthMode::Projector:
        w = Triangulation::planeInverseDepth(c, xr, v);
        break;
      case DepthMode::Fused:
      default:
        w = tri_.fusedInverseDepth(c, el.x, xr, v, gainL / el.slope, gainR / er.slope);
        break;
    }
    // Eq. (4) alone can leave the working range (or go behind the cameras) on a noisy edge pair
    // that the plane confirmed; such a point is not reported.
    if (!(w > 0) || !std::isfinite(w) || (params_.depth == DepthMode::Stereo && (w < w_min_ || w > w_max_))) {
      ws.fate_[e] = kOutOfRange;
      continue;
    }
    m.point_mm = (params_.depth == DepthMode::Stereo ? tri_.pointOnLeftRay(el.x, v, w) : tri_.pointOnPlane(c, v, w))
                     .cast<float>();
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

}  // namespace moire_pcl
