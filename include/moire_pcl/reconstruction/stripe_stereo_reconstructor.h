#pragma once
/// \file Cameras-only stripe stereo: a rig whose projector is not calibrated (or a projector that
/// cannot be modelled). Correspondence uses what the two images alone give: the edge type
/// (rising/falling), the disparity window of the working depth range, the paper's intensity
/// check, the order along the row (C2) and continuity with the neighbouring edges. Stripes repeat,
/// so a window wider than one stripe period holds several candidates of the same type. Anchors
/// are pairs that are each other's only candidate (a left-right check); an ambiguous edge is
/// resolved only when its resolved neighbours along the row agree on the candidate that continues
/// their disparity (within a quarter stripe period), otherwise it is left out and counted. Depth
/// is eq. (4), z = T f / d.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/reconstruction/edge_match.h"

#include <pcl/point_cloud.h>

#include <string>
#include <vector>

namespace moire_pcl {

class StripeStereoReconstructor {
 public:
  struct Params {
    double min_depth_mm = 150.0;   ///< working range, gives the disparity window
    double max_depth_mm = 3000.0;
    double max_level_ratio = 1.5;  ///< bright level and contrast of partners agree within this
    int max_candidates = 8;        ///< more same-type candidates than this: ambiguous at once
    /// Rows above and below whose matches a match must agree with (disparity within half a
    /// stripe period of their median); 0 disables the check.
    int continuity_rows = 3;
    bool organized = true;
    std::string frame_id = "moire_left";
    StripeEdgeDetector::Params edges;
    StereoRectification::Params rectification;
  };

  struct Stats {
    size_t left_edges = 0, right_edges = 0, matched = 0;
    size_t ambiguous = 0;      ///< several candidates and no unambiguous neighbour evidence
    size_t no_candidate = 0;   ///< nothing of the same type in the window
    size_t conflicts = 0;      ///< dropped by uniqueness, ordering or continuity
  };

  class Workspace {
   public:
    const StripeEdges& leftEdges() const { return left_edges_; }
    const StripeEdges& rightEdges() const { return right_edges_; }
    const std::vector<EdgeMatch>& matches() const { return matches_; }
    const Stats& stats() const { return stats_; }

   private:
    friend class StripeStereoReconstructor;
    cv::Mat left_, right_;
    StripeEdges left_edges_, right_edges_;
    std::vector<EdgeMatch> row_matches_;
    std::vector<int> row_count_;
    std::vector<Stats> row_stats_;
    std::vector<EdgeMatch> matches_;
    Stats stats_;
    std::vector<size_t> row_begin_;  // continuity check
    std::vector<char> drop_;
    std::vector<float> disparities_;
  };

  /// Uses the rig's cameras only (any projector model is ignored). Throws RigError / ParameterError.
  explicit StripeStereoReconstructor(const StereoMoireRig& rig);
  StripeStereoReconstructor(const StereoMoireRig& rig, const Params& params);

  const Params& params() const { return params_; }
  const StereoRectification& rectification() const { return rect_; }
  cv::Size outputSize() const { return rect_.imageSize(); }
  /// Disparity window (x_L - x_R, pixels, rectified) of the working range.
  double minDisparity() const { return d_min_; }
  double maxDisparity() const { return d_max_; }

  void match(const cv::Mat& left, const cv::Mat& right, Workspace& ws) const;
  /// Instantiated for pcl::PointXYZ and pcl::PointXYZI (see StereoMoireReconstructor).
  template <typename PointT>
  void reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const;

 private:
  void matchRow(int v, Workspace& ws) const;
  size_t enforceContinuity(Workspace& ws) const;

  StereoMoireRig rig_;
  Params params_;
  StereoRectification rect_;
  double d_min_ = 0, d_max_ = 0, dcx_ = 0;
};

}  // namespace moire_pcl
