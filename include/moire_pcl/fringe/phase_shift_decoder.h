#pragma once
/// \file N-step phase shifting (CONVENTIONS.md "Patterns", `sinusoid`): image k of N shows
/// I_k = A + B cos(phi - 2 pi k / N). Per pixel, the least-squares fit over the N images gives
/// the wrapped phase phi, the modulation B and the average A; a mask keeps the pixels whose
/// phase can be trusted (modulation well above the noise, no saturated step). Image-only (no
/// geometry); the seed's Phase Modulate Profilometer reads the same three quantities.
///
///   S = sum_k I_k sin(2 pi k/N), C = sum_k I_k cos(2 pi k/N)
///   phi = atan2(S, C) in [-pi, pi),  B = 2 sqrt(S^2 + C^2) / N,  A = sum_k I_k / N
///
/// The phase of a sinusoid pattern is phi = 2 pi (u_p - pattern_offset) / pattern_period modulo
/// 2 pi, so a projector column is known up to whole periods: the fringe order, which the stereo
/// reconstruction decides (phase_stereo_reconstructor.h).
///
/// Projector gamma. A projector that emits pattern^gamma shows cos^(2 gamma)(theta / 2) instead
/// of a sinusoid; its harmonics n = N - 1 and N + 1 alias onto the fundamental and bend the
/// phase by up to tenths of a radian, periodically N times a fringe (ripples on every surface).
/// The harmonics are the pattern's, not the scene's (ambient light and albedo only add and
/// scale), so the bend is a fixed function of the phase: the decoder undoes it with a look-up
/// table built from the model. Gamma is given, or measured from the images when N >= 4: the
/// second harmonic, which N >= 4 steps see apart from the fundamental, is (gamma - 1) /
/// (gamma + 2) of it. Blur damps harmonics, so what is measured is an effective gamma of the
/// frame, which is what the correction needs.
#include <opencv2/core.hpp>

#include <cstddef>
#include <vector>

namespace moire_pcl {

/// Per-pixel result of a phase-shift decode. Grey levels are on the 8-bit scale whatever the
/// image depth.
struct WrappedPhase {
  cv::Mat phase;       ///< CV_32F, wrapped phase in [-pi, pi)
  cv::Mat modulation;  ///< CV_32F, B (grey levels)
  cv::Mat average;     ///< CV_32F, A (grey levels)
  cv::Mat mask;        ///< CV_8U, 255 where the phase is usable
  /// Image noise sigma (grey levels): measured from the fit residuals when N >= 4, else the
  /// decoder's `noise_sigma_gl`.
  float noise_sigma_gl = 0;
  /// 1-sigma phase uncertainty of a pixel of modulation B: sigma_I / (B sqrt(N / 2)) (rad).
  float phaseSigma(float modulation_gl) const { return noise_sigma_gl * phase_gain_ / modulation_gl; }
  int steps = 0;
  /// The projector gamma the phase was corrected for (1: none), given or measured.
  float gamma = 1;
  std::size_t valid = 0;       ///< pixels in the mask
  std::size_t low_modulation = 0, saturated = 0;  ///< pixels left out, by reason

 private:
  friend class PhaseShiftDecoder;
  float phase_gain_ = 0;  // sqrt(2 / N)
  cv::Mat residual2_, saturated_, harmonic_, cos2_;  // per-frame buffers, kept for the next frame
  std::vector<float> scratch_, basis_;
  std::vector<float> correction_;  // gamma look-up table, rebuilt when gamma or N change
  float correction_gamma_ = 1;
  int correction_steps_ = 0;
};

class PhaseShiftDecoder {
 public:
  struct Params {
    /// A pixel is usable when its modulation B is at least this many noise sigmas (the phase
    /// error is then at most 1 / (min_modulation_sigmas sqrt(N/2)) rad) and at least
    /// `min_modulation_gl`. Shadows (ambient light only) have B ~ noise and fall out here.
    double min_modulation_sigmas = 8.0;
    double min_modulation_gl = 4.0;
    /// A pixel with any step at or above this level (8-bit scale) is saturated: its sinusoid is
    /// clipped and its phase biased.
    double saturation_gl = 254.5;
    /// Noise sigma used when it cannot be measured (N = 3 has no residual), grey levels; when
    /// > 0 it is used for every N.
    double noise_sigma_gl = 0;
    double default_noise_sigma_gl = 2.0;
    /// Projector gamma (see the file comment): 1 = linear, no correction; any other value in
    /// [0.2, 5] is corrected for; 0 = measured from the images when N >= 4, linear for N = 3
    /// (whose second harmonic aliases onto the fundamental: give gamma, or use more steps).
    double gamma = 0;
    /// Throws ParameterError outside the documented domains.
    void validate() const;
  };

  PhaseShiftDecoder() = default;
  explicit PhaseShiftDecoder(const Params& params);
  const Params& params() const { return params_; }

  /// Decodes N >= 3 images (CV_8UC1 or CV_16UC1, all of one size and depth, in step order) into
  /// `out`, reusing its buffers. Throws ImageError on bad images.
  void decode(const std::vector<cv::Mat>& images, WrappedPhase& out) const;

 private:
  Params params_;
};

}  // namespace moire_pcl
