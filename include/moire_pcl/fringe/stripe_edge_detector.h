#pragma once
/// \file Stripe edges along image rows: sub-pixel position, type, contrast. Image-only (no
/// geometry). An edge is where the intensity crosses the midpoint of its *local* dark and bright
/// levels, so albedo, shading and ambient light move the levels but not the edge.
#include "moire_pcl/common/edge_type.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace moire_pcl {

/// One stripe edge in an image row. Grey levels are on the 8-bit scale whatever the image depth.
struct StripeEdge {
  float x = 0;         ///< sub-pixel column (pixel centres at integers)
  float slope = 0;     ///< |dI/dx| at the edge, grey levels per pixel
  float contrast = 0;  ///< bright level - dark level
  float bright = 0;    ///< bright-side level (brightness reported in XYZI clouds)
  EdgeType type = EdgeType::Rising;  ///< Rising: dark to bright with increasing x
};

/// The paper's intensity check: a Lambertian point looks alike from both cameras, so the two
/// images of one stripe edge differ in contrast and in bright level by at most `max_ratio`
/// either way. (Both matchers use it: stereo-moire and cameras-only stripe stereo.)
inline bool levelsAlike(const StripeEdge& a, const StripeEdge& b, float max_ratio) {
  return !(a.contrast > max_ratio * b.contrast || b.contrast > max_ratio * a.contrast ||
           a.bright > max_ratio * b.bright || b.bright > max_ratio * a.bright);
}

/// How unlike two edges' levels are: the larger of their bright-level and contrast ratios
/// (>= 1; levels below 1e-3 gl count as 1e-3). levelsAlike(a, b, r) is levelRatio(a, b) <= r for
/// levels above that floor (up to rounding); this form is for thresholds taken from a frame's own
/// distribution.
inline float levelRatio(const StripeEdge& a, const StripeEdge& b) {
  const float lo_b = std::max(std::min(a.bright, b.bright), 1e-3f);
  const float lo_c = std::max(std::min(a.contrast, b.contrast), 1e-3f);
  return std::max(std::max(a.bright, b.bright) / lo_b, std::max(a.contrast, b.contrast) / lo_c);
}

/// All edges of one image, row by row, in increasing x. Storage is allocated once for a given
/// image size and reused frame after frame.
class StripeEdges {
 public:
  /// Makes room for `rows` rows of at most `capacity` edges each (no-op when already so).
  void allocate(int rows, int capacity);
  int rows() const { return rows_; }
  int capacity() const { return cap_; }
  int count(int row) const { return counts_[row]; }
  const StripeEdge* row(int r) const { return edges_.data() + static_cast<size_t>(r) * cap_; }
  StripeEdge* row(int r) { return edges_.data() + static_cast<size_t>(r) * cap_; }
  void setCount(int row, int n) { counts_[row] = n; }
  size_t total() const;

  /// Image noise (grey levels, 8-bit scale): measured on the image (StripeEdgeDetector::
  /// estimateNoise), or the detector's `noise_sigma_gl` when that is set. Edge position
  /// uncertainty is `positionSigma(edge)`.
  float noiseSigma() const { return noise_sigma_; }
  void setNoiseSigma(float s) { noise_sigma_ = s; }
  /// 1-sigma uncertainty of an edge's x, in pixels (noise / slope, times the interpolator's gain).
  float positionSigma(const StripeEdge& e) const { return kPositionGain * noise_sigma_ / e.slope; }

  /// Noise gain of the sub-pixel interpolator (cubic through four samples): measured on
  /// rendered edges, see test_stripe_edge_detector.
  static constexpr float kPositionGain = 0.85f;

 private:
  std::vector<StripeEdge> edges_;
  std::vector<int> counts_;
  int rows_ = 0, cap_ = 0;
  float noise_sigma_ = 0;
};

/// Detects stripe edges row by row (OpenCV-style parameters, no state between frames).
///
/// Per row: runs of |I(x+1) - I(x-1)| >= min_gradient_gl of one sign, extended over their blur
/// tails, are edge transitions; a run with two gradient peaks is two steps and is split. The
/// dark and bright levels are plateau means beside the transition, clear of its and its
/// neighbours' blur; the edge is where a cubic through four samples crosses their midpoint.
/// Transitions that are too weak (contrast, modulation), too wide, or whose plateaus a
/// neighbour squeezes out are dropped.
class StripeEdgeDetector {
 public:
  struct Params {
    double min_gradient_gl = 10.0;   ///< |I(x+1) - I(x-1)| that starts a transition, at least
    double gradient_sigmas = 4.0;    ///< ... and at least this many sigmas of gradient noise
    double min_contrast_gl = 15.0;   ///< bright - dark needed to keep an edge
    /// (bright - dark) / (bright + dark) needed to keep an edge. Stripe edges have high
    /// modulation (dark side lit by ambient only); shading ripples inside a stripe do not.
    double min_modulation = 0.15;
    int max_transition_px = 10;      ///< wider transitions are shading, not stripe edges
    /// Plateau samples lie at least this far from the edge's centre and from its neighbours'
    /// (3 px: the blur tail of a sigma = 1 px edge is below 0.2 % there).
    int plateau_offset_px = 3;
    int plateau_width_px = 3;        ///< samples averaged for each plateau level
    double noise_sigma_gl = 0.0;     ///< image noise; 0 = measure it on each image
    /// A transition whose 25 % and 75 % crossings lie unequally far from its midpoint (by more
    /// than this) holds a second step; its edge is then located by the gradient peak.
    double max_asymmetry_px = 0.35;
  };

  StripeEdgeDetector() = default;
  explicit StripeEdgeDetector(const Params& params);
  const Params& params() const { return params_; }

  /// Detects edges in a CV_8UC1 or CV_16UC1 image into `edges` (reallocated only when the size
  /// changes). Throws ImageError for other types or an empty image.
  void detect(const cv::Mat& image, StripeEdges& edges) const;
  /// Detects edges in one row only, for an image of the given noise; returns the count.
  int detectRow(const cv::Mat& image, int row, StripeEdge* out, int capacity, double noise_sigma_gl) const;

  /// Robust image noise sigma in grey levels (8-bit scale): median absolute second difference down
  /// the columns at 16 rows. The stripes run down the image, so even 8 px stripes do not move
  /// it (differences along the rows would be mostly edge there).
  static double estimateNoise(const cv::Mat& image);
  /// Gradient threshold used for an image of this noise (grey levels, 8-bit scale).
  double gradientThreshold(double noise_sigma_gl) const;

 private:
  Params params_;
};

/// Sizes `v` to one entry per edge slot of `edges` (rows x capacity, the flat index
/// `row * capacity + i` the matchers use) and sets the entries of the edges that exist to `value`.
/// Slots past a row's count are no edge and are left as they are: a row holds ~10 edges in its
/// capacity of width / 2, so a per-frame reset of every slot would write ~30x more.
template <typename T>
void resetPerEdge(std::vector<T>& v, const StripeEdges& edges, const T& value) {
  v.resize(static_cast<size_t>(edges.rows()) * edges.capacity());
  for (int r = 0; r < edges.rows(); ++r) {
    const auto first = v.begin() + static_cast<std::ptrdiff_t>(r) * edges.capacity();
    std::fill(first, first + edges.count(r), value);
  }
}

}  // namespace moire_pcl
