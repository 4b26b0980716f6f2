#include "moire_pcl/fringe/phase_shift_decoder.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace moire_pcl {

void PhaseShiftDecoder::Params::validate() const {
  if (!(min_modulation_sigmas >= 0) || !(min_modulation_gl >= 0))
    throw ParameterError("phase decoder: the modulation thresholds must be non-negative");
  if (!(saturation_gl > 0)) throw ParameterError("phase decoder: saturation_gl must be > 0");
  if (!(noise_sigma_gl >= 0) || !(default_noise_sigma_gl > 0))
    throw ParameterError("phase decoder: noise_sigma_gl must be >= 0 and default_noise_sigma_gl > 0");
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
// turned into phase, modulation, average and residual in place.
template <typename T>
void sumsOfRow(const T* const* in, int n, int cols, const float* cs, const float* sn, float scale,
               float sat, float* __restrict phase, float* __restrict mod, float* __restrict avg,
               float* __restrict res2, std::uint8_t* __restrict saturated) {
  for (int x = 0; x < cols; ++x) phase[x] = mod[x] = avg[x] = res2[x] = 0.0f, saturated[x] = 0;
  for (int k = 0; k < n; ++k) {
    const T* __restrict p = in[k];
    const float c = cs[k], s = sn[k];
    for (int x = 0; x < cols; ++x) {
      const float I = p[x] * scale;
      phase[x] += I * s;
      mod[x] += I * c;
      avg[x] += I;
      res2[x] += I * I;
      saturated[x] |= static_cast<std::uint8_t>(I >= sat);
    }
  }
  const float inv_n = 1.0f / n, b_scale = 4.0f / (float(n) * n);
  for (int x = 0; x < cols; ++x) {
    const float S = phase[x], C = mod[x];
    const float A = avg[x] * inv_n, B2 = b_scale * (S * S + C * C);
    // The fit's residual sum of squares: sum (I_k - A)^2 minus the sinusoid's share, N B^2 / 2.
    res2[x] = std::max(0.0f, res2[x] - n * A * A - 0.5f * n * B2);
    phase[x] = fastAtan2(S, C);
    mod[x] = std::sqrt(B2);
    avg[x] = A;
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
  cv::Mat& res2 = out.residual2_;
  cv::Mat& sat = out.saturated_;
  std::vector<float> cs(n), sn(n);
  for (int k = 0; k < n; ++k) {
    cs[k] = static_cast<float>(std::cos(2 * M_PI * k / n));
    sn[k] = static_cast<float>(std::sin(2 * M_PI * k / n));
  }
  const bool deep = first.depth() == CV_16U;
  const float scale = deep ? 1.0f / 257.0f : 1.0f;
  const float saturation = static_cast<float>(params_.saturation_gl);
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      float* ph = out.phase.ptr<float>(y);
      float* mo = out.modulation.ptr<float>(y);
      float* av = out.average.ptr<float>(y);
      if (deep) {
        const std::uint16_t* in[kMaxImages];
        for (int k = 0; k < n; ++k) in[k] = images[k].ptr<std::uint16_t>(y);
        sumsOfRow(in, n, cols, cs.data(), sn.data(), scale, saturation, ph, mo, av, res2.ptr<float>(y),
                  sat.ptr<std::uint8_t>(y));
      } else {
        const std::uint8_t* in[kMaxImages];
        for (int k = 0; k < n; ++k) in[k] = images[k].ptr<std::uint8_t>(y);
        sumsOfRow(in, n, cols, cs.data(), sn.data(), scale, saturation, ph, mo, av, res2.ptr<float>(y),
                  sat.ptr<std::uint8_t>(y));
      }
    }
  });
  // Noise: the mean residual variance (N - 3 degrees of freedom) over well-lit, unclipped
  // pixels, the top 1 % left out (pixels that see an edge move between the steps, or defects).
  // Not the median: on 8-bit images the residual takes few values (N = 4: a quarter of an
  // integer's square), and the median jumps between them.
  float sigma = static_cast<float>(params_.noise_sigma_gl > 0 ? params_.noise_sigma_gl : params_.default_noise_sigma_gl);
  if (params_.noise_sigma_gl <= 0 && n >= 4) {
    std::vector<float>& v = out.scratch_;
    v.clear();
    for (int y = 0; y < rows; y += 2) {
      const float* e = res2.ptr<float>(y);
      const float* mo = out.modulation.ptr<float>(y);
      const std::uint8_t* s = sat.ptr<std::uint8_t>(y);
      for (int x = 0; x < cols; x += 2)
        if (!s[x] && mo[x] > 10.0f) v.push_back(e[x] / (n - 3));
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
