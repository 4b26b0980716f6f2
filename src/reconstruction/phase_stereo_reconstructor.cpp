#include "moire_pcl/reconstruction/phase_stereo_reconstructor.h"

#include "moire_pcl/common/exceptions.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <sstream>

namespace moire_pcl {

void PhaseStereoParams::validate() const {
  decoder.validate();
  if (!(gate_sigmas > 0) || !(model_sigma_rad >= 0))
    throw ParameterError("phase stereo: gate_sigmas must be > 0 and model_sigma_rad >= 0");
  if (!(max_phase_step_rad > 0 && max_phase_step_rad < M_PI) || !(max_phase_curvature_rad > 0))
    throw ParameterError("phase stereo: max_phase_step_rad must be in (0, pi) and max_phase_curvature_rad > 0");
  if (min_region_px < 1 || min_piece_px < 1 || max_scored_px < 1 || passes < 1)
    throw ParameterError("phase stereo: min_region_px, min_piece_px, max_scored_px and passes must be >= 1");
  if (!(margin_chi2_per_px >= 0) || !(min_margin_chi2 >= 0) || !(min_support_fraction >= 0 && min_support_fraction <= 1))
    throw ParameterError("phase stereo: the margins must be >= 0 and min_support_fraction in [0, 1]");
  if (!(order_separation_gates >= 0) || !(mixed_contrast_ratio >= 0 && mixed_contrast_ratio < 1))
    throw ParameterError("phase stereo: order_separation_gates must be >= 0 and mixed_contrast_ratio in [0, 1)");
}

namespace {
constexpr float kTwoPi = static_cast<float>(2 * M_PI);
constexpr float kPi = static_cast<float>(M_PI);
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInvTwoPi = static_cast<float>(0.5 / M_PI);
// To [-pi, pi). A multiply, not a divide, by 2 pi: the two differ only where a lies within an
// ulp of an odd multiple of pi, which the gates treat alike either way. The arguments here are
// sums of two or three wrapped phases (|a| < 3 pi), so the whole periods to take off are -1, 0
// or 1: compares instead of std::floor, which without SSE4.1 (no -march flags in the library)
// is a conversion and a fix-up; the same value for every a (NaN included).
inline float wrap(float a) {
  const float t = a * kInvTwoPi + 0.5f;
  const float k = t >= 0.0f ? (t < 1.0f ? 0.0f : t < 2.0f ? 1.0f : std::floor(t))
                            : (t >= -1.0f ? -1.0f : std::floor(t));
  return a - kTwoPi * k;
}

// Pixel states during a frame.
enum : std::uint8_t {
  kInvalid = 0,  // masked out by the decoder
  kFree = 1,     // valid, not yet in a region of this pass
  kGrowing = 2,  // in the region being grown
  kMatched = 3,
  kDone = 4,     // left out for good (small or undecided region)
  kRetry = 5,    // its region's order does not explain it: free again in the next pass
  kPiece = 6,    // explained, in the linked piece being measured (keepLinkedPieces)
  kKept = 7,     // explained, in a piece large enough (keepLinkedPieces; then kMatched)
};
}  // namespace

PhaseStereoReconstructor::PhaseStereoReconstructor(const StereoMoireRig& rig)
    : PhaseStereoReconstructor(rig, Params()) {}

PhaseStereoReconstructor::PhaseStereoReconstructor(const StereoMoireRig& rig, const Params& params)
    : StereoReconstructor(rig, params), params_(params), decoder_(params.decoder) {
  params.PhaseStereoParams::validate();
  if (!rig_.hasProjector() || rig_.projector().pattern().type != PatternType::Sinusoid)
    throw RigError("pattern_type", "the phase-shift reconstruction needs a pinhole projector with pattern_type: sinusoid");
  const ProjectorModel& p = rig_.projector();
  period_ = p.pattern().period_px;
  offset_ = p.pattern().offset_px;
  // Orders whose columns fall on the projector image (one spare on either side).
  k_min_ = static_cast<int>(std::floor((-0.5 - offset_) / period_)) - 1;
  k_max_ = static_cast<int>(std::ceil((p.width() - 0.5 - offset_) / period_)) + 1;
  w_min_ = 1.0 / params.max_depth_mm;
  w_max_ = 1.0 / params.min_depth_mm;
  dcx_ = tri_.dcx();
  fb_ = tri_.fb();
  // Rectified frame -> projector pixels: M = K_p [R_p R1^T | T_p]. On the left ray of rectified
  // pixel (x, v), X = (xh, yh, 1) / w with xh = (x - cx) / fx, yh = (v - cy) / fy.
  Eigen::Matrix<double, 3, 4> M;
  M.leftCols<3>() = p.K() * p.R() * rect_.rotation().transpose();
  M.col(3) = p.K() * p.T();
  const double fx = rect_.fx(), fy = rect_.fy(), cx = rect_.cxLeft(), cy = rect_.cy();
  ax_ = M(0, 0) / fx;
  ay_ = M(0, 1) / fy;
  a0_ = M(0, 2) - M(0, 0) * cx / fx - M(0, 1) * cy / fy;
  n0_ = M(0, 3);
  gx_ = M(2, 0) / fx;
  gy_ = M(2, 1) / fy;
  g0_ = M(2, 2) - M(2, 0) * cx / fx - M(2, 1) * cy / fy;
  m0_ = M(2, 3);
}

std::string PhaseStereoReconstructor::methodName() const {
  return "phase-shift stereo, " + std::to_string(rig_.projector().pattern().steps) + " steps (" +
         toString(params_.depth) + " depth)";
}

std::string PhaseStereoReconstructor::searchSummary() const {
  std::ostringstream s;
  s << "fringe orders " << k_min_ << ".." << k_max_ << " of " << period_ << " projector px, working range "
    << params_.min_depth_mm << "-" << params_.max_depth_mm << " mm";
  return s.str();
}

std::string PhaseStereoReconstructor::summary(const StereoReconstructor::Workspace& base) const {
  const Stats& s = dynamic_cast<const Workspace&>(base).stats();
  std::ostringstream o;
  o << "pixels: left " << s.left_edges << " / right " << s.right_edges << " usable, " << s.matched << " points; "
    << s.decided_regions << " of " << s.regions << " regions decided (" << s.piece_retried_px
    << " px of pieces decided again); left out: " << s.ambiguous << " ambiguous, "
    << s.unexplained_px << " unexplained, " << s.small_regions_px << " in small regions, " << s.occluded_px
    << " occluded, " << s.mixed_px << " mixed, " << s.seam_px << " on order seams, " << s.boundary_px << " on discontinuities; noise " << s.noise_left_gl << " / " << s.noise_right_gl << " gl";
  if (s.gamma_left != 1 || s.gamma_right != 1) o << "; gamma " << s.gamma_left << " / " << s.gamma_right;
  return o.str();
}

PhaseStereoReconstructor::LeftRay PhaseStereoReconstructor::leftRay(int x, int v, float phi) const {
  return {a0_ + ax_ * x + ay_ * v, g0_ + gx_ * x + gy_ * v, phi / (2 * M_PI), phi, x, v};
}

void PhaseStereoReconstructor::orderRange(const LeftRay& ray, int& k_lo, int& k_hi) const {
  const double alpha = ray.alpha, gamma = ray.gamma;
  // u_p along the ray is a Moebius function of w, monotonic over the working range (its pole is
  // the projector's focal plane, behind every point the projector lights).
  const double u1 = (alpha + n0_ * w_min_) / (gamma + m0_ * w_min_);
  const double u2 = (alpha + n0_ * w_max_) / (gamma + m0_ * w_max_);
  const double f = ray.cycles;
  const double t1 = (std::min(u1, u2) - offset_) / period_ - f, t2 = (std::max(u1, u2) - offset_) / period_ - f;
  k_lo = std::max(k_min_, static_cast<int>(std::ceil(t1)));
  k_hi = std::min(k_max_, static_cast<int>(std::floor(t2)));
}

double PhaseStereoReconstructor::orderSpacing(const LeftRay& ray, const Candidate& c) const {
  const double u = c.u + period_;
  const double w1 = (ray.alpha - u * ray.gamma) / (u * m0_ - n0_);
  return fb_ * std::abs(w1 - c.w);
}

inline bool PhaseStereoReconstructor::candidate(const Workspace& ws, const LeftRay& ray, float sigma2_left,
                                                int k, Candidate& c) const {
  const int x = ray.x, v = ray.v;
  const float phi = ray.phi;
  const double u = offset_ + period_ * (ray.cycles + k);
  const double w = (ray.alpha - u * ray.gamma) / (u * m0_ - n0_);
  if (!(w >= w_min_ && w <= w_max_)) return false;
  c.u = u;
  c.w = w;
  const double xr = x + dcx_ - fb_ * w;
  const WrappedPhase& R = ws.phase_[1];
  if (!(xr >= 0)) return false;
  const int x0 = static_cast<int>(xr);  // floor, xr being >= 0
  if (x0 + 1 >= R.phase.cols) return false;
  const std::uint8_t* m = R.mask.ptr<std::uint8_t>(v);
  if (!m[x0] || !m[x0 + 1]) return false;
  const float* ph = R.phase.ptr<float>(v);
  const float t = static_cast<float>(xr - x0);
  const float slope = wrap(ph[x0 + 1] - ph[x0]);
  const float* sg = ws.sigma_[1].ptr<float>(v);
  const float s0 = sg[x0], s1 = sg[x0 + 1];
  c.xr = static_cast<float>(xr);
  c.r = wrap(ph[x0] + t * slope - phi);
  c.slope = slope;
  const float model = static_cast<float>(params_.model_sigma_rad);
  c.sigma2 = sigma2_left + (1 - t) * s0 * s0 + t * s1 * s1 + model * model;
  return true;
}

void PhaseStereoReconstructor::markMixed(Workspace& ws) const {
  // A pixel that sees two surfaces (a depth edge, blurred) sums two sinusoids of different
  // phase: a sinusoid of intermediate phase, a point between the surfaces that both cameras
  // confirm alike. The sum has less contrast B / A than either part; albedo and shading scale B
  // and A together and leave it. So a pixel whose contrast falls well below that of a pixel two
  // steps away on either side is left out.
  const WrappedPhase& L = ws.phase_[0];
  const int rows = L.phase.rows, cols = L.phase.cols;
  const float beta = static_cast<float>(params_.mixed_contrast_ratio);
  // Each pixel's contrast once (each is compared with four neighbours).
  ws.contrast_.create(rows, cols, CV_32F);
  for (int y = 0; y < rows; ++y) {
    const std::uint8_t* m = L.mask.ptr<std::uint8_t>(y);
    const float* mo = L.modulation.ptr<float>(y);
    const float* av = L.average.ptr<float>(y);
    float* c = ws.contrast_.ptr<float>(y);
    for (int x = 0; x < cols; ++x) c[x] = m[x] ? mo[x] / std::max(1.0f, av[x]) : 0.0f;
  }
  auto contrast = [&](int x, int y) { return ws.contrast_.ptr<float>(y)[x]; };
  std::vector<int>& mixed = ws.queue_;
  mixed.clear();
  for (int y = 0; y < rows; ++y) {
    const std::uint8_t* st = ws.state_.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (st[x] != kFree) continue;
      float ref = 0;
      if (x >= 2) ref = std::max(ref, contrast(x - 2, y));
      if (x + 2 < cols) ref = std::max(ref, contrast(x + 2, y));
      if (y >= 2) ref = std::max(ref, contrast(x, y - 2));
      if (y + 2 < rows) ref = std::max(ref, contrast(x, y + 2));
      if (contrast(x, y) < beta * ref) mixed.push_back(y * cols + x);
    }
  }
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(0);
  for (int p : mixed) st[p] = kDone;
  ws.stats_.mixed_px = mixed.size();
}

void PhaseStereoReconstructor::computeLinks(Workspace& ws) const {
  const WrappedPhase& L = ws.phase_[0];
  const int rows = L.phase.rows, cols = L.phase.cols;
  ws.link_.create(rows, cols, CV_8U);
  ws.link_.setTo(0);
  const float step_max = static_cast<float>(params_.max_phase_step_rad);
  const float bend_min = static_cast<float>(params_.max_phase_curvature_rad);
  const float sqrt6 = std::sqrt(6.0f);
  // A link joins two pixels whose phase step is small and matches the steps beside it within
  // their noise (a second difference of three phases: sqrt(6) sigma, the larger sigma of the
  // two pixels) or the curvature allowance, whichever is larger: a smooth surface's phase is
  // locally linear.
  auto tolerance = [&](float sigma_a, float sigma_b) { return std::max(bend_min, 4.0f * sqrt6 * std::max(sigma_a, sigma_b)); };
  // Every wrapped step once (each is compared with its neighbours' as well).
  ws.dx_.create(rows, cols, CV_32F);
  ws.dy_.create(rows, cols, CV_32F);
  for (int y = 0; y < rows; ++y) {
    const float* ph = L.phase.ptr<float>(y);
    float* dx = ws.dx_.ptr<float>(y);
    for (int x = 0; x + 1 < cols; ++x) dx[x] = wrap(ph[x + 1] - ph[x]);
    if (y + 1 < rows) {
      const float* below = L.phase.ptr<float>(y + 1);
      float* dy = ws.dy_.ptr<float>(y);
      for (int x = 0; x < cols; ++x) dy[x] = wrap(below[x] - ph[x]);
    }
  }

  for (int y = 0; y < rows; ++y) {
    const float* dx = ws.dx_.ptr<float>(y);
    const float* sg = ws.sigma_[0].ptr<float>(y);
    const std::uint8_t* m = L.mask.ptr<std::uint8_t>(y);
    std::uint8_t* lk = ws.link_.ptr<std::uint8_t>(y);
    for (int x = 0; x + 1 < cols; ++x) {
      if (!m[x] || !m[x + 1]) continue;
      const float s = dx[x];
      if (!(std::abs(s) < step_max)) continue;
      const float tol = tolerance(sg[x], sg[x + 1]);
      if (x > 0 && m[x - 1] && std::abs(s - dx[x - 1]) > tol) continue;
      if (x + 2 < cols && m[x + 2] && std::abs(s - dx[x + 1]) > tol) continue;
      lk[x] |= 1;
    }
  }
  // Vertical links: the same tests down the columns (the fringes run vertically, so the phase
  // barely changes down a column of a smooth surface).
  for (int y = 0; y + 1 < rows; ++y) {
    const float* dy = ws.dy_.ptr<float>(y);
    const float* sg = ws.sigma_[0].ptr<float>(y);
    const float* sg_below = ws.sigma_[0].ptr<float>(y + 1);
    const std::uint8_t* m = L.mask.ptr<std::uint8_t>(y);
    const std::uint8_t* m_below = L.mask.ptr<std::uint8_t>(y + 1);
    const std::uint8_t* m_above = y > 0 ? L.mask.ptr<std::uint8_t>(y - 1) : nullptr;
    const std::uint8_t* m_below2 = y + 2 < rows ? L.mask.ptr<std::uint8_t>(y + 2) : nullptr;
    const float* dy_above = y > 0 ? ws.dy_.ptr<float>(y - 1) : nullptr;
    const float* dy_below = y + 2 < rows ? ws.dy_.ptr<float>(y + 1) : nullptr;
    std::uint8_t* lk = ws.link_.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (!m[x] || !m_below[x]) continue;
      const float s = dy[x];
      if (!(std::abs(s) < step_max)) continue;
      const float tol = tolerance(sg[x], sg_below[x]);
      if (m_above && m_above[x] && std::abs(s - dy_above[x]) > tol) continue;
      if (m_below2 && m_below2[x] && std::abs(s - dy_below[x]) > tol) continue;
      lk[x] |= 2;
    }
  }
}

void PhaseStereoReconstructor::growRegion(Workspace& ws, int seed) const {
  const WrappedPhase& L = ws.phase_[0];
  const int cols = L.phase.cols, rows = L.phase.rows;
  const float* ph = L.phase.ptr<float>(0);
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(0);
  const std::uint8_t* lk = ws.link_.ptr<std::uint8_t>(0);
  int* cnt = ws.count_.ptr<int>(0);
  ws.queue_.clear();
  ws.queue_.push_back(seed);
  st[seed] = kGrowing;
  cnt[seed] = 0;
  // Breadth first; a pixel's unwrapping count follows from its parent's and the wrapped step.
  for (size_t h = 0; h < ws.queue_.size(); ++h) {
    const int p = ws.queue_[h];
    const int x = p % cols, y = p / cols;
    auto visit = [&](int q, bool linked) {
      if (!linked || st[q] != kFree) return;
      // ph[p] + s - ph[q] is 0 or +-2 pi (up to rounding): the count steps where the phase wraps.
      const float d = ph[p] + wrap(ph[q] - ph[p]) - ph[q];
      cnt[q] = cnt[p] + (d > kPi ? 1 : d < -kPi ? -1 : 0);
      st[q] = kGrowing;
      ws.queue_.push_back(q);
    };
    if (x + 1 < cols) visit(p + 1, lk[p] & 1);
    if (x > 0) visit(p - 1, lk[p - 1] & 1);
    if (y + 1 < rows) visit(p + cols, lk[p] & 2);
    if (y > 0) visit(p - cols, lk[p - cols] & 2);
  }
}

int PhaseStereoReconstructor::scoreOrders(Workspace& ws, const std::vector<int>& pix, int base, int H) const {
  // Per hypothesis h (pixel order k = base + h + count): the evidence gain over "no order"
  // (truncated chi-square: a pixel whose residual is beyond the gate counts as much as one with
  // no candidate) and how many pixels it explains, over at most max_scored_px evenly spread
  // pixels of `pix`.
  const WrappedPhase& L = ws.phase_[0];
  const int cols = L.phase.cols;
  const int* cnt = ws.count_.ptr<int>(0);
  const float* ph = L.phase.ptr<float>(0);
  const float* sigma = ws.sigma_[0].ptr<float>(0);
  const int m = static_cast<int>(pix.size());
  ws.scores_.assign(H, 0.0f);
  ws.support_.assign(H, 0);
  const int stride = std::max(1, (m + params_.max_scored_px - 1) / params_.max_scored_px);
  const float g2 = static_cast<float>(params_.gate_sigmas * params_.gate_sigmas);
  int scored = 0;
  Candidate c;
  for (int i = 0; i < m; i += stride) {
    const int p = pix[i], x = p % cols, v = p / cols;
    const float sl = sigma[p];
    const LeftRay ray = leftRay(x, v, ph[p]);
    int k_lo, k_hi;
    orderRange(ray, k_lo, k_hi);
    ++scored;
    for (int k = k_lo; k <= k_hi; ++k) {
      if (!candidate(ws, ray, sl * sl, k, c)) continue;
      const float chi2 = c.r * c.r / c.sigma2;
      if (chi2 >= g2) continue;
      const int h = k - cnt[p] - base;
      if (h < 0 || h >= H) continue;
      ws.scores_[h] += g2 - chi2;
      ++ws.support_[h];
    }
  }
  return scored;
}

bool PhaseStereoReconstructor::decideRegion(Workspace& ws) const {
  const WrappedPhase& L = ws.phase_[0];
  const int cols = L.phase.cols;
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(0);
  const int* cnt = ws.count_.ptr<int>(0);
  const float* ph = L.phase.ptr<float>(0);
  const float* sigma = ws.sigma_[0].ptr<float>(0);
  const std::vector<int>& pix = ws.queue_;
  const int m = static_cast<int>(pix.size());
  Stats& stats = ws.stats_;
  auto finish = [&](std::uint8_t s) {
    for (int p : pix) st[p] = s;
  };
  if (m < params_.min_region_px) {
    stats.small_regions_px += m;
    finish(kDone);
    return false;
  }
  ++stats.regions;
  const int id = static_cast<int>(ws.regions_.size());
  ws.regions_.emplace_back();
  Region& info = ws.regions_.back();
  info.pixels = m;
  info.pass = ws.pass_;
  int* region = ws.region_.ptr<int>(0);
  for (int p : pix) region[p] = id;
  int n_lo = 0, n_hi = 0;
  for (int p : pix) {
    n_lo = std::min(n_lo, cnt[p]);
    n_hi = std::max(n_hi, cnt[p]);
  }
  // Hypothesis h: base order k0 = base + h, pixel order k = k0 + count.
  const int base = k_min_ - n_hi;
  const int H = (k_max_ - k_min_) + (n_hi - n_lo) + 1;
  const int scored = scoreOrders(ws, pix, base, H);
  const float g2 = static_cast<float>(params_.gate_sigmas * params_.gate_sigmas);
  const float gate = static_cast<float>(params_.gate_sigmas);
  Candidate c;
  int best = -1, second = -1;
  for (int h = 0; h < H; ++h) {
    if (best < 0 || ws.scores_[h] > ws.scores_[best]) {
      second = best;
      best = h;
    } else if (second < 0 || ws.scores_[h] > ws.scores_[second]) {
      second = h;
    }
  }
  const float s1 = best >= 0 ? ws.scores_[best] : 0.0f, s2 = second >= 0 ? ws.scores_[second] : 0.0f;
  info.scored = scored;
  info.gain = s1;
  info.runner_up_gain = s2;
  info.support = best >= 0 ? ws.support_[best] : 0;
  info.order = base + std::max(best, 0);
  if (best < 0 || !(ws.support_[best] >= params_.min_support_fraction * scored) || s1 <= 0) {
    stats.unexplained_px += m;
    finish(kDone);
    return false;
  }
  // The margin, in chi-square: the runner-up's residuals must be larger by this much per scored
  // pixel on average (an alias order that fits as well wherever both are seen is ambiguous).
  if (!(s1 - s2 >= params_.min_margin_chi2 && s1 - s2 >= params_.margin_chi2_per_px * scored)) {
    stats.ambiguous += m;
    finish(kDone);
    return false;
  }
  ++stats.decided_regions;
  info.decided = true;
  const int k0 = base + best;
  float* xr = ws.xr_.ptr<float>(0);
  float* w = ws.w_.ptr<float>(0);
  float* res = ws.res_.ptr<float>(0);
  int* order = ws.order_.ptr<int>(0);
  float* slope = ws.slope_.ptr<float>(0);
  float* sr2 = ws.sr2_.ptr<float>(0);
  const float model2 = static_cast<float>(params_.model_sigma_rad * params_.model_sigma_rad);
  for (int p : pix) {
    const int x = p % cols, v = p / cols, k = k0 + cnt[p];
    const float sl = sigma[p];
    // The pixel's own check must be able to tell its order from the next: the right phase
    // moves by slope x (right-image distance between the orders' predictions), which must
    // clear the gate. Where the phase barely changes along the row (fringes seen edge-on,
    // aliased fringes at a terminator) any order looks right, and the region's word alone is
    // not enough.
    const LeftRay ray = leftRay(x, v, ph[p]);
    if (k >= k_min_ && k <= k_max_ && candidate(ws, ray, sl * sl, k, c) && c.r * c.r <= g2 * c.sigma2 &&
        std::abs(c.slope) * orderSpacing(ray, c) >= params_.order_separation_gates * gate * std::sqrt(c.sigma2)) {
      xr[p] = c.xr;
      w[p] = static_cast<float>(c.w);
      order[p] = k;
      res[p] = c.r;
      slope[p] = c.slope;
      sr2[p] = c.sigma2 - sl * sl - model2;
      st[p] = kMatched;
    } else {
      st[p] = kRetry;
    }
  }
  keepLinkedPieces(ws, base, H, best);
  return true;
}

void PhaseStereoReconstructor::keepLinkedPieces(Workspace& ws, int base, int H, int best) const {
  // The explained pixels of the region, split into pieces along the phase links; a piece below
  // min_piece_px is an order fitting by chance and is decided again.
  const int cols = ws.state_.cols, rows = ws.state_.rows;
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(0);
  const std::uint8_t* lk = ws.link_.ptr<std::uint8_t>(0);
  const int* region = ws.region_.ptr<int>(0);
  const int id = static_cast<int>(ws.regions_.size()) - 1;  // the region just decided
  std::vector<int>& piece = ws.piece_;
  for (int seed : ws.queue_) {
    if (st[seed] != kMatched) continue;
    piece.clear();
    piece.push_back(seed);
    st[seed] = kPiece;
    for (size_t h = 0; h < piece.size(); ++h) {
      const int p = piece[h], x = p % cols, y = p / cols;
      auto visit = [&](int q, bool linked) {
        if (linked && st[q] == kMatched && region[q] == id) st[q] = kPiece, piece.push_back(q);
      };
      if (x + 1 < cols) visit(p + 1, lk[p] & 1);
      if (x > 0) visit(p - 1, lk[p - 1] & 1);
      if (y + 1 < rows) visit(p + cols, lk[p] & 2);
      if (y > 0) visit(p - cols, lk[p - cols] & 2);
    }
    bool keep = static_cast<int>(piece.size()) >= params_.min_piece_px;
    if (keep && params_.piece_margin) {
      // The piece on its own must still prefer the region's order by the margin: a region
      // joined across a depth edge carries its order onto the other surface, where an alias
      // order can fit too; that surface's own order then fits it as well or better.
      const int scored = scoreOrders(ws, piece, base, H);
      float alt = 0;
      for (int h = 0; h < H; ++h)
        if (h != best) alt = std::max(alt, ws.scores_[h]);
      const float margin = ws.scores_[best] - alt;
      keep = margin >= params_.min_margin_chi2 && margin >= params_.margin_chi2_per_px * scored;
      if (!keep) ws.stats_.piece_retried_px += piece.size();
    }
    const std::uint8_t to = keep ? kKept : kRetry;
    for (int p : piece) st[p] = to;
  }
  for (int p : ws.queue_)
    if (st[p] == kKept) st[p] = kMatched;
}

void PhaseStereoReconstructor::occlusionOfRow(Workspace& ws, int v) const {
  const int cols = ws.state_.cols;
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(v);
  const float* xr = ws.xr_.ptr<float>(v);
  const float* w = ws.w_.ptr<float>(v);
  const int* region = ws.region_.ptr<int>(v);
  auto pass = [&](int x) { return ws.regions_[region[x]].pass; };
  // Visible points keep their order along the row in both images (C2): x_R rises with x_L. Where
  // two matches cross, one is wrong. Right to left: a pixel mapping at or right of the right
  // position of a nearer pixel further right is behind it for the right camera (C3, occlusion);
  // either way a pixel from a later pass (its region's pixels were what an earlier, larger
  // decision could not explain, occluded parts among them) yields to an earlier one.
  float min_xr = std::numeric_limits<float>::infinity(), w_at_min = 0;
  int holder = -1;
  for (int x = cols - 1; x >= 0; --x) {
    if (st[x] != kMatched) continue;
    if (holder >= 0 && xr[x] >= min_xr && (pass(x) > pass(holder) || (pass(x) == pass(holder) && w[x] < w_at_min))) {
      st[x] = kDone;
      ++ws.stats_.occluded_px;
      continue;
    }
    if (xr[x] < min_xr) {
      min_xr = xr[x];
      w_at_min = w[x];
      holder = x;
    }
  }
  // Left to right, for later-pass pixels crossing an earlier pass from the other side.
  float max_xr = -std::numeric_limits<float>::infinity();
  holder = -1;
  for (int x = 0; x < cols; ++x) {
    if (st[x] != kMatched) continue;
    if (holder >= 0 && xr[x] <= max_xr && pass(x) > pass(holder)) {
      st[x] = kDone;
      ++ws.stats_.occluded_px;
      continue;
    }
    if (xr[x] > max_xr) {
      max_xr = xr[x];
      holder = x;
    }
  }
}

void PhaseStereoReconstructor::dropOrderSeams(Workspace& ws) const {
  // Two linked neighbours (their phase continues smoothly) whose fringe orders differ by a whole
  // period: the seam where a region reached across a depth edge whose phase step happened to be
  // a multiple of 2 pi. Pixels away from the seam were checked against the right image; the
  // seam's own pixels mix both surfaces, so both cameras confirm either order alike.
  const int rows = ws.state_.rows, cols = ws.state_.cols;
  const std::uint8_t* lk = ws.link_.ptr<std::uint8_t>(0);
  const float* ph = ws.phase_[0].phase.ptr<float>(0);
  const int* order = ws.order_.ptr<int>(0);
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(0);
  std::vector<int>& drop = ws.queue_;
  drop.clear();
  auto seam = [&](int p, int q) {
    // Orders in periods: k + phi / 2 pi; linked neighbours are well under half a period apart.
    const float a = order[p] + ph[p] / kTwoPi, b = order[q] + ph[q] / kTwoPi;
    if (std::abs(a - b) > 0.5f) {
      drop.push_back(p);
      drop.push_back(q);
    }
  };
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      const int p = y * cols + x;
      if (st[p] != kMatched) continue;
      if (x + 1 < cols && (lk[p] & 1) && st[p + 1] == kMatched) seam(p, p + 1);
      if (y + 1 < rows && (lk[p] & 2) && st[p + cols] == kMatched) seam(p, p + cols);
    }
  for (int p : drop) {
    ws.stats_.seam_px += st[p] == kMatched;
    st[p] = kDone;
  }
}

void PhaseStereoReconstructor::dropBoundary(Workspace& ws) const {
  // A pixel on a depth edge mixes two surfaces, and both cameras see nearly the same mixture
  // (the short baseline), so the phase check cannot catch the wrong depth it gives. Such a pixel
  // is one whose smooth-phase link to a neighbour the camera sees well is broken.
  const int rows = ws.state_.rows, cols = ws.state_.cols;
  const std::uint8_t* lk = ws.link_.ptr<std::uint8_t>(0);
  const std::uint8_t* m = ws.phase_[0].mask.ptr<std::uint8_t>(0);
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(0);
  std::vector<int>& drop = ws.queue_;
  drop.clear();
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      const int p = y * cols + x;
      if (st[p] != kMatched) continue;
      const bool broken = (x + 1 < cols && m[p + 1] && !(lk[p] & 1)) || (x > 0 && m[p - 1] && !(lk[p - 1] & 1)) ||
                          (y + 1 < rows && m[p + cols] && !(lk[p] & 2)) || (y > 0 && m[p - cols] && !(lk[p - cols] & 2));
      if (broken) drop.push_back(p);
    }
  for (int p : drop) st[p] = kDone;
  ws.stats_.boundary_px += drop.size();
}

void PhaseStereoReconstructor::emitMatches(Workspace& ws) const {
  const WrappedPhase& L = ws.phase_[0];
  const int rows = L.phase.rows, cols = L.phase.cols;
  const double model2 = params_.model_sigma_rad * params_.model_sigma_rad;
  ws.matches_.clear();
  for (int v = 0; v < rows; ++v) {
    const std::uint8_t* st = ws.state_.ptr<std::uint8_t>(v);
    const float* xr = ws.xr_.ptr<float>(v);
    const float* w = ws.w_.ptr<float>(v);
    const float* res = ws.res_.ptr<float>(v);
    const float* slope = ws.slope_.ptr<float>(v);
    const float* sr2 = ws.sr2_.ptr<float>(v);
    const float* sg = ws.sigma_[0].ptr<float>(v);
    const float* av = L.average.ptr<float>(v);
    for (int x = 0; x < cols; ++x) {
      if (st[x] != kMatched) continue;
      const double alpha = a0_ + ax_ * x + ay_ * v, gamma = g0_ + gx_ * x + gy_ * v;
      const double w0 = w[x];
      const double u = (alpha + n0_ * w0) / (gamma + m0_ * w0);
      // dw/du on the left ray, dwdu = num / q^2, and the phase a point on it has, per unit of w
      // (a = 2 pi / (P dwdu)); the right phase at the point's prediction, per unit of w
      // (b: x_R = x + dcx - f B w). Arranged so that a and the fused depth take one divide, not five.
      const double q = u * m0_ - n0_, num = gamma * n0_ - alpha * m0_;
      const double inv_num = 1.0 / num;
      const double dwdu = num / (q * q);
      const double a = 2 * M_PI / period_ * (q * q) * inv_num, b = -slope[x] * fb_;
      const double sl2 = static_cast<double>(sg[x]) * sg[x], sR2 = sr2[x] + model2;
      const float shift = res[x] / slope[x];  // to the right position where the phases agree
      const double xr_match = xr[x] - shift;
      double wz = w0;
      if (params_.depth == DepthMode::Stereo) {
        wz = tri_.disparityInverseDepth(x - xr_match);
      } else if (params_.depth == DepthMode::Fused) {
        // Both cameras measure the phase of the one surface point: the left at its pixel, the
        // right where the point shows. The w on the left ray that best explains both (linear
        // about w0, where the right phase differs from the left's by r): least squares of
        // a dw against the left and (a - b) dw - r against the right.
        const double c = a - b;
        wz = w0 + res[x] * c * sl2 / (a * a * sR2 + c * c * sl2);
      }
      if (!(wz > 0)) continue;
      EdgeMatch e;
      e.x_left = static_cast<float>(x);
      e.x_right = static_cast<float>(xr_match);
      e.row = v;
      e.plane = -1;
      e.residual_px = shift;
      e.tolerance_px = static_cast<float>(params_.gate_sigmas * std::sqrt(sl2 + sR2) / std::abs(slope[x]));
      e.order_spacing_px = static_cast<float>(fb_ * std::abs(dwdu) * period_);
      e.intensity = av[x];
      e.point_mm = tri_.pointOnLeftRay(x, v, wz).cast<float>();
      ws.matches_.push_back(e);
    }
  }
}

void PhaseStereoReconstructor::computeFrame(const StereoFrame& frame, StereoReconstructor::Workspace& base) const {
  Workspace& ws = own<Workspace>(base, "phase-shift reconstruction");
  const int n = rig_.projector().pattern().steps;
  if (static_cast<int>(frame.left.size()) != n || static_cast<int>(frame.right.size()) != n)
    throw ImageError("the phase-shift reconstruction needs " + std::to_string(n) + " images per camera (pattern_steps); " +
                     "the frame has " + std::to_string(frame.left.size()) + " left and " +
                     std::to_string(frame.right.size()) + " right");
  for (int k = 0; k < n; ++k) rect_.checkPair(frame.left[k], frame.right[k]);
  for (int c = 0; c < 2; ++c) ws.rect_[c].resize(n);
  for (int k = 0; k < n; ++k) {
    rect_.rectifyLeft(frame.left[k], ws.rect_[0][k]);
    rect_.rectifyRight(frame.right[k], ws.rect_[1][k]);
  }
  ws.left_ = ws.rect_[0][0];
  ws.right_ = ws.rect_[1][0];
  decoder_.decode(ws.rect_[0], ws.phase_[0]);
  decoder_.decode(ws.rect_[1], ws.phase_[1]);
  // Each pixel's phase noise once: candidates, links and depths all weigh by it.
  for (int c = 0; c < 2; ++c) {
    const WrappedPhase& P = ws.phase_[c];
    ws.sigma_[c].create(P.modulation.size(), CV_32F);
    for (int y = 0; y < P.modulation.rows; ++y) {
      const float* mo = P.modulation.ptr<float>(y);
      float* sg = ws.sigma_[c].ptr<float>(y);
      for (int x = 0; x < P.modulation.cols; ++x) sg[x] = P.phaseSigma(mo[x]);
    }
  }
  Stats& stats = ws.stats_;
  stats = Stats();
  stats.left_edges = ws.phase_[0].valid;
  stats.right_edges = ws.phase_[1].valid;
  stats.noise_left_gl = ws.phase_[0].noise_sigma_gl;
  stats.noise_right_gl = ws.phase_[1].noise_sigma_gl;
  stats.gamma_left = ws.phase_[0].gamma;
  stats.gamma_right = ws.phase_[1].gamma;

  const cv::Mat& mask = ws.phase_[0].mask;
  const int rows = mask.rows, cols = mask.cols;
  ws.state_.create(rows, cols, CV_8U);
  ws.count_.create(rows, cols, CV_32S);
  ws.xr_.create(rows, cols, CV_32F);
  ws.w_.create(rows, cols, CV_32F);
  ws.res_.create(rows, cols, CV_32F);
  ws.order_.create(rows, cols, CV_32S);
  ws.slope_.create(rows, cols, CV_32F);
  ws.sr2_.create(rows, cols, CV_32F);
  for (int y = 0; y < rows; ++y) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    std::uint8_t* st = ws.state_.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x) st[x] = m[x] ? kFree : kInvalid;
  }
  ws.xr_.setTo(kNaN);
  ws.region_.create(rows, cols, CV_32S);
  ws.region_.setTo(-1);
  ws.regions_.clear();
  if (params_.mixed_contrast_ratio > 0) markMixed(ws);
  computeLinks(ws);
  std::uint8_t* st = ws.state_.ptr<std::uint8_t>(0);
  const int total = rows * cols;
  for (int pass = 0; pass < params_.passes; ++pass) {
    size_t retry = 0;
    ws.pass_ = pass;
    for (int p = 0; p < total; ++p) {
      if (st[p] != kFree) continue;
      growRegion(ws, p);
      decideRegion(ws);
    }
    for (int p = 0; p < total; ++p)
      if (st[p] == kRetry) {
        st[p] = pass + 1 < params_.passes ? kFree : kDone;
        ++retry;
      }
    if (pass + 1 == params_.passes) stats.unexplained_px += retry;
    if (retry == 0) break;
  }
  if (params_.enforce_ordering)
    for (int v = 0; v < rows; ++v) occlusionOfRow(ws, v);
  dropOrderSeams(ws);
  if (params_.drop_boundary_px) dropBoundary(ws);
  emitMatches(ws);
  stats.matched = ws.matches_.size();
}

}  // namespace moire_pcl
