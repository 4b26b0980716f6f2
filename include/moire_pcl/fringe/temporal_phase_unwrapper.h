#pragma once
/// \file Temporal multi-frequency phase unwrapping: the usual answer to the 2 pi problem, beside
/// the dense mode's stereo decision (docs/dense.md). The projector shows the sinusoid at m
/// periods P_0 < P_1 < ... < P_{m-1} (one N-step set each, all with the same `pattern_offset`);
/// the coarsest is at least as wide as the projector image, so its phase is absolute. Each finer
/// level takes its fringe order from the level above:
///
///   k_i = round((Phi_{i+1} P_{i+1} / P_i - phi_i) / 2 pi),   Phi_i = phi_i + 2 pi k_i,
///
/// and the projector column is u_p = offset + P_0 Phi_0 / 2 pi. Per pixel and per camera, with no
/// geometry and no second camera (depth from the column: geometry/projector_column_triangulator.h);
/// it costs (m - 1) N extra images where stereo needs none.
///
/// Reliability: the rounding residual r_i = Phi_{i+1} P_{i+1} / P_i - phi_i - 2 pi k_i is the
/// phase noise of the two levels, sigma_r^2 = sigma_i^2 + (P_{i+1}/P_i sigma_{i+1})^2 (each from
/// WrappedPhase::phaseSigma at the pixel's modulation). An order is kept only when it alone
/// explains the residual within `max_residual_sigmas` sigma_r: |r_i| beyond the gate means no
/// order does (motion, a mixed pixel, a wrong sigma), 2 pi - |r_i| within it means the next order
/// does too (the ratio too large for the noise). Either pixel is left out, never guessed; as far
/// as the decoders' sigma is right, the share of wrong orders kept is the Gaussian tail beyond
/// the gate (measured beside stereo in docs/dense.md).
#include "moire_pcl/fringe/phase_shift_decoder.h"

#include <opencv2/core.hpp>

#include <cstddef>
#include <vector>

namespace moire_pcl {

/// Per-pixel result of temporal unwrapping, on the grid of the wrapped phases.
struct AbsolutePhase {
  cv::Mat column;  ///< CV_32F, absolute projector column (projector pixels), NaN where left out
  cv::Mat mask;    ///< CV_8U, 255 where `column` is set
  std::size_t valid = 0;        ///< pixels with a column
  std::size_t not_decoded = 0;  ///< left out: masked by the decoder at some level
  /// Left out by the reliability test, at the coarsest level where it failed: the residual
  /// beyond the gate, or a second order inside it.
  std::size_t unexplained = 0, ambiguous = 0;
  std::size_t outside = 0;  ///< left out: the column falls outside the projector image
};

class TemporalPhaseUnwrapper {
 public:
  struct Params {
    /// Periods in projector pixels (1 to 16), finest first, strictly increasing; the last at least
    /// `projector_width` (its phase is then unique over the image). Its wrap is put as far
    /// outside the image as the period allows (the column nearest the projector's centre).
    std::vector<double> periods_px;
    double offset_px = 0;     ///< the patterns' common zero-phase column (`pattern_offset`)
    int projector_width = 0;  ///< projector columns; the result is kept within [-0.5, w - 0.5]
    /// The reliability test (off: plain rounding, every decoded pixel gets an order).
    bool reliability_test = true;
    /// Gate in sigma_r: 4 keeps a true order with probability 1 - 6e-5 per level.
    double max_residual_sigmas = 4.0;
    /// Throws ParameterError outside the documented domains.
    void validate() const;
  };

  explicit TemporalPhaseUnwrapper(const Params& params);
  const Params& params() const { return params_; }

  /// Unwraps one wrapped phase per period (PhaseShiftDecoder output, in the order of
  /// `periods_px`, all of one size) into `out`, reusing its buffers. Throws ImageError when the
  /// count or the sizes do not match.
  void unwrap(const std::vector<WrappedPhase>& levels, AbsolutePhase& out) const;

 private:
  Params params_;
};

}  // namespace moire_pcl
