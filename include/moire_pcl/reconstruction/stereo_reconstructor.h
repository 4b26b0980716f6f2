#pragma once
/// \file One interface for every stereo reconstruction method, after OpenCV structured_light
/// (`Params` + `create()`) and PCL's registration stages. The rig picks the method:
///   - calibrated light planes (a pinhole stripe projector, or `light_planes`): stereo-moire
///     (StereoMoireReconstructor);
///   - cameras only: cameras-only stripe stereo (StripeStereoReconstructor);
///   - a sinusoid projector: dense N-step phase-shift stereo (PhaseStereoReconstructor).
///
///   auto rec = moire_pcl::StereoReconstructor::create(rig, params);
///   auto ws = rec->createWorkspace();           // one per thread, reused frame after frame
///   rec->compute(frame, *ws);                   // the whole frame (N images per camera)
///   pcl::PointCloud<pcl::PointXYZ> cloud;
///   rec->toCloud(*ws, cloud);                   // organized, metres, header from the frame
///
/// Nothing outside this class switches on the method: callers use compute(), toCloud() and the
/// accessors below. Processing is const and re-entrant; nothing is allocated per frame once a
/// workspace has seen one frame of the size.
#include "moire_pcl/common/precompile.h"
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/reconstruction/edge_match.h"
#include "moire_pcl/reconstruction/reconstruction_params.h"
#include "moire_pcl/reconstruction/triangulation.h"

#include <pcl/point_cloud.h>

#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace moire_pcl {

class StereoReconstructor {
 public:
  using Ptr = std::shared_ptr<StereoReconstructor>;
  using ConstPtr = std::shared_ptr<const StereoReconstructor>;

  /// The common part once, and each method's own part; create() uses the chosen method's.
  struct Params : ReconstructionParams {
    StereoMoireParams stereo_moire;
    StripeStereoParams stripe_stereo;
    PhaseStereoParams phase;
  };

  /// Buffers of one reconstruction stream (one per thread; get one from createWorkspace()).
  /// After compute(), that frame's rectified images, edges, matches and statistics.
  class Workspace {
   public:
    virtual ~Workspace() = default;
    const StripeEdges& leftEdges() const { return left_edges_; }
    const StripeEdges& rightEdges() const { return right_edges_; }
    const std::vector<EdgeMatch>& matches() const { return matches_; }
    /// The statistics every method keeps (each method's workspace returns its own Stats).
    virtual const ReconstructionStats& stats() const = 0;
    /// Rectified images of the last frame (the inputs themselves on a row-aligned rig).
    const cv::Mat& rectifiedLeft() const { return left_; }
    const cv::Mat& rectifiedRight() const { return right_; }
    /// Stamp, sequence number and sensor pose of the last frame (for its cloud's header).
    const FrameHeader& header() const { return header_; }

   protected:
    friend class StereoReconstructor;
    cv::Mat left_, right_;
    StripeEdges left_edges_, right_edges_;
    std::vector<EdgeMatch> matches_;
    FrameHeader header_;
  };

  /// The method the rig calls for, with the common params and that method's own. Throws
  /// RigError for a rig the method cannot use, ParameterError for bad parameters.
  static Ptr create(const StereoMoireRig& rig, const Params& params = Params());

  virtual ~StereoReconstructor() = default;

  /// A workspace of this method.
  virtual std::unique_ptr<Workspace> createWorkspace() const = 0;

  /// Reconstructs one frame into `ws`: the whole frame is handed to the method (the stripe
  /// methods need one image per camera and throw ImageError otherwise; images must be 8- or
  /// 16-bit grayscale of the rig's size). ParameterError when `ws` is another method's.
  void compute(const StereoFrame& frame, Workspace& ws) const;

  /// The workspace's matches as a PCL cloud in metres: organized on the rectified left grid
  /// (NaN where there is no point, is_dense = false) or only valid points when !organized();
  /// header stamp/seq/frame_id and sensor pose from the frame. Instantiated for pcl::PointXYZ
  /// and pcl::PointXYZI (intensity = the left edge's bright level).
  template <typename PointT>
  void toCloud(const Workspace& ws, pcl::PointCloud<PointT>& cloud) const;
  /// compute() then toCloud().
  template <typename PointT>
  void reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const;

  /// E.g. "stereo-moire (fused depth)", "stripe stereo (eq. 4 depth)".
  virtual std::string methodName() const = 0;
  /// One line of what happened to the edges of the frame in `ws`.
  virtual std::string summary(const Workspace& ws) const = 0;
  /// What the working range gives the search, when the method has something to say (stripe
  /// stereo: its disparity window); empty otherwise.
  virtual std::string searchSummary() const { return {}; }

  const StereoMoireRig& rig() const { return rig_; }
  const StereoRectification& rectification() const { return rect_; }
  const Triangulation& triangulation() const { return tri_; }
  /// Size of the organized output (the rectified left image).
  cv::Size outputSize() const { return rect_.imageSize(); }
  /// The common part of the method's params.
  virtual const ReconstructionParams& reconstructionParams() const = 0;
  bool organized() const { return reconstructionParams().organized; }
  const std::string& frameId() const { return reconstructionParams().frame_id; }

 protected:
  /// Validates the common params and the rig, and rectifies once.
  StereoReconstructor(const StereoMoireRig& rig, const ReconstructionParams& params);
  StereoReconstructor(const StereoReconstructor&) = default;
  StereoReconstructor& operator=(const StereoReconstructor&) = default;

  /// The method's work on one frame (compute() has recorded its header).
  virtual void computeFrame(const StereoFrame& frame, Workspace& ws) const = 0;
  /// The workspace as the method's own type, ParameterError if it is another method's.
  template <typename W>
  static W& own(Workspace& ws, const char* method) {
    W* w = dynamic_cast<W*>(&ws);
    if (!w) throw ParameterError(std::string("the workspace passed to the ") + method + " is another method's");
    return *w;
  }
  /// RigError for a sinusoid projector: it has no stripe edges.
  static void requireStripePattern(const StereoMoireRig& rig);

  StereoMoireRig rig_;
  StereoRectification rect_;
  Triangulation tri_;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/reconstruction/impl/stereo_reconstructor.hpp"
#endif
