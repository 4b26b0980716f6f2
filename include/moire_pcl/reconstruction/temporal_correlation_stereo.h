#pragma once
/// \file Dense stereo from a temporal sequence of changing patterns (space-time stereo: Davis,
/// Ramamoorthi & Rusinkiewicz 2003; Zhang, Curless & Seitz 2003). Each rectified left pixel's
/// intensity over the N frames is correlated (zero-mean normalised cross-correlation) with the
/// right pixels of its row inside the disparity window of the working range; the best match,
/// when it is high and clearly above any other, gives the disparity, refined to sub-pixel by a
/// parabola through its neighbours. With enough frames no stripe repeats in time, so there is no
/// 2π ambiguity: this is the reference a single frame of the same sequence is checked against.
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <opencv2/core.hpp>

#include <vector>

namespace moire_pcl {

class TemporalCorrelationStereo {
 public:
  struct Params {
    double min_depth_mm = 300, max_depth_mm = 2000;  ///< the disparity window searched
    double min_ncc = 0.9;         ///< correlation the best match needs
    /// ... and by how much it must beat the best match more than a pixel away from it.
    double min_ncc_margin = 0.05;
    /// Pixels whose intensity varies less than this over the sequence (grey levels, standard
    /// deviation) in either view carry no pattern: unlit, shadowed or saturated.
    double min_std_gl = 4.0;
    StereoRectification::Params rectification;
    /// ParameterError unless 0 < min_depth_mm < max_depth_mm, min_ncc in (0, 1],
    /// min_ncc_margin >= 0 and min_std_gl >= 0.
    void validate() const;
  };

  /// Throws RigError / ParameterError.
  TemporalCorrelationStereo(const StereoMoireRig& rig, const Params& params);

  /// Disparity x_L - x_R (CV_32F on the rectified left grid, NaN where unknown) from N >= 3
  /// frames per camera (8- or 16-bit, the rig's size; 16-bit levels are read on the 8-bit
  /// scale). Throws ImageError for unequal counts, sizes or depths.
  cv::Mat disparity(const std::vector<cv::Mat>& left, const std::vector<cv::Mat>& right) const;

  double minDisparity() const { return d_min_; }
  double maxDisparity() const { return d_max_; }
  const StereoRectification& rectification() const { return rect_; }

 private:
  Params params_;
  StereoRectification rect_;
  double d_min_ = 0, d_max_ = 0;
};

}  // namespace moire_pcl
