#include "moire_pcl/reconstruction/single_shot_reconstructor.h"

#include "moire_pcl/common/exceptions.h"

#include <sstream>

namespace moire_pcl {

namespace {
using Method = SingleShotReconstructor::Method;

Method choose(const StereoMoireRig& rig, Method wanted) {
  // A sinusoid projector has light planes of no use and no edges: stripe stereo on its images
  // would report garbage, so it is refused here whatever was asked.
  if (rig.hasProjector() && rig.projector().pattern().type == PatternType::Sinusoid)
    throw RigError("pattern_type", "a sinusoid pattern has no stripe edges; single-shot reconstruction needs "
                                   "pattern_type: stripes (phase-shift frames are not reconstructed yet)");
  if (wanted != Method::Auto) return wanted;
  return rig.lightPlanes().empty() ? Method::StripeStereo : Method::StereoMoire;
}
}  // namespace

SingleShotReconstructor::SingleShotReconstructor(const StereoMoireRig& rig) : SingleShotReconstructor(rig, Params()) {}

SingleShotReconstructor::SingleShotReconstructor(const StereoMoireRig& rig, const Params& params)
    : method_(choose(rig, params.method)) {
  if (method_ == Method::StereoMoire) stereo_moire_.emplace(rig, params.stereo_moire);
  else stripe_stereo_.emplace(rig, params.stripe_stereo);
}

std::string SingleShotReconstructor::methodName() const {
  if (stereo_moire_) return "stereo-moire (" + toString(stereo_moire_->params().depth) + " depth)";
  return "stripe stereo (eq. 4 depth)";
}

const StereoRectification& SingleShotReconstructor::rectification() const {
  return stereo_moire_ ? stereo_moire_->rectification() : stripe_stereo_->rectification();
}

bool SingleShotReconstructor::organized() const {
  return stereo_moire_ ? stereo_moire_->params().organized : stripe_stereo_->params().organized;
}

const std::string& SingleShotReconstructor::frameId() const {
  return stereo_moire_ ? stereo_moire_->params().frame_id : stripe_stereo_->params().frame_id;
}

void SingleShotReconstructor::match(const cv::Mat& left, const cv::Mat& right, Workspace& ws) const {
  ws.method_ = method_;
  if (stereo_moire_) stereo_moire_->match(left, right, ws.stereo_moire_);
  else stripe_stereo_->match(left, right, ws.stripe_stereo_);
}

template <typename PointT>
void SingleShotReconstructor::reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud,
                                          Workspace& ws) const {
  ws.method_ = method_;
  if (stereo_moire_) stereo_moire_->reconstruct(frame, cloud, ws.stereo_moire_);
  else stripe_stereo_->reconstruct(frame, cloud, ws.stripe_stereo_);
}

const std::vector<EdgeMatch>& SingleShotReconstructor::Workspace::matches() const {
  return method_ == Method::StripeStereo ? stripe_stereo_.matches() : stereo_moire_.matches();
}

std::string SingleShotReconstructor::Workspace::summary() const {
  std::ostringstream o;
  if (method_ == Method::StripeStereo) {
    const auto& s = stripe_stereo_.stats();
    o << "cameras only: edges " << s.left_edges << " left, " << s.right_edges << " right; matched " << s.matched
      << ", ambiguous " << s.ambiguous << ", no candidate " << s.no_candidate << ", conflicts " << s.conflicts;
  } else {
    const auto& s = stereo_moire_.stats();
    o << "edges: " << s.left_edges << " left, " << s.right_edges << " right; matched " << s.matched << ", ambiguous "
      << s.ambiguous << ", unconfirmed " << s.unconfirmed << ", out of range " << s.out_of_range
      << ", order conflicts " << s.order_conflicts << ", shared " << s.shared_conflicts << ", off-plane curves "
      << s.biased_curves << "; noise " << s.noise_left_gl << "/" << s.noise_right_gl << " gl";
  }
  return o.str();
}

template void SingleShotReconstructor::reconstruct<pcl::PointXYZ>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZ>&,
                                                                   Workspace&) const;
template void SingleShotReconstructor::reconstruct<pcl::PointXYZI>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZI>&,
                                                                    Workspace&) const;

}  // namespace moire_pcl
