#pragma once
/// \file The seed paper's rig and experiments as built-in virtual scenes.
///
/// The seed rig (Section IV.A): two parallel cameras 13 mm apart, world frame at the left
/// camera, reference plane 550 mm in front. The paper does not give the projector's position.
/// We place it 262 mm to the right of the left camera with its optical axis parallel to the
/// cameras' and its image shifted onto the reference plane in front of the rig (an off-axis
/// projector). Then one fringe order is a fixed step in 1/z of P / (z_ref b), and with 70 mm
/// fringes, 70 / (550 * 262) = 4.86e-4 per mm: the 140 mm step of environment 2 (front face at
/// 410 mm, 1/410 - 1/550 = 6.21e-4) is 1.28 orders, which plain moire (N = 0) reads as the
/// remaining 0.28 order, 1/z = 1/550 + 1.35e-4, z = 512 mm: 38 mm, the seed's reading.
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/simulation/scene.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <string>
#include <vector>

namespace moire_pcl {

/// Parameters of the seed rig; the defaults are the paper's set-up.
struct SeedRigParams {
  double baseline_mm = 13.0;             ///< camera distance (Table III sweeps 7..25)
  double reference_distance_mm = 550.0;  ///< reference plane z
  double fringe_width_mm = 70.0;         ///< stripe period on the reference plane (Table II: 40..130)
  double projector_offset_mm = 262.0;    ///< projector centre x in the left-camera frame
  double projector_depth_mm = 0.0;       ///< projector centre z (negative = behind the cameras)
  double projector_yaw_deg = 0.0;        ///< turn of the projector axis about y (0 = parallel)
  int image_width = 640, image_height = 480;
  double focal_px = 800.0;
  int projector_width = 1024, projector_height = 768;
  double projector_focal_px = 700.0;     ///< wide enough to light the whole view from 350 mm
  PatternType pattern = PatternType::Stripes;
  double duty = 0.5;
  int steps = 4;                         ///< phase steps for sinusoid patterns
  double pattern_phase = 0.3;            ///< offset of the first rising edge, in periods
  std::vector<double> distortion;        ///< optional lens distortion for both cameras
};

/// Builds the seed rig: R = I, T = (-baseline, 0, 0), projector aimed at the reference plane,
/// period chosen so that the fringe width on the reference plane (at the aim point) is
/// `fringe_width_mm`. The rig carries the reference plane.
StereoMoireRig makeSeedRig(const SeedRigParams& params = {});

/// Everything a built-in scene needs: the rig, the scene, the scene without objects (for the
/// plain-moire reference images), imaging parameters and a one-line description.
struct SimulatedSetup {
  std::string name;
  std::string description;
  StereoMoireRig rig;
  Scene scene;
  Scene reference_scene;
  ImagingParams imaging;
};

/// Parameters shared by the built-in scenes.
struct PaperSceneParams {
  SeedRigParams rig;
  ImagingParams imaging;
  double plane_distance_mm = 550.0;  ///< `paper-plane`: distance of the flat plane
  double object_albedo = 0.7;
  double plane_albedo = 0.8;
};

/// Names of the built-in scenes: paper-plane, paper-env1, paper-env2, paper-env3,
/// paper-cylinder.
std::vector<std::string> paperSceneNames();
/// One line per scene saying what it holds.
std::string describePaperScenes();
/// Builds a built-in scene; throws SceneError for an unknown name.
SimulatedSetup makePaperScene(const std::string& name, const PaperSceneParams& params = {});

}  // namespace moire_pcl
