#include "moire_pcl/fringe/stripe_edge_detector.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <array>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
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
  if (!(p.min_gradient_gl > 0) || p.gradient_sigmas < 0 || p.min_contrast_gl < 0 || p.min_modulation < 0 || p.min_modulation >= 1)
    throw ParameterError("StripeEdgeDetector: min_gradient_gl must be > 0, min_contrast_gl >= 0, min_modulation in [0, 1)");
  if (p.max_transition_px < 2 || p.plateau_offset_px < 1 || p.plateau_width_px < 1)
    throw ParameterError("StripeEdgeDetector: max_transition_px >= 2, plateau_offset_px >= 1, plateau_width_px >= 1");
  if (p.noise_sigma_gl < 0) throw ParameterError("StripeEdgeDetector: noise_sigma_gl must be >= 0");
}

namespace {

struct Run {
  int a, b;  // gradient positions: the transition spans pixels a-1 .. b+1
  int sign;  // +1 rising, -1 falling
  int peak;  // |g| maximum
};

// Mean of I[lo..hi] (inclusive).
template <typename T>
inline double plateau(const T* I, int lo, int hi) {
  double s = 0;
  for (int x = lo; x <= hi; ++x) s += I[x];
  return s / (hi - lo + 1);
}

// Robust noise estimate from second differences (Gaussian noise: var(d2) = 6 sigma^2), taken
// *down the columns* on a sample of rows: the stripes run down the image, so vertical differences
// see noise, not the pattern, even with stripes of a few pixels (where horizontal differences
// would be mostly edge). Slanted edges and silhouettes are a small fraction of the samples and
// the median ignores them. For
// 8-bit images |d2| is an integer, so the median is interpolated within its histogram bin
// (grouped median); otherwise quantisation would round the estimate by up to 25 %.
double noiseMAD8(const cv::Mat& img) {
  const int rows = std::min(img.rows - 2, 16), W = img.cols;  // 16 rows: ~10^4 samples
  std::array<int, 1021> hist{};
  long total = 0;
  for (int i = 0; i < rows; ++i) {
    const int v = 1 + static_cast<int>((i + 0.5) * (img.rows - 2) / rows);
    const std::uint8_t* A = img.ptr<std::uint8_t>(v - 1);
    const std::uint8_t* I = img.ptr<std::uint8_t>(v);
    const std::uint8_t* B = img.ptr<std::uint8_t>(v + 1);
    for (int x = 0; x < W; ++x) ++hist[std::abs(int(A[x]) - 2 * int(I[x]) + int(B[x]))];
    total += W;
  }
  if (total == 0) return 0.0;
  const double half = 0.5 * total;
  long cum = 0;
  for (int b = 0; b < 1021; ++b) {
    if (cum + hist[b] >= half) {
      // |d2| = b covers [b - 0.5, b + 0.5] (b = 0 covers [0, 0.5]).
      const double lo = b == 0 ? 0.0 : b - 0.5, width = b == 0 ? 0.5 : 1.0;
      const double med = lo + width * (half - cum) / std::max(1, hist[b]);
      return 1.4826 * med / std::sqrt(6.0);
    }
    cum += hist[b];
  }
  return 0.0;
}

double noiseMAD16(const cv::Mat& img, std::vector<float>& buf) {
  const int rows = std::min(img.rows - 2, 16), W = img.cols;
  buf.clear();
  for (int i = 0; i < rows; ++i) {
    const int v = 1 + static_cast<int>((i + 0.5) * (img.rows - 2) / rows);
    const std::uint16_t* A = img.ptr<std::uint16_t>(v - 1);
    const std::uint16_t* I = img.ptr<std::uint16_t>(v);
    const std::uint16_t* B = img.ptr<std::uint16_t>(v + 1);
    for (int x = 0; x < W; ++x) buf.push_back(std::abs(float(A[x]) - 2.0f * float(I[x]) + float(B[x])));
  }
  if (buf.empty()) return 0.0;
  std::nth_element(buf.begin(), buf.begin() + buf.size() / 2, buf.end());
  return 1.4826 * buf[buf.size() / 2] / std::sqrt(6.0);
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
  // Newton from the linear estimate, at most three steps, with the slope taken once there (a
  // blurred step's cubic is nearly straight between its samples, so the slope barely changes
  // over the steps): a multiply instead of a dependent divide per step in the detector's hottest
  // loop, 8 % of detection time. Against full Newton, over 1.1 M edges of 40 family scenes: 8
  // moved by more than 1e-4 px (noisy cubics that the range test below mostly catches), the
  // 300-scene family gained 5 points, the paper scenes did not change.
  double tc = t;
  const double dp0 = c1 + tc * (2 * c2 + 3 * tc * c3);
  if (std::abs(dp0) < 1e-9) return x0 + t;
  const double inv_dp = 1.0 / dp0;
  for (int it = 0; it < 3; ++it) {
    const double p = c0 + tc * (c1 + tc * (c2 + tc * c3)) - m;
    const double step = p * inv_dp;
    tc -= step;
    if (std::abs(step) < 1e-3) break;
  }
  // A noisy cubic can wander; then the linear estimate is the safer one.
  if (!(tc >= -0.25 && tc <= 1.25) || std::abs(tc - t) > 0.5) return x0 + t;
  return x0 + tc;
}

// Linearly interpolated crossing of `level` inside the transition [t0, t1], the one nearest to
// `near` (NaN-free: returns `near` when there is none).
template <typename T>
inline double levelCrossing(const T* I, int t0, int t1, double level, int sign, double near) {
  double best = near, bd = 1e30;
  for (int x = t0; x < t1; ++x) {
    const double a = I[x], b = I[x + 1];
    if ((sign > 0 && a <= level && b > level) || (sign < 0 && a >= level && b < level)) {
      const double c = x + (level - a) / (b - a);
      if (std::abs(c - near) < bd) {
        bd = std::abs(c - near);
        best = c;
      }
    }
  }
  return best;
}

// First x >= x0 with |I[x+1] - I[x-1]| >= t (W - 1 if none). SSE2 on x86-64 (part of its
// baseline, so no -march flags); a plain loop elsewhere.
inline int skipQuiet(const std::uint8_t* I, int x0, int W, int t) {
  int x = x0;
#if defined(__SSE2__)
  if (t >= 1 && t <= 255) {
    const __m128i th = _mm_set1_epi8(static_cast<char>(t - 1));
    for (; x + 16 < W; x += 16) {
      const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(I + x + 1));
      const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(I + x - 1));
      const __m128i d = _mm_or_si128(_mm_subs_epu8(a, b), _mm_subs_epu8(b, a));  // |a - b|
      const __m128i over = _mm_subs_epu8(d, th);                                  // > 0 where |a - b| >= t
      const int quiet = _mm_movemask_epi8(_mm_cmpeq_epi8(over, _mm_setzero_si128()));
      if (quiet != 0xFFFF) return x + __builtin_ctz(~quiet & 0xFFFF);
    }
  }
#endif
  for (; x < W - 1; ++x)
    if (std::abs(int(I[x + 1]) - int(I[x - 1])) >= t) return x;
  return x;
}

inline int skipQuiet(const std::uint16_t* I, int x0, int W, int t) {
  int x = x0;
#if defined(__SSE2__)
  if (t >= 1 && t <= 65535) {
    const __m128i th = _mm_set1_epi16(static_cast<short>(t - 1));
    for (; x + 8 < W; x += 8) {
      const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(I + x + 1));
      const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(I + x - 1));
      const __m128i d = _mm_or_si128(_mm_subs_epu16(a, b), _mm_subs_epu16(b, a));
      const __m128i over = _mm_subs_epu16(d, th);
      const int quiet = _mm_movemask_epi8(_mm_cmpeq_epi16(over, _mm_setzero_si128()));  // 2 bits per lane
      if (quiet != 0xFFFF) return x + __builtin_ctz(~quiet & 0xFFFF) / 2;
    }
  }
#endif
  for (; x < W - 1; ++x)
    if (std::abs(int(I[x + 1]) - int(I[x - 1])) >= t) return x;
  return x;
}

template <typename T>
int detectRowT(const T* I, int W, const StripeEdgeDetector::Params& p, double scale, double gmin, StripeEdge* out,
               int cap) {
  // scale: native grey levels per 8-bit grey level (1 or 257); gmin in native units.
  const double inv = 1.0 / scale;
  const int D = p.plateau_offset_px, w = p.plateau_width_px;
  auto grad = [&](int x) { return std::abs(int(I[x + 1]) - int(I[x - 1])); };
  int n = 0;

  // Finalises run r given its neighbours (a = -1 when absent). Plateau samples lie outside every
  // transition and at least D pixels from this edge's and the neighbours' gradient peaks, so
  // neither edge's blur tail leaks into the levels; when a neighbour leaves no such sample, the
  // levels (and so the edge) cannot be trusted and the edge is dropped.
  auto finalize = [&](const Run& r, const Run& prev, const Run& next) {
    if (n >= cap) return;
    const int t0 = r.a - 1, t1 = r.b + 1;  // transition pixels
    if (t1 - t0 > p.max_transition_px) return;
    // Free samples between this transition and its neighbours (a split run shares its dip).
    const int fl0 = prev.a >= 0 ? std::min(prev.b + 2, t0) : 0, fl1 = std::max(t0 - 1, fl0);
    const int fr1 = next.a >= 0 ? std::max(next.a - 2, t1) : W - 1, fr0 = std::min(t1 + 1, fr1);
    if (fl0 < 0 || fr1 >= W) return;
    // Clean plateaus: also D pixels from this edge's and the neighbours' centres.
    int l1 = std::min(fl1, r.peak - D);
    int l0 = std::max(prev.a >= 0 ? std::max(fl0, prev.peak + D) : fl0, l1 - w + 1);
    int r0 = std::max(fr0, r.peak + D);
    int r1 = std::min(next.a >= 0 ? std::min(fr1, next.peak - D) : fr1, r0 + w - 1);
    const bool left_ok = l0 <= l1, right_ok = r0 <= r1;
    // Fine stripes (periods of 8-12 px) leave no clean sample on either side; the edge is then
    // located by its gradient peak, as beside a silhouette, as long as the neighbouring edges'
    // peaks are resolved (3 px: two blurred steps closer than that merge into one gradient).
    if (!left_ok && !right_ok &&
        (prev.a < 0 || next.a < 0 || r.peak - prev.peak < 3 || next.peak - r.peak < 3))
      return;
    double left, right;
    if (left_ok) left = plateau(I, l0, l1);
    else left = I[std::max(fl0, std::min(fl1, r.peak - D))];  // squeezed: the sample farthest out
    if (right_ok) right = plateau(I, r0, r1);
    else right = I[std::min(fr1, std::max(fr0, r.peak + D))];
    const double lo = r.sign > 0 ? left : right, hi = r.sign > 0 ? right : left;
    const double contrast = (hi - lo) * inv;
    if (contrast < p.min_contrast_gl || contrast < p.min_modulation * (hi + lo) * inv) return;
    double xe = 0, slope = 0;
    bool use_peak = !(left_ok && right_ok);
    if (!use_peak) {
      // Midpoint crossing nearest to the gradient peak.
      const double m = 0.5 * (lo + hi);
      int best = -1, best_d = 1 << 30;
      for (int x = std::max(t0, l1); x < std::min(t1, r0); ++x) {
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
      xe = crossing(I, W, best, m);
      // A blurred step is antisymmetric about its midpoint; one that is not holds a second step
      // (a silhouette just beside the edge), whose level has leaked into the plateau.
      const double q1 = lo + 0.25 * (hi - lo), q3 = lo + 0.75 * (hi - lo);
      const double d_lo = std::abs(xe - levelCrossing(I, t0, t1, q1, r.sign, xe));
      const double d_hi = std::abs(levelCrossing(I, t0, t1, q3, r.sign, xe) - xe);
      if (std::abs(d_hi - d_lo) > p.max_asymmetry_px) use_peak = true;
      // The peak of the 2-pixel gradient is a steadier slope estimate than one sample pair.
      slope = std::max({1e-3, std::abs(double(I[best + 1]) - double(I[best])) * inv, grad(r.peak) * 0.5 * inv});
    }
    if (use_peak) {
      // A neighbour too close for the levels (a silhouette beside the edge): the gradient peak
      // (Gaussian fit through three samples) does not depend on them, and the neighbour's
      // gradient has died out D pixels away. Its uncertainty is taken as twice the crossing's.
      const int k = r.peak;
      if (k - 1 < 1 || k + 1 >= W - 1) return;
      const double gm = grad(k - 1), g0 = grad(k), gp = grad(k + 1);
      if (!(gm > 0 && gp > 0 && g0 >= gm && g0 >= gp)) return;
      const double lm = std::log(gm), l0g = std::log(g0), lp = std::log(gp);
      const double den = lm - 2 * l0g + lp;
      if (!(den < 0)) return;
      const double delta = 0.5 * (lm - lp) / den;
      if (!(std::abs(delta) <= 0.6)) return;
      xe = k + delta;
      slope = 0.5 * std::max(1e-3, g0 * 0.5 * inv);
    }
    StripeEdge& e = out[n++];
    e.x = static_cast<float>(xe);
    e.slope = static_cast<float>(slope);
    e.contrast = static_cast<float>(contrast);
    e.bright = static_cast<float>(hi * inv);
    e.type = r.sign > 0 ? EdgeType::Rising : EdgeType::Falling;
  };

  // Transitions: a run starts where |I(x+1) - I(x-1)| >= gmin and extends, with one sign, while
  // the gradient stays above a tenth of the run's peak and half of gmin (its blur tails, not the
  // gentle slope of shading beside it). A run whose gradient has two clear peaks is two steps (a silhouette next
  // to a stripe edge, say) and is split. Runs are finalised one behind, once the next is known.
  const Run none{-1, -1, 0, -1};
  Run prev = none, cur = none;
  auto emit = [&](const Run& r) {
    if (cur.a >= 0) finalize(cur, prev, r);
    prev = cur;
    cur = r;
  };
  // Integer samples: |g| >= gmin  <=>  |g| >= ceil(gmin).
  const int gi = static_cast<int>(std::ceil(gmin));
  int x = 1;
  while (x < W - 1) {
    x = skipQuiet(I, x, W, gi);  // most of a row is plateau: skip it 16 pixels at a time
    if (x >= W - 1) break;
    const int g = int(I[x + 1]) - int(I[x - 1]);
    if (g < gi && g > -gi) {
      ++x;
      continue;
    }
    const int sign = g > 0 ? 1 : -1;
    auto sg = [&](int q) { return sign * (int(I[q + 1]) - int(I[q - 1])); };
    int a = x, b = x, peak = x;
    while (b + 1 < W - 1 && sg(b + 1) >= gmin) {
      ++b;
      if (sg(b) > sg(peak)) peak = b;
    }
    const double tail = std::max(0.5 * gmin, 0.1 * sg(peak));
    const int floor_a = cur.a >= 0 ? cur.b + 1 : 1;
    while (a - 1 >= floor_a && sg(a - 1) >= tail) --a;
    while (b + 1 < W - 1 && sg(b + 1) >= tail) ++b;
    x = b + 1;
    // Split at clear dips between gradient peaks: a dip below 0.6 of both neighbouring peaks.
    int start = a, pk = a;
    for (int k = a; k <= b; ++k) {
      if (grad(k) > grad(pk)) pk = k;
      if (k > start && k < b && grad(k) * 5 < grad(pk) * 3) {
        int next_peak = k + 1;
        for (int q = k + 1; q <= b; ++q)
          if (grad(q) > grad(next_peak)) next_peak = q;
        int dip = k;
        for (int q = k; q < next_peak; ++q)
          if (grad(q) < grad(dip)) dip = q;
        if (grad(dip) * 5 < grad(next_peak) * 3 && grad(next_peak) >= gmin) {  // 0.6 of both
          emit(Run{start, std::max(start, dip - 1), sign, pk});
          start = dip + 1;
          pk = start;
          k = dip;
        }
      }
    }
    if (start <= b) emit(Run{start, b, sign, pk});
  }
  if (cur.a >= 0) finalize(cur, prev, none);
  return n;
}

}  // namespace

double StripeEdgeDetector::estimateNoise(const cv::Mat& image) {
  if (image.empty() || image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U))
    throw ImageError("noise estimation needs an 8- or 16-bit single-channel image");
  if (image.depth() == CV_8U) return noiseMAD8(image);
  thread_local std::vector<float> buf;  // reused: no allocation per frame once grown
  return noiseMAD16(image, buf) / 257.0;
}

double StripeEdgeDetector::gradientThreshold(double noise_sigma_gl) const {
  return std::max(params_.min_gradient_gl, params_.gradient_sigmas * M_SQRT2 * noise_sigma_gl);
}

int StripeEdgeDetector::detectRow(const cv::Mat& image, int row, StripeEdge* out, int capacity,
                                  double noise_sigma_gl) const {
  const double scale = image.depth() == CV_8U ? 1.0 : 257.0;
  const double gmin = gradientThreshold(noise_sigma_gl) * scale;
  if (image.depth() == CV_8U)
    return detectRowT(image.ptr<std::uint8_t>(row), image.cols, params_, scale, gmin, out, capacity);
  return detectRowT(image.ptr<std::uint16_t>(row), image.cols, params_, scale, gmin, out, capacity);
}

void StripeEdgeDetector::detect(const cv::Mat& image, StripeEdges& edges) const {
  if (image.empty()) throw ImageError("stripe edge detection: empty image");
  if (image.channels() != 1 || (image.depth() != CV_8U && image.depth() != CV_16U))
    throw ImageError("stripe edge detection needs an 8- or 16-bit single-channel image");
  const int H = image.rows, W = image.cols;
  edges.allocate(H, std::max(1, W / 2));
  const double sigma = params_.noise_sigma_gl > 0 ? params_.noise_sigma_gl : std::max(0.25, estimateNoise(image));
  edges.setNoiseSigma(static_cast<float>(sigma));
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v)
      edges.setCount(v, detectRow(image, v, edges.row(v), edges.capacity(), sigma));
  });
}

}  // namespace moire_pcl
