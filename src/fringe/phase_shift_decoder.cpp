#include "moire_pcl/fringe/phase_shift_decoder.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

namespace moire_pcl {

void PhaseShiftDecoder::Params::validate() const {
  if (!(min_modulation_sigmas >= 0) || !(min_modulation_gl >= 0))
    throw ParameterError("phase decoder: the modulation thresholds must be non-negative");
  if (!(saturation_gl > 0)) throw ParameterError("phase decoder: saturation_gl must be > 0");
  if (!(noise_sigma_gl >= 0) || !(default_noise_sigma_gl > 0))
    throw ParameterError("phase decoder: noise_sigma_gl must be >= 0 and default_noise_sigma_gl > 0");
  if (!(gamma == 0 || (gamma >= 0.2 && gamma <= 5)))
    throw ParameterError("phase decoder: gamma must be 0 (measure it) or in [0.2, 5], got " + std::to_string(gamma));
}

PhaseShiftDecoder::PhaseShiftDecoder(const Params& params) : params_(params) { params_.validate(); }

namespace {
constexpr int kMaxImages = 64;  // rig_limits::kMaxSteps

// atan2 to ~1e-5 rad (a minimax polynomial on [0, 1], then the octant), branch-light so the
// row loop vectorizes; the phase noise of a good pixel is ~1e-2 rad, libm's atan2f is a third of
// the decode's time.
inline float fastAtan2(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const float mx = std::max(ax, ay), mn = std::min(ax, ay);
  const float a = mn / std::max(mx, 1e-30f);
  const float s = a * a;
  float r = ((((-0.0117212f * s + 0.05265332f) * s - 0.11643287f) * s + 0.19354346f) * s - 0.33262347f) * s + 0.99997726f;
  r *= a;
  r = ay > ax ? 1.57079637f - r : r;
  r = x < 0 ? 3.14159274f - r : r;
  return y < 0 ? -r : r;
}
// One row: the sums over the steps, image by image (contiguous, vectorizable), accumulated in
// the output rows themselves (phase holds S, mod C, avg the sum, res2 the sum of squares), then
// turned into phase, modulation, average and residual in place. With `harmonic` (N >= 4) it
// also projects the row on the second harmonic at the measured phase: harmonic = sum_k I_k
// cos(2 (phi - delta_k)) and cos2 = cos(2 phi), what the gamma measurement needs.
template <typename T, bool kHarmonic>
void sumsOfRow(const T* const* in, int n, int cols, const float* cs, const float* sn, const float* cs2,
               const float* sn2, float scale, float sat, float* __restrict phase, float* __restrict mod,
               float* __restrict avg, float* __restrict res2, std::uint8_t* __restrict saturated,
               float* __restrict harmonic, float* __restrict cos2) {
  for (int x = 0; x < cols; ++x) phase[x] = mod[x] = avg[x] = res2[x] = 0.0f, saturated[x] = 0;
  if (kHarmonic)
    for (int x = 0; x < cols; ++x) harmonic[x] = cos2[x] = 0.0f;
  for (int k = 0; k < n; ++k) {
    const T* __restrict p = in[k];
    const float c = cs[k], s = sn[k], c2 = kHarmonic ? cs2[k] : 0.0f, s2 = kHarmonic ? sn2[k] : 0.0f;
    for (int x = 0; x < cols; ++x) {
      const float I = p[x] * scale;
      phase[x] += I * s;
      mod[x] += I * c;
      avg[x] += I;
      res2[x] += I * I;
      saturated[x] |= static_cast<std::uint8_t>(I >= sat);
      if (kHarmonic) harmonic[x] += I * c2, cos2[x] += I * s2;  // C2 and S2 for now
    }
  }
  const float inv_n = 1.0f / n, b_scale = 4.0f / (float(n) * n);
  for (int x = 0; x < cols; ++x) {
    const float S = phase[x], C = mod[x];
    const float A = avg[x] * inv_n, B2 = b_scale * (S * S + C * C);
    // The fit's residual sum of squares: sum (I_k - A)^2 minus the sinusoid's share, N B^2 / 2.
    res2[x] = std::max(0.0f, res2[x] - n * A * A - 0.5f * n * B2);
    if (kHarmonic) {
      // cos 2phi = (C^2 - S^2) / (C^2 + S^2), sin 2phi = 2 S C / (C^2 + S^2).
      const float inv = 1.0f / std::max(S * S + C * C, 1e-20f);
      const float c2p = (C * C - S * S) * inv, s2p = 2.0f * S * C * inv;
      harmonic[x] = harmonic[x] * c2p + cos2[x] * s2p;
      cos2[x] = c2p;
    }
    phase[x] = fastAtan2(S, C);
    mod[x] = std::sqrt(B2);
    avg[x] = A;
  }
}

// What an N-step decode measures of the pattern cos^(2 gamma)(theta / 2) at true phase phi (no
// blur): the phase, and the amplitude of the fundamental (ambient light and scale drop out).
std::pair<double, double> modelDecode(double phi, int n, double gamma) {
  double S = 0, C = 0;
  for (int k = 0; k < n; ++k) {
    const double d = 2 * M_PI * k / n;
    const double I = std::pow(0.5 + 0.5 * std::cos(phi - d), gamma);
    S += I * std::sin(d);
    C += I * std::cos(d);
  }
  return {std::atan2(S, C), std::hypot(S, C)};
}

constexpr int kCorrectionBins = 1024;

// Look-up tables over kCorrectionBins measured phases in [-pi, pi): [0, M) the correction true -
// measured phase, [M, 2M) the measured modulation's share of its mean there (the aliased
// harmonics also make it ripple, which would read as contrast changes). The model's measured
// phase, unwrapped, rises monotonically with the true phase and is inverted by interpolation.
// Throws ParameterError when it does not rise (gamma so strong for N steps that two phases
// decode alike).
void buildCorrection(int n, double gamma, std::vector<float>& table) {
  constexpr int M = kCorrectionBins;
  std::vector<double> truth(3 * M + 1), measured(3 * M + 1);
  double prev = 0;
  for (int j = 0; j <= 3 * M; ++j) {  // three periods, so that every target lies inside
    const double phi = -3 * M_PI + 2 * M_PI * j / M;
    double m = modelDecode(phi, n, gamma).first;
    if (j > 0) {
      m = prev + std::remainder(m - prev, 2 * M_PI);
      if (!(m > prev))
        throw ParameterError("phase decoder: gamma " + std::to_string(gamma) + " is too strong for " +
                             std::to_string(n) + " steps (the phase cannot be corrected); use more steps");
    } else {
      m = phi + std::remainder(m - phi, 2 * M_PI);
    }
    truth[j] = phi;
    measured[j] = prev = m;
  }
  table.resize(2 * M);
  std::size_t i = 0;
  double mean_amplitude = 0;
  for (int j = 0; j < M; ++j) {
    const double target = -M_PI + 2 * M_PI * j / M;
    while (i + 2 < measured.size() && measured[i + 1] < target) ++i;
    const double f = (target - measured[i]) / (measured[i + 1] - measured[i]);
    const double phi = truth[i] + f * (truth[i + 1] - truth[i]);
    table[j] = static_cast<float>(phi - target);
    const double a = modelDecode(phi, n, gamma).second;
    table[M + j] = static_cast<float>(a);
    mean_amplitude += a / M;
  }
  for (int j = 0; j < M; ++j) table[M + j] = static_cast<float>(table[M + j] / mean_amplitude);
}

// Phase and modulation of every pixel through the tables (linear interpolation, periodic).
void correctRows(cv::Mat& phase, cv::Mat& modulation, const std::vector<float>& table) {
  constexpr int M = kCorrectionBins;
  const float scale = M / (2 * static_cast<float>(M_PI));
  const float pi = static_cast<float>(M_PI), two_pi = 2 * pi;
  const float* dphi = table.data();
  const float* share = table.data() + M;
  for (int y = 0; y < phase.rows; ++y) {
    float* p = phase.ptr<float>(y);
    float* b = modulation.ptr<float>(y);
    for (int x = 0; x < phase.cols; ++x) {
      const float t = (p[x] + pi) * scale;
      const int i0 = std::min(std::max(static_cast<int>(t), 0), M - 1);
      const int i1 = i0 + 1 == M ? 0 : i0 + 1;
      const float f = t - i0;
      float v = p[x] + dphi[i0] + f * (dphi[i1] - dphi[i0]);
      p[x] = v >= pi ? v - two_pi : v < -pi ? v + two_pi : v;
      b[x] /= share[i0] + f * (share[i1] - share[i0]);
    }
  }
}
}  // namespace

void PhaseShiftDecoder::decode(const std::vector<cv::Mat>& images, WrappedPhase& out) const {
  const int n = static_cast<int>(images.size());
  if (n < 3 || n > kMaxImages)
    throw ImageError("phase shifting needs 3 to " + std::to_string(kMaxImages) + " images per camera, got " +
                     std::to_string(n));
  const cv::Mat& first = images[0];
  if (first.empty() || first.channels() != 1 || (first.depth() != CV_8U && first.depth() != CV_16U))
    throw ImageError("phase-shift images must be 8- or 16-bit grayscale");
  for (const cv::Mat& m : images)
    if (m.size() != first.size() || m.type() != first.type())
      throw ImageError("the " + std::to_string(n) + " phase-shift images of a camera differ in size or depth");
  const int rows = first.rows, cols = first.cols;
  out.phase.create(rows, cols, CV_32F);
  out.modulation.create(rows, cols, CV_32F);
  out.average.create(rows, cols, CV_32F);
  out.mask.create(rows, cols, CV_8U);
  out.steps = n;
  out.phase_gain_ = std::sqrt(2.0f / n);
  out.residual2_.create(rows, cols, CV_32F);
  out.saturated_.create(rows, cols, CV_8U);
  const bool harmonic = n >= 4;  // N = 3: the second harmonic aliases onto the fundamental
  if (harmonic) {
    out.harmonic_.create(rows, cols, CV_32F);
    out.cos2_.create(rows, cols, CV_32F);
  }
  cv::Mat& res2 = out.residual2_;
  cv::Mat& sat = out.saturated_;
  // cos, sin of the steps' phases and of twice them, in one buffer kept with the output.
  out.basis_.resize(4 * static_cast<std::size_t>(n));
  float* cs = out.basis_.data();
  float *sn = cs + n, *cs2 = cs + 2 * n, *sn2 = cs + 3 * n;
  for (int k = 0; k < n; ++k) {
    cs[k] = static_cast<float>(std::cos(2 * M_PI * k / n));
    sn[k] = static_cast<float>(std::sin(2 * M_PI * k / n));
    cs2[k] = static_cast<float>(std::cos(4 * M_PI * k / n));
    sn2[k] = static_cast<float>(std::sin(4 * M_PI * k / n));
  }
  const bool deep = first.depth() == CV_16U;
  const float scale = deep ? 1.0f / 257.0f : 1.0f;
  const float saturation = static_cast<float>(params_.saturation_gl);
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      float* ph = out.phase.ptr<float>(y);
      float* mo = out.modulation.ptr<float>(y);
      float* av = out.average.ptr<float>(y);
      float* e = res2.ptr<float>(y);
      std::uint8_t* st = sat.ptr<std::uint8_t>(y);
      float* hq = harmonic ? out.harmonic_.ptr<float>(y) : nullptr;
      float* hc = harmonic ? out.cos2_.ptr<float>(y) : nullptr;
      auto run = [&](auto sample) {
        using T = decltype(sample);
        const T* in[kMaxImages];
        for (int k = 0; k < n; ++k) in[k] = images[k].ptr<T>(y);
        if (harmonic)
          sumsOfRow<T, true>(in, n, cols, cs, sn, cs2, sn2, scale, saturation, ph, mo, av,
                             e, st, hq, hc);
        else
          sumsOfRow<T, false>(in, n, cols, cs, sn, cs2, sn2, scale, saturation, ph, mo,
                              av, e, st, hq, hc);
      };
      if (deep) run(std::uint16_t{});
      else run(std::uint8_t{});
    }
  });
  // The second harmonic, as a share rho of the fundamental, least squares over well-lit,
  // unclipped pixels: a pixel's projection is rho B W + noise, W = sum_k cos^2(2 (phi -
  // delta_k)), which is N / 2, or 4 cos^2(2 phi) for N = 4 (its second harmonic is the Nyquist
  // frequency, seen in cosine only).
  auto weight = [n](float c2p) { return n == 4 ? 4.0f * c2p * c2p : 0.5f * n; };
  double rho = 0;
  if (harmonic) {
    double num = 0, den = 0;
    for (int y = 0; y < rows; y += 2) {
      const float* mo = out.modulation.ptr<float>(y);
      const float* q = out.harmonic_.ptr<float>(y);
      const float* c2 = out.cos2_.ptr<float>(y);
      const std::uint8_t* st = sat.ptr<std::uint8_t>(y);
      for (int x = 0; x < cols; x += 2)
        if (!st[x] && mo[x] > 10.0f) num += double(mo[x]) * q[x], den += double(mo[x]) * mo[x] * weight(c2[x]);
    }
    if (den > 0) rho = num / den;
  }
  // rho = (gamma - 1) / (gamma + 2) for cos^(2 gamma)(theta / 2) (see buildCorrection).
  double gamma = params_.gamma;
  if (gamma == 0) gamma = harmonic && rho > -0.45 && rho < 0.9 ? std::clamp((1 + 2 * rho) / (1 - rho), 0.2, 5.0) : 1.0;
  out.gamma = static_cast<float>(gamma);
  // Noise: the mean residual variance (N - 3 degrees of freedom) over well-lit, unclipped
  // pixels, the top 1 % left out (pixels that see an edge move between the steps, or defects),
  // after the measured second harmonic is taken out of it: sum_k (I_k - fit_k - rho B
  // cos(2 (phi - delta_k)))^2 = res2 - 2 rho B harmonic + rho^2 B^2 W.
  // Not the median: on 8-bit images the residual takes few values (N = 4: a quarter of an
  // integer's square), and the median jumps between them.
  float sigma = static_cast<float>(params_.noise_sigma_gl > 0 ? params_.noise_sigma_gl : params_.default_noise_sigma_gl);
  // The harmonic taken out is built from the pixel's own noisy B and phi, which adds rho^2 (2 cos^2
  // + 8 sin^2)(2 phi) sigma^2 to the residual for N = 4, 5 rho^2 sigma^2 beyond (the fundamental's
  // noise, 2 sigma^2 / N in B and in B phi, over the harmonic's basis).
  auto inflation = [n](float c2p) { return n == 4 ? 8.0f - 6.0f * c2p * c2p : 5.0f; };
  if (params_.noise_sigma_gl <= 0 && n >= 4) {
    std::vector<float>& v = out.scratch_;
    v.clear();
    const float r = static_cast<float>(rho);
    for (int y = 0; y < rows; y += 2) {
      const float* e = res2.ptr<float>(y);
      const float* mo = out.modulation.ptr<float>(y);
      const float* q = out.harmonic_.ptr<float>(y);
      const float* c2 = out.cos2_.ptr<float>(y);
      const std::uint8_t* s = sat.ptr<std::uint8_t>(y);
      for (int x = 0; x < cols; x += 2)
        if (!s[x] && mo[x] > 10.0f) {
          const float b = mo[x];
          v.push_back(std::max(0.0f, e[x] - 2 * r * b * q[x] + r * r * b * b * weight(c2[x])) / (n - 3 + r * r * inflation(c2[x])));
        }
    }
    if (v.size() > 100) {
      const size_t keep = v.size() - v.size() / 100;
      std::nth_element(v.begin(), v.begin() + keep, v.end());
      double sum = 0;
      for (size_t i = 0; i < keep; ++i) sum += v[i];
      // The share of a chi-square's mean above its 99th percentile: 8.5 % for 1 degree of
      // freedom, 5.6 % for 2, about 4 % beyond.
      const int dof = n - 3;
      const double tail = dof == 1 ? 0.085 : dof == 2 ? 0.056 : 0.04;
      sigma = static_cast<float>(std::max(0.3, std::sqrt(sum / keep / (1.0 - tail))));
    }
  }
  // Corrected after the noise is measured: the residual's model is in the measured phase.
  if (std::abs(gamma - 1.0) > 1e-3) {
    // A measured gamma (N >= 4) jitters from frame to frame; there 0.01 of it moves the
    // correction by under 1e-3 rad (a tenth of a good pixel's noise), so the table is kept
    // until gamma moves more.
    if (out.correction_steps_ != n || std::abs(out.correction_gamma_ - gamma) > 0.01) {
      buildCorrection(n, gamma, out.correction_);
      out.correction_steps_ = n;
      out.correction_gamma_ = static_cast<float>(gamma);
    }
    correctRows(out.phase, out.modulation, out.correction_);
  }
  out.noise_sigma_gl = sigma;
  const float min_b = std::max(static_cast<float>(params_.min_modulation_gl),
                               static_cast<float>(params_.min_modulation_sigmas) * sigma);
  out.valid = out.low_modulation = out.saturated = 0;
  for (int y = 0; y < rows; ++y) {
    const float* mo = out.modulation.ptr<float>(y);
    const std::uint8_t* s = sat.ptr<std::uint8_t>(y);
    std::uint8_t* m = out.mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      const bool low = !(mo[x] >= min_b);
      m[x] = (low || s[x]) ? 0 : 255;
      out.low_modulation += low;
      out.saturated += !low && s[x];
    }
  }
  out.valid = static_cast<std::size_t>(cv::countNonZero(out.mask));
}

}  // namespace moire_pcl
