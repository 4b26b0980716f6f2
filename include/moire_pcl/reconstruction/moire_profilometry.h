#pragma once
/// \file Plain projection moire, the seed's baseline (Section II): one camera and the projector.
/// Each stripe edge's fringe shift against an image of the reference plane gives its depth only
/// modulo one fringe order: the method takes the smallest shift (N = 0 in eq. 2), so anything
/// farther from the reference plane than half an order is read wrapped. This class exists to
/// make that failure visible and measurable beside StereoMoireReconstructor.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/reconstruction/edge_match.h"

#include <pcl/point_cloud.h>

#include <opencv2/core.hpp>

#include <vector>

namespace moire_pcl {

class MoireProfilometry {
 public:
  struct Params {
    /// Which camera; the cloud lies on its rectified grid, its points in the left-camera frame
    /// (the world frame of CONVENTIONS.md) either way, hence one frame_id.
    bool use_right_camera = false;
    double min_depth_mm = 150.0;
    double max_depth_mm = 3000.0;
    std::string frame_id = "moire_left";
    StripeEdgeDetector::Params edges;
    StereoRectification::Params rectification;
  };

  class Workspace {
   public:
    const StripeEdges& edges() const { return edges_; }
    /// One entry per reconstructed edge; x_left holds the edge column, x_right is unused.
    const std::vector<EdgeMatch>& matches() const { return matches_; }

   private:
    friend class MoireProfilometry;
    cv::Mat image_;
    StripeEdges edges_;
    std::vector<EdgeMatch> matches_;
  };

  /// Needs a stripe projector (light planes) and the rig's reference plane.
  explicit MoireProfilometry(const StereoMoireRig& rig);
  MoireProfilometry(const StereoMoireRig& rig, const Params& params);

  /// The chosen camera's image of the bare reference plane. Each of its edges is labelled with
  /// its light plane through the known reference plane. Throws ImageError on a bad image.
  void setReference(const cv::Mat& reference);
  bool hasReference() const { return !ref_rows_.empty(); }

  void match(const cv::Mat& image, Workspace& ws) const;

  /// Organized cloud in metres on the chosen camera's rectified grid (uses frame.left or
  /// frame.right by `use_right_camera`).
  template <typename PointT>
  void reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const;

 private:
  struct RefEdge {
    float x;
    float label;  // light-plane index
  };
  StereoMoireRig rig_;
  Params params_;
  StereoRectification rect_;
  std::vector<std::vector<RefEdge>> ref_rows_;
  std::vector<Eigen::Vector4d> planes_;       // rectified
  std::vector<EdgeType> image_type_;          // per plane, as the image sees it
  Eigen::Vector4d reference_;                 // rectified reference plane
};

}  // namespace moire_pcl
