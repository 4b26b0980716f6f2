#pragma once
/// \file The virtual rig as a frame source, with motion: the rig can move along a path (its pose
/// per frame goes into the frame, and so into the cloud's sensor pose), and objects can move.
#include "moire_pcl/io/frame_source.h"
#include "moire_pcl/simulation/scene.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <Eigen/Geometry>

#include <functional>
#include <map>
#include <memory>

namespace moire_pcl {

class SimulatedSource : public FrameSource {
 public:
  /// A pose as a function of time (seconds since the first frame).
  using PoseAt = std::function<Eigen::Isometry3d(double t_s)>;
  struct Params {
    std::size_t frames = 0;              ///< frames to produce; 0 = endless
    double fps = 30.0;                   ///< the virtual clock: frame i is stamped i / fps
    std::uint64_t start_stamp_us = 0;    ///< stamp of frame 0
  };

  /// `world` holds the scene in world coordinates; with no rig path the world frame is the
  /// left-camera frame of frame 0.
  SimulatedSource(const StereoMoireRig& rig, const Scene& world, const ImagingParams& imaging);
  SimulatedSource(const StereoMoireRig& rig, const Scene& world, const ImagingParams& imaging, const Params& params);

  /// World pose of the left camera over time (X_world = pose * X_left).
  void setRigPath(PoseAt world_from_left) {
    rig_path_ = std::move(world_from_left);
    static_rig_.reset();
  }
  /// Motion of one object: X_world = pose(t) * X_object (X_object = its world position at t = 0).
  void setObjectMotion(const std::string& object, PoseAt pose);

  bool grab(StereoFrame& frame) override;
  const StereoMoireRig& rig() const override { return rig_; }
  std::string name() const override { return "SimulatedSource"; }
  std::size_t size() const override { return params_.frames; }
  bool rewind() override {
    next_ = 0;
    return true;
  }

  double timeOf(std::size_t frame) const { return frame / params_.fps; }
  Eigen::Isometry3d rigPose(std::size_t frame) const;
  /// The world scene at the time of `frame` (moving objects moved), in world coordinates.
  Scene worldAt(std::size_t frame) const;
  /// The scene as the rig sees it at `frame` (left-camera coordinates): its ground truth.
  Scene sceneInRigFrame(std::size_t frame) const;
  const ImagingParams& imaging() const { return imaging_; }

 private:
  StereoMoireRig rig_;
  Scene world_;
  ImagingParams imaging_;
  Params params_;
  PoseAt rig_path_;
  std::map<std::string, PoseAt> motion_;
  std::size_t next_ = 0;
  // Without a rig path or moving objects every frame sees the same scene: one VirtualRig renders
  // it once and each frame draws only its noise.
  std::shared_ptr<VirtualRig> static_rig_;
};

/// A small world for mapping demos: a floor 150 mm below the cameras, a wall 700 mm ahead, two
/// boxes and a pole standing in front of it, and a path along which the rig slides 500 mm
/// sideways past them in `frames` frames.
struct MappingDemo {
  StereoMoireRig rig;
  Scene world;
  SimulatedSource::PoseAt path;
  ImagingParams imaging;
};
MappingDemo makeMappingDemo(std::size_t frames = 12);

}  // namespace moire_pcl
