#include "moire_pcl/simulation/simulated_source.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/simulation/paper_scenes.h"

namespace moire_pcl {

SimulatedSource::SimulatedSource(const StereoMoireRig& rig, const Scene& world, const ImagingParams& imaging)
    : SimulatedSource(rig, world, imaging, Params()) {}

SimulatedSource::SimulatedSource(const StereoMoireRig& rig, const Scene& world, const ImagingParams& imaging,
                                 const Params& params)
    : rig_(rig), world_(world), imaging_(imaging), params_(params) {
  if (!(params.fps > 0)) throw ParameterError("SimulatedSource: fps must be positive");
  VirtualRig check(rig_, world_, imaging_);  // validates the imaging parameters up front
}

void SimulatedSource::setObjectMotion(const std::string& object, PoseAt pose) {
  world_.surfaceId(object);  // throws SceneError for an unknown object
  motion_[object] = std::move(pose);
  static_rig_.reset();
}

Eigen::Isometry3d SimulatedSource::rigPose(std::size_t frame) const {
  return rig_path_ ? rig_path_(timeOf(frame)) : Eigen::Isometry3d::Identity();
}

Scene SimulatedSource::worldAt(std::size_t frame) const {
  Scene s = world_;
  const double t = timeOf(frame);
  for (const auto& [name, pose] : motion_) {
    for (size_t i = 0; i < s.objects().size(); ++i)
      if (s.objects()[i].name == name)
        s.setShape(static_cast<int>(i), std::make_shared<TransformedShape>(world_.objects()[i].shape, pose(t)));
  }
  return s;
}

Scene SimulatedSource::sceneInRigFrame(std::size_t frame) const {
  return worldAt(frame).transformed(rigPose(frame).inverse());
}

bool SimulatedSource::grab(StereoFrame& frame) {
  if (params_.frames > 0 && next_ >= params_.frames) return false;
  const std::size_t i = next_++;
  if (!rig_path_ && motion_.empty()) {
    if (!static_rig_) static_rig_ = std::make_shared<VirtualRig>(rig_, sceneInRigFrame(0), imaging_);
    frame = static_rig_->render(i);
  } else {
    frame = VirtualRig(rig_, sceneInRigFrame(i), imaging_).render(i);
  }
  frame.stamp_us = params_.start_stamp_us + static_cast<std::uint64_t>(1e6 * timeOf(i) + 0.5);
  const Eigen::Isometry3d pose = rigPose(i);
  frame.sensor_origin = Eigen::Vector4f(static_cast<float>(pose.translation().x() * 1e-3),
                                        static_cast<float>(pose.translation().y() * 1e-3),
                                        static_cast<float>(pose.translation().z() * 1e-3), 1.0f);
  frame.sensor_orientation = Eigen::Quaternionf(pose.linear().cast<float>());
  return true;
}

MappingDemo makeMappingDemo(std::size_t frames) {
  MappingDemo d;
  SeedRigParams rp;
  rp.baseline_mm = 13.0;
  rp.reference_distance_mm = 700.0;  // the wall
  rp.fringe_width_mm = 50.0;
  d.rig = makeSeedRig(rp);
  // y points down: the floor is 150 mm below the cameras; everything stands on it.
  d.world.add("wall", std::make_shared<PlaneShape>(Eigen::Vector4d(0, 0, -1, 700)), 0.8);
  d.world.add("floor", std::make_shared<PlaneShape>(Eigen::Vector4d(0, -1, 0, 150)), 0.75);
  d.world.add("box_a", std::make_shared<BoxShape>(Eigen::Vector3d(-220, 25, 600), Eigen::Vector3d(120, 250, 100)), 0.7);
  d.world.add("box_b", std::make_shared<BoxShape>(Eigen::Vector3d(250, 50, 560), Eigen::Vector3d(150, 200, 120)), 0.6);
  d.world.add("pole", std::make_shared<CylinderShape>(Eigen::Vector3d(20, -400, 520), Eigen::Vector3d::UnitY(), 40, 550), 0.7);
  const double span = 500.0, n = static_cast<double>(std::max<std::size_t>(frames, 2) - 1);
  const double fps = 30.0;
  d.path = [span, n, fps](double t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(-0.5 * span + span * std::min(1.0, t * fps / n), 0, 0);
    return T;
  };
  d.imaging.supersampling = 3;
  // Every frame of the demo is a new pose: supersample only where the image is not smooth.
  d.imaging.adaptive_tolerance_gl = 0.25;
  return d;
}

}  // namespace moire_pcl
