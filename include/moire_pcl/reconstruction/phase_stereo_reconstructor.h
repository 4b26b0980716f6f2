#pragma once
/// \file Dense stereo-moire: N-step phase shifting with the fringe order resolved by the second
/// camera, a point per pixel (the seed's principle, Section III.C, applied to every pixel of a
/// Phase Modulate Profilometer).
///
/// 1. Phase, per camera (PhaseShiftDecoder): wrapped phase, modulation, average; a mask for
///    shadows, low modulation and saturation. The images are rectified first.
/// 2. Candidates, per left pixel: its ray meets the projector's iso-phase surfaces (the planes
///    through the projector centre and the columns u_p = offset + P (phi / 2 pi + k)); each
///    order k inside the working range is projected into the right image, where the wrapped
///    phase must agree with the left pixel's (residual against the two pixels' phase noise plus
///    a model error). Iterating over left pixels puts each point on the organized left grid.
/// 3. Regions: neighbouring pixels whose phase continues smoothly (small step, locally linear)
///    share one fringe order up to the count the unwrapping adds, so a region has one unknown,
///    its base order. Every candidate base order is scored over the region (truncated
///    Gaussian support, summed); the region takes the order that wins by a clear margin and
///    that explains enough of it. Ambiguous regions are left out, never guessed.
/// 4. Each pixel of a decided region is checked on its own; pixels the order does not explain
///    (another surface joined across a smooth-looking phase step, occlusion) form new regions
///    and are decided again.
/// 5. Occlusion (C3) along rows: a left pixel whose right position lies behind that of a nearer
///    pixel to its right is hidden from the right camera, and left out.
///
/// Depth (DepthMode): projector = the left ray on the iso-phase plane of the left pixel's own
/// phase (the long projector baseline: ~0.1 mm at 550 mm); stereo = eq. (4) from the sub-pixel
/// right position where the phase matches (the 13 mm camera baseline: millimetres); fused = the
/// point on the left ray that best explains both cameras' phases (each camera measures the
/// projector column of the same surface point: about 1/sqrt(2) of projector's error).
///
/// One of the methods behind StereoReconstructor (stereo_reconstructor.h): create() picks it
/// for a rig whose projector shows a sinusoid.
#include "moire_pcl/fringe/phase_shift_decoder.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace moire_pcl {

class PhaseStereoReconstructor : public StereoReconstructor {
 public:
  /// The common params and the phase method's own (reconstruction_params.h).
  struct Params : ReconstructionParams, PhaseStereoParams {
    Params() = default;
    Params(const ReconstructionParams& common, const PhaseStereoParams& own)
        : ReconstructionParams(common), PhaseStereoParams(own) {}
    void validate() const {
      ReconstructionParams::validate();
      PhaseStereoParams::validate();
    }
  };

  /// What happened to the pixels of one frame. left_edges / right_edges count the pixels the
  /// decoder kept (well modulated, not saturated); ambiguous counts pixels of regions whose
  /// order no margin decides.
  struct Stats : ReconstructionStats {
    std::size_t regions = 0;          ///< regions of at least min_region_px, over all passes
    std::size_t decided_regions = 0;
    std::size_t small_regions_px = 0; ///< pixels of regions too small to decide
    std::size_t unexplained_px = 0;   ///< no order explains them (their region's, or none)
    std::size_t occluded_px = 0;      ///< dropped by the row occlusion test (C3)
    std::size_t boundary_px = 0;      ///< dropped on a phase discontinuity
    std::size_t seam_px = 0;          ///< dropped where linked neighbours' orders differ
    std::size_t mixed_px = 0;         ///< left out: contrast drop of a pixel that sees two surfaces
    std::size_t piece_retried_px = 0; ///< pieces not preferring their region's order by the margin (decided again)
    float noise_left_gl = 0, noise_right_gl = 0;  ///< measured image noise
    float gamma_left = 1, gamma_right = 1;        ///< projector gamma corrected for (decoder)
  };

  /// One phase region's decision (regions of at least min_region_px, in the order decided).
  struct Region {
    int pixels = 0, scored = 0;
    int pass = 0;              ///< 0 first, 1.. the regions of pixels an earlier order did not explain
    int order = 0;             ///< base order of the best hypothesis
    float gain = 0, runner_up_gain = 0;  ///< truncated chi-square evidence of the best two
    int support = 0;           ///< scored pixels the best explains
    bool decided = false;
  };

  class Workspace : public StereoReconstructor::Workspace {
   public:
    const Stats& stats() const override { return stats_; }
    /// Per left pixel, the index into regions() of the last region it was part of (-1: none).
    const cv::Mat& regionMap() const { return region_; }
    const std::vector<Region>& regions() const { return regions_; }
    /// The decoded phase of the last frame's rectified images.
    const WrappedPhase& leftPhase() const { return phase_[0]; }
    const WrappedPhase& rightPhase() const { return phase_[1]; }

   private:
    friend class PhaseStereoReconstructor;
    std::vector<cv::Mat> rect_[2];  // rectified images per step
    WrappedPhase phase_[2];
    cv::Mat sigma_[2];  // CV_32F phase noise per pixel, rad (WrappedPhase::phaseSigma)
    cv::Mat dx_, dy_;   // CV_32F left wrapped phase steps to (x+1, y) and to (x, y+1)
    cv::Mat link_;      // CV_8U per left pixel: bit 0 joins (x+1, y), bit 1 joins (x, y+1)
    cv::Mat contrast_;  // CV_32F left modulation / average (0 where masked; markMixed)
    cv::Mat state_;     // CV_8U per left pixel: see the .cpp
    cv::Mat count_;     // CV_32S unwrapping count of a pixel in its region
    cv::Mat xr_, w_;    // CV_32F right column of the prediction and inverse depth on the plane
    cv::Mat res_;       // CV_32F right phase there minus left phase, rad
    cv::Mat slope_;     // CV_32F right phase per right pixel there, rad/px
    cv::Mat sr2_;       // CV_32F variance of the right phase there, rad^2
    cv::Mat order_;     // CV_32S fringe order of the match
    std::vector<int> queue_;
    std::vector<int> piece_;  // one linked piece of explained pixels (decideRegion)
    cv::Mat region_;    // CV_32S
    std::vector<Region> regions_;
    int pass_ = 0;
    std::vector<float> scores_;
    std::vector<int> support_;
    Stats stats_;
  };

  /// Throws RigError unless the rig's projector shows a sinusoid, ParameterError for bad params.
  explicit PhaseStereoReconstructor(const StereoMoireRig& rig);
  PhaseStereoReconstructor(const StereoMoireRig& rig, const Params& params);

  const Params& params() const { return params_; }
  const ReconstructionParams& reconstructionParams() const override { return params_; }
  std::unique_ptr<StereoReconstructor::Workspace> createWorkspace() const override {
    return std::make_unique<Workspace>();
  }
  std::string methodName() const override;
  std::string summary(const StereoReconstructor::Workspace& ws) const override;
  std::string searchSummary() const override;

 protected:
  /// N images per camera (N = the pattern's steps; ImageError otherwise).
  void computeFrame(const StereoFrame& frame, StereoReconstructor::Workspace& ws) const override;

 private:
  struct Candidate {
    float xr;      // right column of the prediction
    double u;      // projector column of the order
    double w;      // inverse depth on its iso-phase plane, mm^-1
    float r;       // right phase minus left phase, wrapped, rad
    float sigma2;  // variance of r, rad^2
    float slope;   // right phase per right pixel there, rad/px
  };
  /// What every order of left pixel (x, v) of phase phi shares: the projector's affine terms on
  /// its ray (u_p = (alpha + n0 w) / (gamma + m0 w)) and the phase in cycles.
  struct LeftRay {
    double alpha, gamma, cycles;
    float phi;
    int x, v;
  };
  LeftRay leftRay(int x, int v, float phi) const;
  /// Order k of the left pixel: false when outside the working range, the right image or its
  /// mask.
  bool candidate(const Workspace& ws, const LeftRay& ray, float sigma2_left, int k, Candidate& c) const;
  /// Right-image distance between the predictions of candidate c's order and the next.
  double orderSpacing(const LeftRay& ray, const Candidate& c) const;
  /// Orders whose iso-phase surface the left ray meets within the working range.
  void orderRange(const LeftRay& ray, int& k_lo, int& k_hi) const;
  void computeLinks(Workspace& ws) const;
  /// Grows a region from `seed` over free pixels; returns its pixels (ws.queue_).
  void growRegion(Workspace& ws, int seed) const;
  /// Decides one region (ws.queue_) and matches its pixels; returns true when decided.
  bool decideRegion(Workspace& ws) const;
  /// Decides again the explained pixels of the region just decided that form small linked pieces.
  void keepLinkedPieces(Workspace& ws, int base, int H, int best) const;
  int scoreOrders(Workspace& ws, const std::vector<int>& pix, int base, int H) const;
  void occlusionOfRow(Workspace& ws, int v) const;
  void dropBoundary(Workspace& ws) const;
  void dropOrderSeams(Workspace& ws) const;
  void markMixed(Workspace& ws) const;
  void emitMatches(Workspace& ws) const;

  Params params_;
  PhaseShiftDecoder decoder_;
  // The projector in the rectified frame, u_p = (M0 . X) / (M2 . X): for the left ray of (x, v)
  // at inverse depth w, u_p = (alpha + n0 w) / (gamma + m0 w), alpha and gamma affine in x, v.
  double a0_ = 0, ax_ = 0, ay_ = 0, n0_ = 0;
  double g0_ = 0, gx_ = 0, gy_ = 0, m0_ = 0;
  double period_ = 1, offset_ = 0;
  int k_min_ = 0, k_max_ = 0;  // orders whose columns fall on the projector
  double w_min_ = 0, w_max_ = 0;
  double dcx_ = 0, fb_ = 1;
};

}  // namespace moire_pcl
