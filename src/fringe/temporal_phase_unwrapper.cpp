#include "moire_pcl/fringe/temporal_phase_unwrapper.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/rig_limits.h"

#include <opencv2/core/utility.hpp>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace moire_pcl {

namespace {
// More levels than this would be a pattern sequence no projector shows (each level is N images).
constexpr int kMaxLevels = 16;
constexpr double kTwoPi = 2.0 * M_PI;
}  // namespace

void TemporalPhaseUnwrapper::Params::validate() const {
  const std::size_t m = periods_px.size();
  if (m < 1 || m > static_cast<std::size_t>(kMaxLevels))
    throw ParameterError("temporal unwrapping: 1 to " + std::to_string(kMaxLevels) + " periods, got " +
                         std::to_string(m));
  for (std::size_t i = 0; i < m; ++i) {
    if (!std::isfinite(periods_px[i]) || !(periods_px[i] >= rig_limits::kMinPeriodPx))
      throw ParameterError("temporal unwrapping: period " + std::to_string(i) + " must be finite and >= " +
                           std::to_string(rig_limits::kMinPeriodPx) + " projector pixel");
    if (i > 0 && !(periods_px[i] > periods_px[i - 1]))
      throw ParameterError("temporal unwrapping: the periods must increase strictly, finest first (period " +
                           std::to_string(i) + " is not above period " + std::to_string(i - 1) + ")");
  }
  if (projector_width < 1 || projector_width > rig_limits::kMaxImageSize)
    throw ParameterError("temporal unwrapping: projector_width must be in [1, " +
                         std::to_string(rig_limits::kMaxImageSize) + "]");
  if (!(periods_px.back() >= projector_width))
    throw ParameterError("temporal unwrapping: the coarsest period (" + std::to_string(periods_px.back()) +
                         " px) must cover the projector width (" + std::to_string(projector_width) +
                         " px), or its phase is not absolute");
  if (!std::isfinite(offset_px) || std::abs(offset_px) > rig_limits::kMaxOffsetPx)
    throw ParameterError("temporal unwrapping: offset_px must be finite and within the rig limits");
  if (!std::isfinite(max_residual_sigmas) || !(max_residual_sigmas > 0))
    throw ParameterError("temporal unwrapping: max_residual_sigmas must be finite and > 0");
}

TemporalPhaseUnwrapper::TemporalPhaseUnwrapper(const Params& params) : params_(params) { params_.validate(); }

void TemporalPhaseUnwrapper::unwrap(const std::vector<WrappedPhase>& levels, AbsolutePhase& out) const {
  const int m = static_cast<int>(params_.periods_px.size());
  if (static_cast<int>(levels.size()) != m)
    throw ImageError("temporal unwrapping: " + std::to_string(levels.size()) + " wrapped phases for " +
                     std::to_string(m) + " periods");
  const cv::Size size = levels[0].phase.size();
  for (int i = 0; i < m; ++i) {
    const WrappedPhase& w = levels[i];
    if (w.phase.empty() || w.phase.type() != CV_32F || w.modulation.type() != CV_32F || w.mask.type() != CV_8U)
      throw ImageError("temporal unwrapping: level " + std::to_string(i) + " is not a decoded phase");
    if (w.phase.size() != size || w.modulation.size() != size || w.mask.size() != size)
      throw ImageError("temporal unwrapping: the wrapped phases differ in size (level " + std::to_string(i) + ")");
    // A default WrappedPhase has no noise model: the gate would reject every pixel.
    if (params_.reliability_test && !(w.phaseSigma(1.0f) > 0 && std::isfinite(w.phaseSigma(1.0f))))
      throw ImageError("temporal unwrapping: level " + std::to_string(i) + " has no phase noise (not a decoder's output)");
  }
  out.column.create(size, CV_32F);
  out.mask.create(size, CV_8U);

  const std::vector<double>& P = params_.periods_px;
  double ratio[kMaxLevels];  // P_{i+1} / P_i
  for (int i = 0; i + 1 < m; ++i) ratio[i] = P[i + 1] / P[i];
  const double offset = params_.offset_px;
  const double lo = -0.5, hi = params_.projector_width - 0.5;
  // The coarse level's column is taken nearest the projector's centre: its wrap falls
  // (P_{m-1} - width) / 2 outside the image on either side.
  const double centre_periods = ((params_.projector_width - 1) / 2.0 - offset) / P[m - 1];
  const bool test = params_.reliability_test;
  const double gate = params_.max_residual_sigmas;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::atomic<std::size_t> valid{0}, not_decoded{0}, unexplained{0}, ambiguous{0}, outside{0};

  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& r) {
    std::size_t n_valid = 0, n_masked = 0, n_unexplained = 0, n_ambiguous = 0, n_outside = 0;
    const float* ph[kMaxLevels];
    const float* mo[kMaxLevels];
    const std::uint8_t* ma[kMaxLevels];
    for (int y = r.start; y < r.end; ++y) {
      for (int i = 0; i < m; ++i) {
        ph[i] = levels[i].phase.ptr<float>(y);
        mo[i] = levels[i].modulation.ptr<float>(y);
        ma[i] = levels[i].mask.ptr<std::uint8_t>(y);
      }
      float* col = out.column.ptr<float>(y);
      std::uint8_t* msk = out.mask.ptr<std::uint8_t>(y);
      for (int x = 0; x < size.width; ++x) {
        col[x] = nan;
        msk[x] = 0;
        bool decoded = true;
        for (int i = 0; i < m; ++i) decoded = decoded && ma[i][x];
        if (!decoded) {
          ++n_masked;
          continue;
        }
        // Absolute phase Phi = 2 pi (u - offset) / P of the coarsest level.
        const double t = ph[m - 1][x] / kTwoPi;
        double Phi = kTwoPi * (t + std::round(centre_periods - t));
        double sigma_above = test ? levels[m - 1].phaseSigma(mo[m - 1][x]) : 0.0;
        bool kept = true;
        for (int i = m - 2; i >= 0; --i) {
          const double predicted = Phi * ratio[i], phi = ph[i][x];
          const double k = std::round((predicted - phi) / kTwoPi);
          if (test) {
            const double residual = std::abs(predicted - phi - kTwoPi * k);
            const double sigma = levels[i].phaseSigma(mo[i][x]);
            const double s = gate * std::sqrt(sigma * sigma + ratio[i] * ratio[i] * sigma_above * sigma_above);
            if (residual > s) {
              ++n_unexplained, kept = false;
              break;
            }
            if (kTwoPi - residual <= s) {
              ++n_ambiguous, kept = false;
              break;
            }
            sigma_above = sigma;
          }
          Phi = phi + kTwoPi * k;
        }
        if (!kept) continue;
        const double u = offset + P[0] * Phi / kTwoPi;
        if (!(u >= lo && u <= hi)) {
          ++n_outside;
          continue;
        }
        col[x] = static_cast<float>(u);
        msk[x] = 255;
        ++n_valid;
      }
    }
    valid += n_valid, not_decoded += n_masked, unexplained += n_unexplained, ambiguous += n_ambiguous;
    outside += n_outside;
  });
  out.valid = valid, out.not_decoded = not_decoded, out.unexplained = unexplained, out.ambiguous = ambiguous;
  out.outside = outside;
}

}  // namespace moire_pcl
