#pragma once
/// \file Agreement of reconstructed edges with a dense reference disparity map (e.g. a full
/// Gray-code decode of the same scene): the check for real data, where no ground truth exists.
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/reconstruction/edge_match.h"

#include <opencv2/core.hpp>

#include <vector>

namespace moire_pcl {

struct DisparityAgreement {
  size_t matches = 0;       ///< edges given
  size_t compared = 0;      ///< of those, with a reference disparity at their pixel
  size_t within_1px = 0;    ///< |d - d_ref| <= 1 px
  size_t order_errors = 0;  ///< |d - d_ref| > order_error_px: a whole stripe off
  double median_abs_px = 0, mean_px = 0;
  double withinRatio() const { return compared ? double(within_1px) / compared : 0.0; }
};

/// `disparity`: CV_32F, x_L - x_R on the rectified left grid (negative where the two cameras' cx
/// differ enough), NaN where unknown; the
/// edge's reference is interpolated linearly between the two pixels around x_left. Throws
/// ImageError for another type, ParameterError for order_error_px <= 0.
DisparityAgreement compareWithDisparity(const std::vector<EdgeMatch>& matches, const cv::Mat& disparity,
                                        double order_error_px = 5.0);

/// Coverage on real data: of the edges the reference shows both cameras see (a left edge whose
/// reference partner, x_L - d_ref at its pixel, is a right edge of its type within 1 px), how
/// many a reconstruction matched (their right edge is among `matches`, right or wrong).
struct VisibleEdgeCoverage {
  size_t visible = 0, found = 0;
  double ratio() const { return visible ? double(found) / visible : 0.0; }
};
VisibleEdgeCoverage visibleEdgeCoverage(const StripeEdges& left, const StripeEdges& right,
                                        const std::vector<EdgeMatch>& matches, const cv::Mat& disparity);

}  // namespace moire_pcl
