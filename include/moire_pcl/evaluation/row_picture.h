#pragma once
/// \file A picture of one image row's fringe-order assignment (docs/architecture.md): what the
/// stereo-moire reconstruction weighed for each right edge of the row, and what it kept.
///
/// Two panels, one above the other. Each shows a band of the rectified right image around the
/// row (top) and of the left image (bottom), magnified, with every right edge joined to left
/// positions across the gap between them:
///   - *before*: each right edge to the left edge of every candidate light plane (the planes its
///     ray meets inside the working range whose predicted left position a left edge of the same
///     type explains): several per edge where orders alias a stripe period apart;
///   - *after*: each kept correspondence (green; red where the ground truth, when given, calls
///     it wrong), and a grey mark on each right edge left out (ambiguous, unexplained, a row
///     rejector).
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"

#include <opencv2/core.hpp>

namespace moire_pcl {

struct RowPictureParams {
  int row = 0;           ///< image row (rectified)
  int x_begin = 0;       ///< columns drawn: [x_begin, x_end); x_end <= 0 means the image's width
  int x_end = 0;
  int scale = 3;         ///< magnification of the image bands
  int band_rows = 9;     ///< image rows shown around `row` in each band
  /// The left band shows columns [x_begin + shift, x_end + shift): by default shift is the row's
  /// median disparity of the kept matches (correspondences then run nearly straight down).
  bool auto_left_shift = true;
  int left_shift = 0;    ///< the shift when auto_left_shift is off (clamped to the image)
  /// With a ground truth: a kept match is wrong when its correspondence is, or its projector
  /// column is more than a quarter of this period from the truth's (the family's judge); 0 judges
  /// correspondences only.
  double period_px = 0;
};

/// Draws the picture for the frame `ws` last held (after StereoMoireReconstructor::compute()).
/// `truth` may be null (no judging). Throws ParameterError for a row or column range outside the
/// image.
cv::Mat drawRowAssignment(const StereoMoireReconstructor& rec, const StereoMoireReconstructor::Workspace& ws,
                          const RowPictureParams& params, const GroundTruthEvaluator* truth = nullptr);

}  // namespace moire_pcl
