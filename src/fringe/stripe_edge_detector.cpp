#include "moire_pcl/fringe/stripe_edge_detector.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace moire_pcl {

void StripeEdges::allocate(int rows, int capacity) {
  if (rows == rows_ && capacity == cap_) return;
  rows_ = rows;
  cap_ = capacity;
  edges_.assign(static_cast<size_t>(rows) * capacity, StripeEdge{});
  counts_.assign(rows, 0);
}

size_t StripeEdges::total() const {
  size_t n = 0;
  for (int c : counts_) n += c;
  return n;
}

StripeEdgeDetector::StripeEdgeDetector(const Params& p) : params_(p) {
  if (!(p.min_gradient_gl > 0) || p.min_contrast_gl < 0 || p.min_modulation < 0 || p.min_modulation >= 1)
    throw ParameterError("StripeEdgeDetector: min_gradient_gl must be > 0, min_contrast_gl >= 0, min_modulation in [0, 1)");
  if (p.max_transition_px < 2 || p.plateau_gap_px < 0 || p.plateau_width_px < 1 || p.merge_gap_px < 0)
    throw ParameterError("StripeEdgeDetector: max_transition_px >= 2, plateau_gap_px >= 0, plateau_width_px >= 1");
  if (p.noise_sigma_gl < 0) throw ParameterError("StripeEdgeDetector: noise_sigma_gl must be >= 0");
}

namespace {

struct Run {
  int a, b;  // gradient positions: the transition spans pixels a-1 .. b+1
  int sign;  // +1 rising, -1 falling
  int peak;  // |g| maximum
};

// Mean of I[lo..hi] (inclusive), accumulating the squared deviations for the noise estimate.
template <typename T>
inline double plateau(const T* I, int lo, int hi, double& ss, int& dof) {
  double s = 0;
  for (int x = lo; x <= hi; ++x) s += I[x];
  const int n = hi - lo + 1;
  const double m = s / n;
  if (n > 1) {
    for (int x = lo; x <= hi; ++x) ss += (I[x] - m) * (I[x] - m);
    dof += n - 1;
  }
  return m;
}

// Sub-pixel crossing of level m between samples x0 and x0+1: linear estimate refined with the
// cubic (Lagrange) through x0-1 .. x0+2, which removes most of the linear interpolator's
// "pixel locking" bias on blurred steps.
template <typename T>
inline double crossing(const T* I, int W, int x0, double m) {
  const double y0 = I[x0], y1 = I[x0 + 1];
  double t = (m - y0) / (y1 - y0);
  if (x0 < 1 || x0 + 2 >= W) return x0 + t;
  const double ym = I[x0 - 1], y2 = I[x0 + 2];
  // p(t) = c0 + c1 t + c2 t^2 + c3 t^3 through (-1, ym), (0, y0), (1, y1), (2, y2).
  const double c0 = y0;
  const double c1 = -ym / 3.0 - y0 / 2.0 + y1 - y2 / 6.0;
  const double c2 = ym / 2.0 - y0 + y1 / 2.0;
  const double c3 = -ym / 6.0 + y0 / 2.0 - y1 / 2.0 + y2 / 6.0;
  double tc = t;
  for (int it = 0; it < 3; ++it) {
    const double p = c0 + tc * (c1 + tc * (c2 + tc * c3)) - m;
    const double dp = c1 + tc * (2 * c2 + 3 * tc * c3);
    if (std::abs(dp) < 1e-9) return x0 + t;
    tc -= p / dp;
  }
  // A noisy cubic can wander; then the linear estimate is the safer one.
  if (!(tc >= -0.25 && tc <= 1.25) || std::abs(tc - t) > 0.5) return x0 + t;
  return x0 + tc;
}

template <typename T>
int detectRowT(const T* I, int W, const StripeEdgeDetector::Params& p, double scale, StripeEdge* out, int cap,
               double& ss, int& dof) {
  // scale: native grey levels per 8-bit grey level (1 or 257).
  const int gmin = static_cast<int>(std::ceil(p.min_gradient_gl * scale));
  const double inv = 1.0 / scale;
  int n = 0;

  // Finalises run r, with the previous transition ending at pixel prev_end and the next one
  // starting at pixel next_begin (both exclusive bounds for the plateaus).
  auto finalize = [&](const Run& r, int prev_end, int next_begin) {
    if (n >= cap) return;
    const int t0 = r.a - 1, t1 = r.b + 1;  // transition pixels
    if (t1 - t0 > p.max_transition_px) return;
    const int gap = p.plateau_gap_px, w = p.plateau_width_px;
    // Left plateau [l0, l1], right plateau [r0, r1], kept clear of the neighbouring transitions.
    int l1 = std::min(t0 - gap, t0), l0 = l1 - w + 1;
    l0 = std::max(l0, prev_end + 1);
    if (l1 < l0) l1 = l0 = (prev_end + 1 + t0) / 2;  // narrow stripe: use its middle sample
    int r0 = std::max(t1 + gap, t1), r1 = r0 + w - 1;
    r1 = std::min(r1, next_begin - 1);
    if (r1 < r0) r0 = r1 = (t1 + next_begin - 1) / 2;
    if (l0 < 0 || r1 >= W || l0 > t0 || r0 < t1) return;
    const double left = plateau(I, l0, l1, ss, dof), right = plateau(I, r0, r1, ss, dof);
    const double lo = r.sign > 0 ? left : right, hi = r.sign > 0 ? right : left;
    const double contrast = (hi - lo) * inv;
    if (contrast < p.min_contrast_gl || contrast < p.min_modulation * (hi + lo) * inv) return;
    const double m = 0.5 * (lo + hi);
    // The crossing nearest to the gradient peak.
    int best = -1, best_d = 1 << 30;
    for (int x = t0; x < t1; ++x) {
      const bool cross = r.sign > 0 ? (I[x] <= m && I[x + 1] > m) : (I[x] >= m && I[x + 1] < m);
      if (cross) {
        const int d = std::abs(2 * x + 1 - 2 * r.peak);
        if (d < best_d) {
          best_d = d;
          best = x;
        }
      }
    }
    if (best < 0) return;
    StripeEdge& e = out[n++];
    e.x = static_cast<float>(crossing(I, W, best, m));
    e.slope = static_cast<float>(std::max(1e-3, std::abs(double(I[best + 1]) - double(I[best])) * inv));
    // The peak of the 2-pixel gradient is a steadier slope estimate than one sample pair.
    const double gpk = std::abs(double(I[r.peak + 1]) - double(I[r.peak - 1])) * 0.5 * inv;
    e.slope = static_cast<float>(std::max(double(e.slope), gpk));
    e.contrast = static_cast<float>(contrast);
    e.bright = static_cast<float>(hi * inv);
    e.type = r.sign > 0 ? EdgeType::Rising : EdgeType::Falling;
  };

  // Stream the runs with a one-run look-ahead (the plateaus of run k end where run k+1 begins).
  bool have_cur = false;
  Run cur{0, 0, 0, 0};
  int prev_end = -1;  // last transition pixel of the run before `cur`
  int x = 1;
  while (x < W - 1) {
    const int g = int(I[x + 1]) - int(I[x - 1]);
    if (g < gmin && g > -gmin) {
      ++x;
      continue;
    }
    Run r{x, x, g > 0 ? 1 : -1, x};
    int gpk = std::abs(g);
    ++x;
    while (x < W - 1) {
      const int h = int(I[x + 1]) - int(I[x - 1]);
      if ((r.sign > 0 ? h : -h) < gmin) break;
      if (std::abs(h) > gpk) {
        gpk = std::abs(h);
        r.peak = x;
      }
      r.b = x++;
    }
    if (have_cur && r.sign == cur.sign && r.a - cur.b <= p.merge_gap_px + 1) {
      // Same transition broken up by noise in its tail.
      const int gc = std::abs(int(I[cur.peak + 1]) - int(I[cur.peak - 1]));
      if (gpk > gc) cur.peak = r.peak;
      cur.b = r.b;
      continue;
    }
    if (have_cur) {
      finalize(cur, prev_end, r.a - 1);
      prev_end = cur.b + 1;
    }
    cur = r;
    have_cur = true;
  }
  if (have_cur) finalize(cur, prev_end, W);
  return n;
}

}  // namespace

int StripeEdgeDetector::detectRow(const cv::Mat& image, int row, StripeEdge* out, int capacity, double* ss,
                                  int* dof) const {
  double s = 0;
  int d = 0;
  int n = 0;
  if (image.depth() == CV_8U)
    n = detectRowT(image.ptr<std::uint8_t>(row), image.cols, params_, 1.0, out, capacity, s, d);
  else
    n = detectRowT(image.ptr<std::uint16_t>(row), image.cols, params_, 257.0, out, capacity, s, d);
  if (ss) *ss += s;
  if (dof) *dof += d;
  return n;
}

void StripeEdgeDetector::detect(const cv::Mat& image, StripeEdges& edges) const {
  if (image.empty()) throw ImageError("stripe edge detection: empty image");
  if (image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U))
    throw ImageError("stripe edge detection needs an 8- or 16-bit single-channel image");
  const int H = image.rows, W = image.cols;
  edges.allocate(H, std::max(1, W / 2));
  // Per-row noise statistics; combined after the parallel loop (median of row estimates is
  // robust to the few rows whose plateaus hold texture).
  thread_local std::vector<double> row_sigma_storage;  // reused: no allocation per frame
  std::vector<double>& row_sigma = row_sigma_storage;   // this thread's, shared with the workers
  row_sigma.assign(H, -1.0);
  const double scale = image.depth() == CV_8U ? 1.0 : 257.0;
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      double ss = 0;
      int dof = 0;
      const int n = detectRow(image, v, edges.row(v), edges.capacity(), &ss, &dof);
      edges.setCount(v, n);
      if (dof >= 4) row_sigma[v] = std::sqrt(ss / dof) / scale;
    }
  });
  if (params_.noise_sigma_gl > 0) {
    edges.setNoiseSigma(static_cast<float>(params_.noise_sigma_gl));
    return;
  }
  auto end = std::remove_if(row_sigma.begin(), row_sigma.end(), [](double s) { return s < 0; });
  const size_t k = static_cast<size_t>(end - row_sigma.begin());
  float sigma = 1.0f;  // no plateaus at all: a conservative grey level
  if (k > 0) {
    std::nth_element(row_sigma.begin(), row_sigma.begin() + k / 2, end);
    sigma = static_cast<float>(std::max(0.25, row_sigma[k / 2]));
  }
  edges.setNoiseSigma(sigma);
}

}  // namespace moire_pcl
