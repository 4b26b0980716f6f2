// moire_calibrate as a user runs it: rendered chessboards and stripe planes of the virtual rig
// to a rig file, then a paper-env2 scan with that calibrated rig against the truth; OpenCV's real
// chessboard photos; and bad input that must end in a clear message, a non-zero exit and no rig
// file.
#include "moire_pcl/calibration/projector_calibrator.h"
#include "moire_pcl/calibration/stereo_calibrator.h"
#include "moire_pcl/io/image_io.h"
#include "moire_pcl/simulation/calibration_targets.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "calibration_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {

using test::CmdResult;

CmdResult calibrate(const std::string& args) { return test::runApp("moire_calibrate " + args); }

void expectFailure(const std::string& args, const std::string& out_file, const std::string& fragment) {
  const CmdResult r = calibrate(args + " --out " + out_file);
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(fragment), std::string::npos) << "message was: " << r.output;
  EXPECT_NE(r.output.find("moire_calibrate: "), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out_file)) << "a failed run left " << out_file;
  EXPECT_FALSE(fs::exists(out_file + ".tmp"));
}

void writePng(const std::string& path, const cv::Mat& m) { ASSERT_TRUE(cv::imwrite(path, m)) << path; }

const fs::path kReal = fs::path(MOIRE_SHARED_DATA_DIR) / "opencv-stereo-chessboard";

}  // namespace

TEST(MoireCalibrateCli, HelpAndUsageErrors) {
  const CmdResult h = calibrate("--help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.output.find("stereo"), std::string::npos);
  EXPECT_NE(h.output.find("projector"), std::string::npos);
  const CmdResult hs = calibrate("stereo --help");
  EXPECT_EQ(hs.code, 0);
  EXPECT_NE(hs.output.find("--board"), std::string::npos);
  EXPECT_NE(hs.output.find("--intrinsics"), std::string::npos);
  const CmdResult hp = calibrate("projector --help");
  EXPECT_EQ(hp.code, 0);
  EXPECT_NE(hp.output.find("--plane"), std::string::npos);
  EXPECT_EQ(calibrate("").code, 2);
  const CmdResult u = calibrate("frobnicate");
  EXPECT_EQ(u.code, 2);
  EXPECT_NE(u.output.find("unknown command 'frobnicate'"), std::string::npos);
  const CmdResult o = calibrate("stereo --frobnicate");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.output.find("frobnicate"), std::string::npos);
  EXPECT_EQ(calibrate("stereo --left 'a*.png' --right 'b*.png'").code, 2);  // no --out
}

TEST(MoireCalibrateCli, BadInputGivesAClearErrorAndNoRigFile) {
  TempDir d;
  const StereoMoireRig rig = makeSeedRig();
  ImagingParams im = test::calibrationImaging(91);
  im.supersampling = 1;
  const ChessboardTarget board;
  const auto views = renderChessboardViews(rig, board, randomBoardPoses(rig, board, 2), im);
  const cv::Mat blank(480, 640, CV_8U, cv::Scalar(128));
  fs::create_directories(d.file("none"));
  fs::create_directories(d.file("few"));
  fs::create_directories(d.file("odd"));
  for (int i = 0; i < 4; ++i) {
    writePng(d.file("none/left" + std::to_string(i) + ".png"), blank);
    writePng(d.file("none/right" + std::to_string(i) + ".png"), blank);
    writePng(d.file("few/left" + std::to_string(i) + ".png"), i < 2 ? views[i].left[0] : blank);
    writePng(d.file("few/right" + std::to_string(i) + ".png"), i < 2 ? views[i].right[0] : blank);
    writePng(d.file("odd/left" + std::to_string(i) + ".png"), blank);
    if (i < 3) writePng(d.file("odd/right" + std::to_string(i) + ".png"), blank);
  }
  const std::string out = d.file("rig.yml");
  auto pairs = [&](const std::string& dir) {
    return "stereo --board 9x6 --square 25 --left '" + d.file(dir + "/left*.png") + "' --right '" +
           d.file(dir + "/right*.png") + "'";
  };
  expectFailure(pairs("none"), out, "no 9x6 chessboard found in any of the 4 image pairs");
  expectFailure(pairs("few"), out, "only 2 usable views");
  expectFailure(pairs("few"), out, "board not found in either image");
  expectFailure(pairs("odd"), out, "gives 4 images but");
  expectFailure(pairs("odd"), out, "counts must be equal");
  expectFailure("stereo --left '" + d.file("nothing*.png") + "' --right '" + d.file("nothing*.png") + "'", out,
                "no file matches");
  {
    std::ofstream(d.file("odd/right3.png")) << "this is not a PNG";
  }
  expectFailure(pairs("odd"), out, "right3.png");
  expectFailure("stereo --board 9by6 --left '" + d.file("none/left*.png") + "' --right '" + d.file("none/right*.png") + "'",
                out, "--board must look like 9x6");
  // Projector: missing rig, malformed plane, too few planes.
  writePng(d.file("L.png"), blank);
  writePng(d.file("R.png"), blank);
  expectFailure("projector --rig " + d.file("missing.yml") + " --plane 500:" + d.file("L.png") + "," + d.file("R.png"), out,
                "missing.yml");
  rig.save(d.file("cams.yml"));
  expectFailure("projector --rig " + d.file("cams.yml") + " --plane 500" + d.file("L.png"), out, "expected DIST:");
  expectFailure("projector --rig " + d.file("cams.yml") + " --plane 500:" + d.file("L.png") + "," + d.file("R.png"), out,
                "at least two");
  expectFailure("projector --rig " + d.file("cams.yml") + " --plane 500:" + d.file("L.png") + "," + d.file("R.png") +
                    " --plane 600:" + d.file("L.png") + "," + d.file("R.png"),
                out, "stripe lines found");
  expectFailure("projector --rig " + d.file("cams.yml") + " --plane 500:" + d.file("L.png") + " --plane 600:" +
                    d.file("L.png") + " --projector-near 262,0",
                out, "--projector-near must be X,Y,Z");
  expectFailure("projector --rig " + d.file("cams.yml") + " --plane board=" + d.file("L.png") + ":" + d.file("L.png") +
                    " --plane 600:" + d.file("L.png"),
                out, "no 9x6 chessboard found in the board image");
}

TEST(MoireCalibrateCli, PreviewsGoWhenTheRigFileCannotBeWritten) {
  TempDir d;
  const StereoMoireRig rig = makeSeedRig();
  ImagingParams im = test::calibrationImaging(92);
  im.supersampling = 1;
  const ChessboardTarget board;
  const auto views = renderChessboardViews(rig, board, randomBoardPoses(rig, board, 4), im);
  fs::create_directories(d.file("boards"));
  for (std::size_t i = 0; i < views.size(); ++i) {
    writePng(d.file("boards/left" + std::to_string(i) + ".png"), views[i].left[0]);
    writePng(d.file("boards/right" + std::to_string(i) + ".png"), views[i].right[0]);
  }
  const std::string args = "stereo -q --board 9x6 --square " + std::to_string(board.square_mm) + " --left '" +
                           d.file("boards/left*.png") + "' --right '" + d.file("boards/right*.png") + "' --previews " +
                           d.file("previews");
  const CmdResult bad = calibrate(args + " --out " + d.file("no/such/dir/rig.yml"));
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("cannot write"), std::string::npos) << bad.output;
  ASSERT_TRUE(fs::is_directory(d.file("previews"))) << bad.output;
  EXPECT_TRUE(fs::is_empty(d.file("previews"))) << "previews of a failed run were left behind";
  // And with a writable rig file, the previews stay.
  const CmdResult ok = calibrate(args + " --out " + d.file("rig.yml"));
  ASSERT_EQ(ok.code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(d.file("rig.yml")));
  EXPECT_TRUE(fs::exists(d.file("previews/view_04.png")));
}

TEST(MoireCalibrateCli, RealChessboardPhotos) {
  if (!fs::exists(kReal / "left01.jpg")) GTEST_SKIP() << kReal << " is absent";
  TempDir d;
  const CmdResult r = calibrate("stereo --board 9x6 --square 25 --left '" + (kReal / "left*.jpg").string() +
                                "' --right '" + (kReal / "right*.jpg").string() + "' --out " + d.file("rig.yml") +
                                " --previews " + d.file("previews"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("used 13 of 13 views"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("baseline |T|"), std::string::npos);
  const StereoMoireRig rig = StereoMoireRig::load(d.file("rig.yml"));
  EXPECT_LT(std::abs(rig.left().fx() / 535.9 - 1), 0.01);
  EXPECT_NEAR(rig.baseline() / 25.0, 3.34, 0.05);
  EXPECT_FALSE(rig.hasProjector());
  EXPECT_TRUE(fs::exists(d.file("previews/view_13.png")));
  // OpenCV's stereo_calib output as input (its intrinsics.yml, our extrinsics in its keys).
  {
    cv::FileStorage f(d.file("extrinsics.yml"), cv::FileStorage::WRITE);
    f << "R" << cv::Mat(cv::Matx33d::eye()) << "T" << cv::Mat(cv::Vec3d(-3.3442, 0.0417, 0.0528));
  }
  const CmdResult imp = calibrate("stereo --intrinsics " + (kReal / "intrinsics.yml").string() + " --extrinsics " +
                                  d.file("extrinsics.yml") + " --image-size 640x480 --t-scale 25 --out " +
                                  d.file("imported.yml"));
  ASSERT_EQ(imp.code, 0) << imp.output;
  EXPECT_NEAR(StereoMoireRig::load(d.file("imported.yml")).left().fx(), 534.8033, 1e-3);
  expectFailure("stereo --intrinsics " + (kReal / "intrinsics.yml").string() + " --extrinsics " +
                    (kReal / "intrinsics.yml").string() + " --image-size 640x480",
                d.file("bad.yml"), "'R': missing");
}

// The issue's end-to-end target: chessboards (noise sigma 1.5) -> moire_calibrate stereo; stripe
// views of planes at 420, 500 and 610 mm -> moire_calibrate projector; then paper-env2, rendered
// with the TRUE rig, reconstructed with the CALIBRATED rig and evaluated against the truth.
TEST(MoireCalibrateCli, VirtualRigToACalibratedEnv2Scan) {
  TempDir d;
  const StereoMoireRig truth = makeSeedRig();
  const ChessboardTarget board;
  const auto views = renderChessboardViews(truth, board, randomBoardPoses(truth, board, 16), test::calibrationImaging(11));
  fs::create_directories(d.file("boards"));
  for (size_t i = 0; i < views.size(); ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "boards/left_%02zu.png", i);
    writeImageAtomic(d.file(name), views[i].left[0]);
    std::snprintf(name, sizeof name, "boards/right_%02zu.png", i);
    writeImageAtomic(d.file(name), views[i].right[0]);
  }
  const CmdResult st = calibrate("stereo --board 9x6 --square 25 --left '" + d.file("boards/left_*.png") + "' --right '" +
                                 d.file("boards/right_*.png") + "' --out " + d.file("cams.yml"));
  ASSERT_EQ(st.code, 0) << st.output;
  std::printf("%s", st.output.c_str());
  const StereoMoireRig cams = StereoMoireRig::load(d.file("cams.yml"));
  const double f = truth.left().fx();
  const double focal_err = std::max({std::abs(cams.left().fx() / f - 1), std::abs(cams.left().fy() / f - 1),
                                     std::abs(cams.right().fx() / f - 1), std::abs(cams.right().fy() / f - 1)});
  EXPECT_LT(focal_err, 1e-3);
  EXPECT_NEAR(cams.baseline(), truth.baseline(), 0.05);
  EXPECT_NE(st.output.find("stereo 0.0"), std::string::npos) << "stereo RMS should be < 0.1 px";

  std::string planes;
  for (double z : {420.0, 500.0, 610.0}) {
    const StereoFrame fr = renderPlaneView(truth, planeAtDistance(z), test::calibrationImaging(21 + z));
    const std::string l = d.file("plane" + std::to_string(int(z)) + "_left.png"),
                      r = d.file("plane" + std::to_string(int(z)) + "_right.png");
    writeImageAtomic(l, fr.left[0]);
    writeImageAtomic(r, fr.right[0]);
    planes += " --plane " + std::to_string(int(z)) + ":" + l + "," + r;
  }
  const CmdResult pr = calibrate("projector --rig " + d.file("cams.yml") + planes +
                                 " --projector-size 1024x768 --projector-focal 700 --out " + d.file("rig.yml"));
  ASSERT_EQ(pr.code, 0) << pr.output;
  std::printf("%s", pr.output.c_str());
  EXPECT_NE(pr.output.find("pinhole projector"), std::string::npos);
  const StereoMoireRig rig = StereoMoireRig::load(d.file("rig.yml"));
  ASSERT_TRUE(rig.hasProjector());
  const double centre_err = (rig.projector().centre() - truth.projector().centre()).norm();
  const double period_err = rig.projector().pattern().period_px / truth.projector().pattern().period_px - 1;
  EXPECT_LT(centre_err, 1.0);
  EXPECT_LT(std::abs(period_err), 1e-3);

  const auto& s = test::rendered("paper-env2");
  const test::ScanFigures tr = test::scanWith(s.setup.rig, s);
  const test::ScanFigures ca = test::scanWith(rig, s);
  test::printScan("paper-env2, true rig      ", tr);
  test::printScan("paper-env2, calibrated rig", ca);
  std::printf("calibration: focal error %.4f %%, baseline error %+.4f mm; projector centre error %.3f mm, period error "
              "%+.4f %%\n",
              100 * focal_err, cams.baseline() - truth.baseline(), centre_err, 100 * period_err);
  // The foundation's targets hold with the calibrated rig ...
  EXPECT_LE(ca.report.rms_mm, 0.5);
  EXPECT_LE(ca.report.wrongOrderRatio(), 0.001);
  EXPECT_GE(ca.report.coverage(), 0.90);
  // ... and the calibrated rig stays within 40 % of what the true rig gives.
  EXPECT_LE(ca.report.rms_mm, 1.4 * tr.report.rms_mm);
  EXPECT_GE(ca.report.coverage(), tr.report.coverage() / 1.4);
  EXPECT_LE(ca.report.wrong_order, tr.report.wrong_order + ca.report.points / 1000);
  RecordProperty("calibrated_rms_mm", std::to_string(ca.report.rms_mm));
  RecordProperty("true_rms_mm", std::to_string(tr.report.rms_mm));
  RecordProperty("calibrated_coverage", std::to_string(ca.report.coverage()));
}
