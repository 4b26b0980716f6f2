#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/reconstruction/impl/stereo_reconstructor.hpp"
#include "moire_pcl/reconstruction/phase_stereo_reconstructor.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"
#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"

#include <pcl/point_types.h>

namespace moire_pcl {

void ReconstructionParams::validate() const {
  if (!(min_depth_mm > 0) || !(max_depth_mm > min_depth_mm))
    throw ParameterError("working range must satisfy 0 < min_depth_mm < max_depth_mm");
  if (!(max_level_ratio >= 1)) throw ParameterError("max_level_ratio must be >= 1");
  curves.validate();
}

std::string toString(DepthMode m) {
  switch (m) {
    case DepthMode::Fused: return "fused";
    case DepthMode::Projector: return "projector";
    case DepthMode::Stereo: return "stereo";
  }
  return "?";
}

DepthMode depthModeFromString(const std::string& s) {
  if (s == "fused") return DepthMode::Fused;
  if (s == "projector") return DepthMode::Projector;
  if (s == "stereo") return DepthMode::Stereo;
  throw ParameterError("depth mode must be 'fused', 'projector' or 'stereo', got '" + s + "'");
}

StereoReconstructor::StereoReconstructor(const StereoMoireRig& rig, const ReconstructionParams& params) : rig_(rig) {
  params.validate();
  rig_.validate();
  rect_ = StereoRectification(rig_, params.rectification);
  tri_ = Triangulation(rect_);
}

void StereoReconstructor::requireStripePattern(const StereoMoireRig& rig) {
  if (rig.hasProjector() && rig.projector().pattern().type == PatternType::Sinusoid)
    throw RigError("pattern_type", "a sinusoid pattern has no stripe edges; single-shot reconstruction needs "
                                   "pattern_type: stripes (phase-shift frames are not reconstructed yet)");
}

StereoReconstructor::Ptr StereoReconstructor::create(const StereoMoireRig& rig, const Params& params) {
  // A sinusoid projector: dense phase-shift stereo (stripe stereo on its images would report
  // garbage).
  const ReconstructionParams& common = params;
  if (rig.hasProjector() && rig.projector().pattern().type == PatternType::Sinusoid)
    return std::make_shared<PhaseStereoReconstructor>(rig, PhaseStereoReconstructor::Params(common, params.phase));
  if (rig.lightPlanes().empty())
    return std::make_shared<StripeStereoReconstructor>(rig, StripeStereoReconstructor::Params(common, params.stripe_stereo));
  return std::make_shared<StereoMoireReconstructor>(rig, StereoMoireReconstructor::Params(common, params.stereo_moire));
}

void StereoReconstructor::compute(const StereoFrame& frame, Workspace& ws) const {
  ws.header_ = headerOf(frame);
  computeFrame(frame, ws);
}

template void StereoReconstructor::toCloud<pcl::PointXYZ>(const Workspace&, pcl::PointCloud<pcl::PointXYZ>&) const;
template void StereoReconstructor::toCloud<pcl::PointXYZI>(const Workspace&, pcl::PointCloud<pcl::PointXYZI>&) const;
template void StereoReconstructor::reconstruct<pcl::PointXYZ>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZ>&,
                                                              Workspace&) const;
template void StereoReconstructor::reconstruct<pcl::PointXYZI>(const StereoFrame&, pcl::PointCloud<pcl::PointXYZI>&,
                                                               Workspace&) const;

}  // namespace moire_pcl
