// The rig file (CONVENTIONS.md): round trips and every validation error, each naming its key.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "hostile_inputs.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>

using namespace moire_pcl;

namespace {

// A complete rig file, as a user would write it by hand (shared with the hostile-input battery).
const std::string kRig = test::kHandWrittenRig;

std::string withLine(const std::string& text, const std::string& key, const std::string& replacement) {
  return test::withRigLine(text, key, replacement);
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
  // OpenCV's YAML parser throws std::length_error on this (found by fuzz/fuzz_rig_file).
  const std::string length_error = "%YAML:1.\n o:3\n :";
  std::ofstream(dir.file("length_error.yml")) << length_error;
  EXPECT_THROW(StereoMoireRig::load(dir.file("length_error.yml")), IoError);
  EXPECT_THROW(StereoMoireRig::loadFromString(length_error), IoError);
}

// The texts of hostile_inputs.h that would hang OpenCV's YAML parser, or that it refuses itself:
// refused by the reader's structure check, naming the line, from memory and from a file. Without
// the check the first three hang until the test's timeout.
TEST(RigFile, YamlThatHangsOpenCVsParserIsRefusedNamingTheLine) {
  TempDir dir;
  for (const auto& [name, text, why] : test::hostileRigTexts()) {
    SCOPED_TRACE(name);
    for (const bool from_file : {false, true}) {
      try {
        if (from_file) {
          std::ofstream(dir.file("hang.yml"), std::ios::binary) << text;
          StereoMoireRig::load(dir.file("hang.yml"));
        } else {
          StereoMoireRig::loadFromString(text);
        }
        ADD_FAILURE() << "accepted";
      } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
      }
    }
  }
}

// What the structure check lets through: comments, blank lines, a byte order mark and a closing
// "..." around the documented form; JSON and XML go to OpenCV unchecked (here a JSON rig without
// the image size fails on that key, not on its structure).
TEST(RigFile, TheStructureCheckAcceptsTheDocumentedForm) {
  std::string text = kRig;
  text.insert(text.find("---\n") + 4, "# written by hand\n\n  # an indented comment\n");
  text = "\xEF\xBB\xBF" + text + "\n# the end\n...\n\n# after it, comments only\n";
  EXPECT_EQ(StereoMoireRig::loadFromString(text).left().imageSize(), StereoMoireRig::loadFromString(kRig).left().imageSize());
  try {
    StereoMoireRig::loadFromString("{ \"units\": \"mm\" }");
    FAIL() << "expected a RigError";
  } catch (const RigError& e) {
    EXPECT_EQ(e.key(), "image_width");
  }
}

TEST(RigFile, LoadFromStringReadsWhatLoadReads) {
  TempDir dir;
  std::ofstream(dir.file("rig.yml")) << kRig;
  const StereoMoireRig a = StereoMoireRig::load(dir.file("rig.yml"));
  const StereoMoireRig b = StereoMoireRig::loadFromString(kRig);
  EXPECT_EQ(b.left().imageSize(), a.left().imageSize());
  EXPECT_EQ(b.right().K(), a.right().K());
  EXPECT_EQ(b.T(), a.T());
  ASSERT_EQ(b.lightPlanes().size(), a.lightPlanes().size());
  EXPECT_EQ(b.lightPlanes().back().coefficients, a.lightPlanes().back().coefficients);
  EXPECT_EQ(b.referencePlane(), a.referencePlane());
  // The same checks, the same errors.
  try {
    StereoMoireRig::loadFromString(withLine(kRig, "pattern_duty", "pattern_duty: 1.5"));
    FAIL() << "expected a RigError";
  } catch (const RigError& e) {
    EXPECT_EQ(e.key(), "pattern_duty");
  }
  EXPECT_THROW(StereoMoireRig::loadFromString(""), IoError);
  EXPECT_THROW(StereoMoireRig::loadFromString("%YAML:1.0\n---\n[[[ not yaml"), IoError);
}

// ---------------------------------------------------------------------------------------------
// Rig numbers against physical bounds (issue 13), checked before anything is built from them:
// `pattern_period: 1e-9` or `projector_width: 2147483647` made load() build light planes until
// bad_alloc. The binary's CTest TIMEOUT bounds each case's time.

class HostileRig : public ::testing::TestWithParam<test::HostileRig> {};

TEST_P(HostileRig, IsRefusedNamingTheKey) {
  const test::HostileRig& r = GetParam();
  expectRigError(r.text(), r.key, r.why);
}

INSTANTIATE_TEST_SUITE_P(Battery, HostileRig, ::testing::ValuesIn(test::hostileRigs()), [](const auto& info) {
  std::string n = info.param.name;
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
});

TEST(RigBounds, TheLimitsThemselvesAreAccepted) {
  TempDir dir;
  auto loads = [&](const std::string& text) {
    std::ofstream(dir.file("rig.yml")) << text;
    return StereoMoireRig::load(dir.file("rig.yml"));
  };
  // One-pixel stripes over a 50000-pixel-wide projector: 100000 planes, the most allowed.
  std::string t = withLine(withLine(kRig, "pattern_period", "pattern_period: 1."), "projector_width", "projector_width: 50000");
  t = withLine(t, "pattern_offset", "pattern_offset: 0.25");
  EXPECT_LE(loads(t).lightPlanes().size(), static_cast<size_t>(rig_limits::kMaxLightPlanes));
  // Sinusoid with 64 steps; the far end of the reference plane range.
  t = withLine(withLine(kRig, "pattern_type", "pattern_type: sinusoid"), "pattern_steps", "pattern_steps: 64");
  t = withLine(t, "reference_plane", "reference_plane: [ 0., 0., -1., 1e6 ]");
  EXPECT_EQ(loads(t).projector().pattern().steps, 64);
  // A tilted reference plane in front of the cameras, given with its normal pointing away.
  t = withLine(kRig, "reference_plane", "reference_plane: [ 0., 0.6, 0.8, -400. ]");
  EXPECT_NEAR((*loads(t).referencePlane())[3], 400.0, 1e-9);
}

TEST(RigBounds, TooManyLightPlanesInAFile) {
  std::string data;
  for (int k = 0; k <= rig_limits::kMaxLightPlanes; ++k) data += (k ? ", " : "") + std::string("1, 0, 0.1, ") + std::to_string(k);
  std::string edges;
  for (int k = 0; k <= rig_limits::kMaxLightPlanes; ++k) edges += k ? ", 1" : "1";
  std::string t = kRig;
  for (const char* k : {"projector_matrix", "projector_R", "projector_T", "projector_width", "projector_height",
                        "pattern_type", "pattern_period", "pattern_duty", "pattern_offset", "pattern_steps"})
    t = withLine(t, k, "");
  t += "light_planes: !!opencv-matrix\n   rows: " + std::to_string(rig_limits::kMaxLightPlanes + 1) +
       "\n   cols: 4\n   dt: d\n   data: [ " + data + " ]\nlight_plane_edges: [ " + edges + " ]\n";
  expectRigError(t, "light_planes", "more than 100000");
}

TEST(RigBounds, ProgrammaticRigsAreBoundedToo) {
  // setProjector checks before it builds the planes; the projector model bounds its own loop.
  StereoMoireRig rig = makeSeedRig();
  ProjectorModel p = rig.projector();
  FringePattern f = p.pattern();
  f.period_px = 1e-9;
  p.setPattern(f);
  try {
    rig.setProjector(p);
    FAIL() << "expected a RigError";
  } catch (const RigError& e) {
    EXPECT_EQ(e.key(), "pattern_period");
  }
  EXPECT_GT(rig.lightPlanes().size(), 10u);  // the rig kept its old projector
  EXPECT_THROW(p.edgeColumns(), ParameterError);
  EXPECT_THROW(p.lightPlanes(), ParameterError);
  f.period_px = 20;
  f.offset_px = 1e300;
  p.setPattern(f);
  EXPECT_THROW(p.edgeColumns(), ParameterError);
  // Reference planes through the setter.
  EXPECT_THROW(rig.setReferencePlane(Eigen::Vector4d(0, 0, 1, 550)), RigError);
  EXPECT_THROW(rig.setReferencePlane(Eigen::Vector4d(0, 0, -1, 1e30)), RigError);
  EXPECT_THROW(rig.setReferencePlane(Eigen::Vector4d(0, 0, -1, std::nan(""))), RigError);
  EXPECT_TRUE(rig.referencePlane().has_value());  // unchanged by the refused ones
  rig.setReferencePlane(Eigen::Vector4d(0, 0, 2, -1100));
  EXPECT_NEAR((*rig.referencePlane())[3], 550.0, 1e-12);
  EXPECT_EQ(referencePlaneProblem(Eigen::Vector4d(0, 0, -1, 550)), "");
  EXPECT_NE(referencePlaneProblem(Eigen::Vector4d(1, 0, 0, 550)), "");  // seen edge-on
}
