#include "moire_pcl/simulation/paper_scenes.h"

#include "moire_pcl/common/exceptions.h"

#include <cmath>
#include <memory>
#include <sstream>

namespace moire_pcl {

StereoMoireRig makeSeedRig(const SeedRigParams& p) {
  if (!(p.baseline_mm > 0) || !(p.reference_distance_mm > 0) || !(p.fringe_width_mm > 0) || !(p.focal_px > 0) ||
      p.image_width <= 0 || p.image_height <= 0)
    throw ParameterError("seed rig: baseline, reference distance, fringe width, focal length and image size must be positive");
  Eigen::Matrix3d K;
  K << p.focal_px, 0, (p.image_width - 1) / 2.0, 0, p.focal_px, (p.image_height - 1) / 2.0, 0, 0, 1;
  const cv::Size size(p.image_width, p.image_height);
  StereoMoireRig rig(CameraModel(K, p.distortion, size), CameraModel(K, p.distortion, size),
                     Eigen::Matrix3d::Identity(), Eigen::Vector3d(-p.baseline_mm, 0, 0));

  // Projector: centre to the side, optical axis parallel to the cameras' (turned by
  // projector_yaw_deg if asked), principal point shifted (an off-axis projector, like a DLP's lens
  // shift) so that its image is centred on the reference plane in front of the rig. With parallel
  // axes the surfaces of equal fringe phase are planes parallel to the reference plane, as in
  // classic projection moire: one fringe order is a fixed step in 1/z, so plain moire wraps a
  // step by the same amount everywhere on a face.
  const Eigen::Vector3d C(p.projector_offset_mm, 0, p.projector_depth_mm);
  const double yaw = p.projector_yaw_deg * M_PI / 180.0;
  Eigen::Matrix3d R_pl;  // projector axes in the left frame (rotation about the camera y axis)
  R_pl << std::cos(yaw), 0, std::sin(yaw), 0, 1, 0, -std::sin(yaw), 0, std::cos(yaw);
  const Eigen::Vector3d A(0.5 * p.baseline_mm, 0, p.reference_distance_mm);
  const Eigen::Vector3d Ap = R_pl.transpose() * (A - C);  // aim point in the projector frame
  Eigen::Matrix3d Kp;
  Kp << p.projector_focal_px, 0, (p.projector_width - 1) / 2.0 - p.projector_focal_px * Ap.x() / Ap.z(), 0,
      p.projector_focal_px, (p.projector_height - 1) / 2.0 - p.projector_focal_px * Ap.y() / Ap.z(), 0, 0, 1;
  FringePattern pattern;
  pattern.type = p.pattern;
  pattern.duty = p.duty;
  pattern.steps = p.steps;
  ProjectorModel probe(Kp, R_pl.transpose(), -R_pl.transpose() * C, p.projector_width, p.projector_height, pattern);
  // Period: fringe width on the reference plane at the aim point, from du/dX there.
  Eigen::Vector2d u0, u1, ua;
  const double h = 1.0;
  probe.project(A - Eigen::Vector3d(h, 0, 0), u0);
  probe.project(A + Eigen::Vector3d(h, 0, 0), u1);
  probe.project(A, ua);
  const double du_dx = (u1.x() - u0.x()) / (2 * h);
  pattern.period_px = p.fringe_width_mm * std::abs(du_dx);
  double off = ua.x() - p.pattern_phase * pattern.period_px;
  off -= std::floor(off / pattern.period_px) * pattern.period_px;
  pattern.offset_px = off;
  rig.setProjector(ProjectorModel(Kp, R_pl.transpose(), -R_pl.transpose() * C, p.projector_width,
                                  p.projector_height, pattern));
  rig.setReferencePlane(Eigen::Vector4d(0, 0, -1, p.reference_distance_mm));
  rig.validate();
  return rig;
}

std::vector<std::string> paperSceneNames() {
  return {"paper-plane", "paper-env1", "paper-env2", "paper-env3", "paper-cylinder"};
}

std::string describePaperScenes() {
  return "  paper-plane     flat plane facing the rig (distance: --plane-distance, default 550 mm; Fig. 8)\n"
         "  paper-env1      box 80 x 210 x 50 mm standing on the reference plane (object 1, thickness 50)\n"
         "  paper-env2      box 222 x 400 x 80 mm, front face 140 mm in front of the reference plane (object 2)\n"
         "  paper-env3      curved object: cylinder of radius 95 mm against the reference plane (object 3)\n"
         "  paper-cylinder  cylinder of diameter 70 mm, 60 mm in front of the reference plane (Tables II, III)\n";
}

SimulatedSetup makePaperScene(const std::string& name, const PaperSceneParams& p) {
  SimulatedSetup s;
  s.name = name;
  s.rig = makeSeedRig(p.rig);
  s.imaging = p.imaging;
  const double zr = p.rig.reference_distance_mm;
  const double xc = 0.5 * p.rig.baseline_mm;  // centre of the rig
  const auto reference = std::make_shared<PlaneShape>(Eigen::Vector4d(0, 0, -1, zr));
  s.reference_scene.add("reference", reference, p.plane_albedo);
  std::ostringstream d;

  if (name == "paper-plane") {
    if (!(p.plane_distance_mm > 0)) throw SceneError("paper-plane: distance must be positive");
    s.scene.add("plane", std::make_shared<PlaneShape>(Eigen::Vector4d(0, 0, -1, p.plane_distance_mm)), p.plane_albedo);
    d << "flat plane at " << p.plane_distance_mm << " mm";
  } else if (name == "paper-env1") {
    s.scene.add("reference", reference, p.plane_albedo);
    s.scene.add("box", std::make_shared<BoxShape>(Eigen::Vector3d(xc, 0, zr - 25), Eigen::Vector3d(80, 210, 50)),
                p.object_albedo);
    d << "box 80x210x50 mm on the reference plane (" << zr << " mm)";
  } else if (name == "paper-env2") {
    s.scene.add("reference", reference, p.plane_albedo);
    s.scene.add("box", std::make_shared<BoxShape>(Eigen::Vector3d(xc, 0, zr - 60 - 40), Eigen::Vector3d(222, 400, 80)),
                p.object_albedo);
    d << "box 222x400x80 mm, front face 140 mm in front of the reference plane (" << zr << " mm)";
  } else if (name == "paper-env3") {
    s.scene.add("reference", reference, p.plane_albedo);
    s.scene.add("curved", std::make_shared<CylinderShape>(Eigen::Vector3d(xc, -400, zr - 95), Eigen::Vector3d::UnitY(), 95.0, 800.0),
                p.object_albedo);
    d << "cylinder of radius 95 mm touching the reference plane (" << zr << " mm)";
  } else if (name == "paper-cylinder") {
    s.scene.add("reference", reference, p.plane_albedo);
    s.scene.add("cylinder", std::make_shared<CylinderShape>(Eigen::Vector3d(xc, -400, zr - 60 - 35), Eigen::Vector3d::UnitY(), 35.0, 800.0),
                p.object_albedo);
    d << "cylinder of diameter 70 mm, 60 mm in front of the reference plane (" << zr << " mm)";
  } else {
    throw SceneError("unknown scene '" + name + "'; built-in scenes are:\n" + describePaperScenes());
  }
  s.description = d.str();
  return s;
}

}  // namespace moire_pcl
