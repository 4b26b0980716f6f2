#pragma once
/// \file One entry point for single-shot stripe frames, whatever the rig knows: the stereo-moire
/// reconstruction when the rig has light planes (a calibrated projector), cameras-only stripe
/// stereo when it has none. The grabber and the apps use it, so a rig file without a projector
/// works everywhere a calibrated one does.
///
///   moire_pcl::SingleShotReconstructor rec(rig);
///   moire_pcl::SingleShotReconstructor::Workspace ws;   // one per thread, reused per frame
///   pcl::PointCloud<pcl::PointXYZ> cloud;
///   rec.reconstruct(frame, cloud, ws);                  // organized, metres, header set
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"
#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"

#include <optional>
#include <string>
#include <vector>

namespace moire_pcl {

class SingleShotReconstructor {
 public:
  enum class Method {
    Auto,          ///< stereo-moire if the rig has light planes, stripe stereo otherwise
    StereoMoire,   ///< the seed's reconstruction (needs light planes)
    StripeStereo,  ///< cameras only, eq. (4) depth
  };
  struct Params {
    Method method = Method::Auto;
    StereoMoireReconstructor::Params stereo_moire;
    StripeStereoReconstructor::Params stripe_stereo;
  };

  /// Buffers of one stream (keep one per thread); after a call, that frame's matches.
  class Workspace {
   public:
    const std::vector<EdgeMatch>& matches() const;
    /// One line of what happened to the edges of the last frame.
    std::string summary() const;
    const StereoMoireReconstructor::Workspace& stereoMoire() const { return stereo_moire_; }
    const StripeStereoReconstructor::Workspace& stripeStereo() const { return stripe_stereo_; }

   private:
    friend class SingleShotReconstructor;
    Method method_ = Method::Auto;  // of the last frame
    StereoMoireReconstructor::Workspace stereo_moire_;
    StripeStereoReconstructor::Workspace stripe_stereo_;
  };

  /// Throws RigError when the method cannot run on the rig (StereoMoire without light planes, or
  /// a sinusoid pattern, which has no stripe edges), ParameterError for bad parameters.
  explicit SingleShotReconstructor(const StereoMoireRig& rig);
  SingleShotReconstructor(const StereoMoireRig& rig, const Params& params);

  /// The method chosen (never Auto).
  Method method() const { return method_; }
  /// "stereo-moire (fused depth)" or "stripe stereo (eq. 4 depth)".
  std::string methodName() const;
  const StereoRectification& rectification() const;
  cv::Size outputSize() const { return rectification().imageSize(); }
  bool organized() const;
  const std::string& frameId() const;
  /// The underlying reconstructor of the chosen method; null for the other.
  const StereoMoireReconstructor* stereoMoire() const { return stereo_moire_ ? &*stereo_moire_ : nullptr; }
  const StripeStereoReconstructor* stripeStereo() const { return stripe_stereo_ ? &*stripe_stereo_ : nullptr; }

  /// Matches of one image pair into the workspace (ImageError for unusable images).
  void match(const cv::Mat& left, const cv::Mat& right, Workspace& ws) const;
  /// Full reconstruction of a one-image-per-camera frame into a cloud (see the two methods'
  /// reconstruct()); instantiated for pcl::PointXYZ and pcl::PointXYZI.
  template <typename PointT>
  void reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const;

 private:
  Method method_;
  std::optional<StereoMoireReconstructor> stereo_moire_;
  std::optional<StripeStereoReconstructor> stripe_stereo_;
};

}  // namespace moire_pcl
