// The rig file (CONVENTIONS.md): round trips and every validation error, each naming its key.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>

using namespace moire_pcl;

namespace {

// A complete rig file, as a user would write it by hand.
const char* kRig = R"(%YAML:1.0
---
units: mm
image_width: 640
image_height: 480
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -13., 0., 0. ]
projector_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 700., 0., 840., 0., 700., 383.5, 0., 0., 1. ]
projector_R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
projector_T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -262., 0., 0. ]
projector_width: 1024
projector_height: 768
pattern_type: stripes
pattern_period: 89.1
pattern_duty: 0.5
pattern_offset: 12.
pattern_steps: 4
reference_plane: [ 0., 0., -1., 550. ]
)";

std::string withLine(const std::string& text, const std::string& key, const std::string& replacement) {
  // Replaces the whole entry of `key` (its line and any indented continuation lines).
  const std::regex re("(^|\\n)" + key + ":[^\\n]*(\\n   [^\\n]*)*");
  return std::regex_replace(text, re, replacement.empty() ? std::string("$1") : "$1" + replacement,
                            std::regex_constants::format_first_only);
}

void expectRigError(const std::string& text, const std::string& key, const std::string& fragment) {
  TempDir dir;
  const std::string path = dir.file("rig.yml");
  std::ofstream(path) << text;
  try {
    StereoMoireRig::load(path);
    FAIL() << "expected a RigError on '" << key << "'";
  } catch (const RigError& e) {
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(RigFile, HandWrittenFileLoads) {
  TempDir dir;
  std::ofstream(dir.file("rig.yml")) << kRig;
  const StereoMoireRig rig = StereoMoireRig::load(dir.file("rig.yml"));
  EXPECT_EQ(rig.left().width(), 640);
  EXPECT_DOUBLE_EQ(rig.baseline(), 13.0);
  ASSERT_TRUE(rig.hasProjector());
  EXPECT_DOUBLE_EQ(rig.projector().pattern().period_px, 89.1);
  EXPECT_NEAR(rig.projector().centre().x(), 262.0, 1e-12);
  ASSERT_TRUE(rig.referencePlane());
  EXPECT_DOUBLE_EQ((*rig.referencePlane())[3], 550.0);
  EXPECT_GT(rig.lightPlanes().size(), 10u);
}

TEST(RigFile, RoundTripPinholeProjector) {
  SeedRigParams p;
  p.distortion = {-0.1, 0.02, 0.001, -0.002, 0.0};
  const StereoMoireRig a = makeSeedRig(p);
  TempDir dir;
  a.save(dir.file("rig.yml"));
  const StereoMoireRig b = StereoMoireRig::load(dir.file("rig.yml"));
  EXPECT_TRUE(a.left().K().isApprox(b.left().K(), 1e-12));
  EXPECT_EQ(a.left().distortion(), b.left().distortion());
  EXPECT_TRUE(a.R().isApprox(b.R(), 1e-12));
  EXPECT_TRUE(a.T().isApprox(b.T(), 1e-12));
  EXPECT_TRUE(a.projector().K().isApprox(b.projector().K(), 1e-12));
  EXPECT_TRUE(a.projector().R().isApprox(b.projector().R(), 1e-12));
  EXPECT_TRUE(a.projector().T().isApprox(b.projector().T(), 1e-12));
  EXPECT_DOUBLE_EQ(a.projector().pattern().period_px, b.projector().pattern().period_px);
  EXPECT_DOUBLE_EQ(a.projector().pattern().offset_px, b.projector().pattern().offset_px);
  ASSERT_EQ(a.lightPlanes().size(), b.lightPlanes().size());
  for (size_t k = 0; k < a.lightPlanes().size(); ++k)
    EXPECT_TRUE(a.lightPlanes()[k].coefficients.isApprox(b.lightPlanes()[k].coefficients, 1e-12));
  EXPECT_TRUE(a.referencePlane()->isApprox(*b.referencePlane(), 1e-12));
}

TEST(RigFile, RoundTripLightPlanesOnly) {
  StereoMoireRig a = makeSeedRig();
  auto planes = a.lightPlanes();
  for (size_t k = 0; k < planes.size(); k += 2) planes[k].coefficients = -planes[k].coefficients;  // any orientation
  a.setLightPlanes(planes);
  EXPECT_FALSE(a.hasProjector());
  // Orientation is restored: the next plane lies on the positive side.
  const auto& o = a.lightPlanes();
  for (size_t k = 0; k + 1 < o.size(); ++k) {
    const double t = o[k + 1].intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    EXPECT_GT(o[k].signedDistance(Eigen::Vector3d(0, 0, t)), 0.0);
  }
  TempDir dir;
  a.save(dir.file("rig.yml"));
  const StereoMoireRig b = StereoMoireRig::load(dir.file("rig.yml"));
  EXPECT_FALSE(b.hasProjector());
  ASSERT_EQ(b.lightPlanes().size(), o.size());
  for (size_t k = 0; k < o.size(); ++k) {
    EXPECT_TRUE(o[k].coefficients.isApprox(b.lightPlanes()[k].coefficients, 1e-12));
    EXPECT_EQ(o[k].edge, b.lightPlanes()[k].edge);
  }
}

TEST(RigFile, CamerasOnlyRigIsValid) {
  TempDir dir;
  std::string text = kRig;
  for (const char* k : {"projector_matrix", "projector_R", "projector_T", "projector_width", "projector_height",
                        "pattern_type", "pattern_period", "pattern_duty", "pattern_offset", "pattern_steps"})
    text = withLine(text, k, "");
  std::ofstream(dir.file("rig.yml")) << text;
  const StereoMoireRig rig = StereoMoireRig::load(dir.file("rig.yml"));
  EXPECT_FALSE(rig.hasProjector());
  EXPECT_TRUE(rig.lightPlanes().empty());
  EXPECT_THROW(rig.projector(), RigError);
}

TEST(RigFile, OpenCVStereoCalibKeysWithoutUnitsOrDistortion) {
  // stereo_calib's intrinsics.yml/extrinsics.yml have no `units`, and D may be absent.
  TempDir dir;
  std::string text = withLine(withLine(withLine(kRig, "units", ""), "D1", ""), "D2", "");
  std::ofstream(dir.file("rig.yml")) << text;
  const StereoMoireRig rig = StereoMoireRig::load(dir.file("rig.yml"));
  EXPECT_FALSE(rig.left().hasDistortion());
}

TEST(RigFile, MissingKeys) {
  for (const char* key : {"image_width", "image_height", "M1", "M2", "R", "T", "projector_R", "projector_T",
                          "projector_width", "pattern_type", "pattern_period", "pattern_duty"})
    expectRigError(withLine(kRig, key, ""), key, "missing");
}

TEST(RigFile, WrongMatrixSizes) {
  expectRigError(withLine(kRig, "M1", "M1: !!opencv-matrix\n   rows: 2\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0. ]"),
                 "M1", "expected a 3x3 matrix, got 2x3");
  expectRigError(withLine(kRig, "T", "T: [ 1., 2. ]"), "T", "expected a 3x1 matrix");
  expectRigError(withLine(kRig, "D2", "D2: [ 0.1, 0.2, 0.3 ]"), "D2", "coefficients");
  expectRigError(withLine(kRig, "reference_plane", "reference_plane: [ 0., 0., 1. ]"), "reference_plane", "1x4");
}

TEST(RigFile, NonFiniteValues) {
  expectRigError(withLine(kRig, "T", "T: [ -13., .nan, 0. ]"), "T", "non-finite");
  expectRigError(withLine(kRig, "M2", "M2: [ 800., 0., 319.5, 0., .inf, 239.5, 0., 0., 1. ]"), "M2", "non-finite");
}

TEST(RigFile, SingularCameraMatrix) {
  expectRigError(withLine(kRig, "M1", "M1: [ 0., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]"), "M1", "singular");
  expectRigError(withLine(kRig, "M2", "M2: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 0. ]"), "M2", "singular");
}

TEST(RigFile, ProjectorBehindTheCameras) {
  // Rotated by 180 degrees about y: the projector looks back at the rig.
  expectRigError(withLine(kRig, "projector_R", "projector_R: [ -1., 0., 0., 0., 1., 0., 0., 0., -1. ]"), "projector_R",
                 "behind the cameras");
  // Facing forward but placed 2 m in front of the scene.
  expectRigError(withLine(kRig, "projector_T", "projector_T: [ -262., 0., -2000. ]"), "projector_R", "behind the cameras");
}

TEST(RigFile, ZeroOrNegativePeriodAndBadDuty) {
  expectRigError(withLine(kRig, "pattern_period", "pattern_period: 0."), "pattern_period", "positive");
  expectRigError(withLine(kRig, "pattern_period", "pattern_period: -3."), "pattern_period", "positive");
  expectRigError(withLine(kRig, "pattern_duty", "pattern_duty: 1.5"), "pattern_duty", "(0, 1)");
  expectRigError(withLine(kRig, "pattern_type", "pattern_type: gray"), "pattern_type", "gray");
}

TEST(RigFile, OtherProblems) {
  expectRigError(withLine(kRig, "units", "units: m"), "units", "mm");
  expectRigError(withLine(kRig, "R", "R: [ 1., 0., 0., 0., 2., 0., 0., 0., 1. ]"), "R", "rotation");
  expectRigError(withLine(kRig, "T", "T: [ 0., 0., 0. ]"), "T", "baseline is zero");
  expectRigError(withLine(kRig, "image_width", "image_width: 0"), "image_width", "positive");
  expectRigError(withLine(kRig, "image_width", "image_width: wide"), "image_width", "integer");
  expectRigError(withLine(kRig, "reference_plane", "reference_plane: [ 0., 0., -2., 550. ]"), "reference_plane", "unit length");
}

TEST(RigFile, UnreadableFiles) {
  EXPECT_THROW(StereoMoireRig::load("/nonexistent/rig.yml"), IoError);
  TempDir dir;
  std::ofstream(dir.file("bad.yml")) << "%YAML:1.0\n---\n[[[ not yaml";
  EXPECT_THROW(StereoMoireRig::load(dir.file("bad.yml")), Error);
  EXPECT_THROW(makeSeedRig().save("/nonexistent/dir/rig.yml"), IoError);
}
