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
template <typename T>
void sumsOfRow(const std::vector<const T*>& in, int n, int cols, const float* cs, const float* sn, float scale,
               float sat, float* phase, float* mod, float* avg, float* res2, std::uint8_t* saturated) {
  for (int x = 0; x < cols; ++x) {
    float S = 0, C = 0, sum = 0, sum2 = 0;
    bool clip = false;
    for (int k = 0; k < n; ++k) {
      const float I = in[k][x] * scale;
      S += I * sn[k];
      C += I * cs[k];
      sum += I;
      sum2 += I * I;
      clip |= I >= sat;
    }
    const float A = sum / n, B2 = 4.0f * (S * S + C * C) / (float(n) * n);
    phase[x] = std::atan2(S, C);
    mod[x] = std::sqrt(B2);
    avg[x] = A;
    // The fit's residual sum of squares: sum (I_k - A)^2 minus the sinusoid's share, N B^2 / 2.
    res2[x] = std::max(0.0f, sum2 - n * A * A - 0.5f * n * B2);
    saturated[x] = clip ? 1 : 0;
  }
}
}  // namespace

void PhaseShiftDecoder::decode(const std::vector<cv::Mat>& images, WrappedPhase& out) const {
  const int n = static_cast<int>(images.size());
  if (n < 3) throw ImageError("phase shifting needs at least 3 images per camera, got " + std::to_string(n));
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
  cv::Mat res2(rows, cols, CV_32F), sat(rows, cols, CV_8U);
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
        std::vector<const std::uint16_t*> in(n);
        for (int k = 0; k < n; ++k) in[k] = images[k].ptr<std::uint16_t>(y);
        sumsOfRow(in, n, cols, cs.data(), sn.data(), scale, saturation, ph, mo, av, res2.ptr<float>(y),
                  sat.ptr<std::uint8_t>(y));
      } else {
        std::vector<const std::uint8_t*> in(n);
        for (int k = 0; k < n; ++k) in[k] = images[k].ptr<std::uint8_t>(y);
        sumsOfRow(in, n, cols, cs.data(), sn.data(), scale, saturation, ph, mo, av, res2.ptr<float>(y),
                  sat.ptr<std::uint8_t>(y));
      }
    }
  });
  // Noise: the median residual variance (N - 3 degrees of freedom) over well-lit pixels; the
  // median, because pixels that mix two surfaces or see a clipped sinusoid fit badly.
  float sigma = static_cast<float>(params_.noise_sigma_gl > 0 ? params_.noise_sigma_gl : params_.default_noise_sigma_gl);
  if (params_.noise_sigma_gl <= 0 && n >= 4) {
    std::vector<float> v;
    v.reserve(static_cast<size_t>(rows / 3 + 1) * (cols / 3 + 1));
    for (int y = 0; y < rows; y += 3) {
      const float* e = res2.ptr<float>(y);
      const float* mo = out.modulation.ptr<float>(y);
      const std::uint8_t* s = sat.ptr<std::uint8_t>(y);
      for (int x = 0; x < cols; x += 3)
        if (!s[x] && mo[x] > 10.0f) v.push_back(e[x] / (n - 3));
    }
    if (v.size() > 100) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      // The median of a chi-square with N - 3 dof lies below its mean; this ratio corrects it.
      const int dof = n - 3;
      const float median_over_mean = dof == 1 ? 0.455f : dof == 2 ? 0.693f : std::pow(1.0f - 2.0f / (9.0f * dof), 3.0f);
      sigma = std::max(0.3f, std::sqrt(v[v.size() / 2] / median_over_mean));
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
