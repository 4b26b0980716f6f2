#pragma once
/// \file Dense stereo from temporal Gray code: decode both rectified views (fringe/
/// GrayCodeDecoder), then match code boundaries along rows. A boundary between codes c and c+1
/// is the same projector column in both images, so its two sub-pixel positions give a disparity;
/// pixels between boundaries take the linear interpolation of their two boundaries. This is the
/// reference users with a video projector expect, and what single-shot results are checked
/// against.
#include "moire_pcl/fringe/gray_code_decoder.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <opencv2/core.hpp>

#include <vector>

namespace moire_pcl {

class GrayCodeStereo {
 public:
  struct Params {
    GrayCodeDecoder::Params decoder;
    StereoRectification::Params rectification;
    enum class Method { Boundaries, CodeCentroid } method = Method::Boundaries;
    /// Boundaries: neighbouring codes farther apart than this are not bridged.
    double max_gap_px = 60.0;
  };

  explicit GrayCodeStereo(const StereoMoireRig& rig);
  GrayCodeStereo(const StereoMoireRig& rig, const Params& params);

  /// Disparity x_L - x_R (CV_32F on the rectified left grid, NaN where unknown).
  cv::Mat disparity(const GrayCodeSequence& left, const GrayCodeSequence& right) const;
  /// Organized cloud (metres, eq. 4) of a disparity map from disparity().
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(const cv::Mat& disparity) const;
  const StereoRectification& rectification() const { return rect_; }

 private:
  GrayCodeSequence rectified(const GrayCodeSequence& s, bool left) const;
  cv::Mat centroidDisparity(const cv::Mat& cl, const cv::Mat& cr) const;
  StereoMoireRig rig_;
  Params params_;
  StereoRectification rect_;
};

}  // namespace moire_pcl
