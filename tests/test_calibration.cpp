// Calibration against known truth on the virtual rig: the stereo cameras from rendered chessboard
// views (Zhang), the projector from stripe views of flat planes (at known distances, or posed by
// a board), and the inputs that must be refused with a clear message.
#include "moire_pcl/calibration/projector_calibrator.h"
#include "moire_pcl/calibration/stereo_calibrator.h"
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/simulation/calibration_targets.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "calibration_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <opencv2/core/persistence.hpp>

#include <cmath>
#include <cstdio>

using namespace moire_pcl;

namespace {

struct Pairs {
  std::vector<cv::Mat> left, right;
};

Pairs renderBoards(const StereoMoireRig& rig, int count, std::uint64_t pose_seed, const ImagingParams& im) {
  const ChessboardTarget board;
  BoardPoseParams bp;
  bp.seed = pose_seed;
  Pairs p;
  for (const auto& f : renderChessboardViews(rig, board, randomBoardPoses(rig, board, count, bp), im)) {
    p.left.push_back(f.left[0]);
    p.right.push_back(f.right[0]);
  }
  return p;
}

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) * 180.0 / M_PI;
}

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const CalibrationError& e) {
    return std::string("CalibrationError: ") + e.what();
  } catch (const ImageError& e) {
    return std::string("ImageError: ") + e.what();
  } catch (const std::exception& e) {
    return std::string("other: ") + e.what();
  }
  return "no error";
}

cv::Mat blank(std::uint8_t level = 120) { return cv::Mat(480, 640, CV_8U, cv::Scalar(level)); }

}  // namespace

TEST(CalibrationTargets, CheckerInTheBoardFrame) {
  const ChessboardTarget board;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d(0.3, 1, 0.1).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(-80, -40, 500);
  const Scene scene = makeChessboardScene(board, pose);
  const AlbedoTexture& t = scene.objects()[0].albedo;
  const double s = board.square_mm;
  EXPECT_EQ(t.value(pose * Eigen::Vector3d(0.5 * s, 0.5 * s, 0)), board.white_albedo);   // square (0, 0)
  EXPECT_EQ(t.value(pose * Eigen::Vector3d(-0.5 * s, 0.5 * s, 0)), board.black_albedo);  // square (-1, 0)
  EXPECT_EQ(t.value(pose * Eigen::Vector3d(1.5 * s, 2.5 * s, 0)), board.black_albedo);   // square (1, 2)
  // The world-frame checker is unchanged for textures without a local frame.
  AlbedoTexture w;
  w.kind = AlbedoTexture::Kind::Checker;
  w.period_mm = 20;
  EXPECT_EQ(w.value({5, 5, 0}), w.albedo);
  EXPECT_EQ(w.value({15, 5, 0}), w.albedo2);
}

// The issue's target: noise sigma 1.5, focal length within 0.1 %, baseline within 0.05 mm,
// reprojection RMS < 0.2 px.
TEST(StereoCalibration, RecoversTheSeedRigFromRenderedBoards) {
  const StereoMoireRig truth = makeSeedRig();
  const Pairs p = renderBoards(truth, 14, 5, test::calibrationImaging(31));
  const StereoCalibrationResult r = StereoCalibrator().calibrate(p.left, p.right);
  std::printf("%s", r.report().c_str());
  const double f = truth.left().fx();
  EXPECT_GE(r.used_views, 12u);  // a board seen at a steep angle may go undetected: reported, not fatal
  for (const CameraModel* c : {&r.rig.left(), &r.rig.right()}) {
    EXPECT_LT(std::abs(c->fx() / f - 1), 1e-3);
    EXPECT_LT(std::abs(c->fy() / f - 1), 1e-3);
    EXPECT_NEAR(c->cx(), truth.left().cx(), 1.5);
    EXPECT_NEAR(c->cy(), truth.left().cy(), 1.5);
  }
  EXPECT_NEAR(r.baseline_mm, truth.baseline(), 0.05);
  EXPECT_NEAR(r.rig.T().x(), truth.T().x(), 0.05);
  EXPECT_LT(r.rotation_deg, 0.05);
  EXPECT_LT(r.rms_left_px, 0.2);
  EXPECT_LT(r.rms_right_px, 0.2);
  EXPECT_LT(r.rms_stereo_px, 0.2);
  EXPECT_LT(r.mean_rectified_row_error_px, 0.05);
  for (const auto& v : r.views)
    if (v.used) EXPECT_LT(v.rms_stereo_px, 0.3);
    else EXPECT_NE(v.rejected_reason.find("board not found"), std::string::npos) << v.rejected_reason;
  RecordProperty("focal_error_percent", std::to_string(100 * (r.rig.left().fx() / f - 1)));
  RecordProperty("baseline_error_mm", std::to_string(r.baseline_mm - truth.baseline()));
}

TEST(StereoCalibration, RecoversLensDistortion) {
  SeedRigParams sp;
  sp.distortion = {-0.15, 0.08, 0, 0, 0};
  const StereoMoireRig truth = makeSeedRig(sp);
  ImagingParams im = test::calibrationImaging(41);
  im.supersampling = 2;  // distorted rendering undistorts every ray, the slow part (1 aliases too much)
  const Pairs p = renderBoards(truth, 10, 9, im);
  const StereoCalibrationResult r = StereoCalibrator().calibrate(p.left, p.right);
  std::printf("%s", r.report().c_str());
  EXPECT_GE(r.used_views, 9u);
  EXPECT_NEAR(r.rig.left().distortion()[0], -0.15, 0.01);
  EXPECT_NEAR(r.rig.right().distortion()[0], -0.15, 0.01);
  EXPECT_LT(std::abs(r.rig.left().fx() / 800.0 - 1), 1e-3);
  EXPECT_NEAR(r.baseline_mm, 13.0, 0.05);
  EXPECT_LT(r.rms_stereo_px, 0.2);
  // Where the corners are, the model agrees with the true lens to a small fraction of a pixel.
  double worst = 0;
  for (double x : {-0.25, 0.0, 0.2})
    for (double y : {-0.18, 0.0, 0.15}) {
      const Eigen::Vector2d a = truth.left().distortNormalized({x, y}), b = r.rig.left().distortNormalized({x, y});
      worst = std::max(worst, 800.0 * (a - b).norm());
    }
  EXPECT_LT(worst, 0.5);
}

TEST(StereoCalibration, RefusesUnusableInput) {
  const StereoCalibrator cal;
  // Counts differ.
  EXPECT_NE(errorOf([&] { cal.calibrate({blank(), blank()}, {blank()}); }).find("counts must be equal"), std::string::npos);
  // No board anywhere.
  const std::string none = errorOf([&] { cal.calibrate({blank(), blank(), blank()}, {blank(), blank(), blank()}); });
  EXPECT_NE(none.find("CalibrationError"), std::string::npos) << none;
  EXPECT_NE(none.find("no 9x6 chessboard found in any of the 3 image pairs"), std::string::npos) << none;
  // Two good pairs, one with the board in the left image only, one blank: 2 usable < 3.
  ImagingParams im = test::calibrationImaging(51);
  im.supersampling = 1;
  const Pairs p = renderBoards(makeSeedRig(), 3, 3, im);
  const std::string few = errorOf([&] {
    cal.calibrate({p.left[0], p.left[1], p.left[2], blank()}, {p.right[0], p.right[1], blank(), blank()},
                  {"a_l", "b_l", "c_l", "d_l"}, {"a_r", "b_r", "c_r", "d_r"});
  });
  EXPECT_NE(few.find("only 2 usable views"), std::string::npos) << few;
  EXPECT_NE(few.find("c_l | c_r: board not found in the right image"), std::string::npos) << few;
  EXPECT_NE(few.find("d_l | d_r: board not found in either image"), std::string::npos) << few;
  // Wrong board size given.
  StereoCalibrator::Params bp;
  bp.board.board_size = cv::Size(7, 5);
  const std::string wrong = errorOf([&] { StereoCalibrator(bp).calibrate(p.left, p.right); });
  EXPECT_NE(wrong.find("7x5"), std::string::npos) << wrong;
  // Empty images and unreadable files.
  EXPECT_NE(errorOf([&] { cal.calibrate({cv::Mat(), blank(), blank()}, {blank(), blank(), blank()}); }).find("ImageError"),
            std::string::npos);
  const std::string missing = errorOf([&] { cal.calibrateFiles({"/nonexistent/l.png"}, {"/nonexistent/r.png"}); });
  EXPECT_NE(missing.find("/nonexistent/l.png"), std::string::npos) << missing;
  StereoCalibrator::Params bad;
  bad.square_mm = 0;
  EXPECT_THROW(StereoCalibrator{bad}, ParameterError);
}

TEST(StereoCalibration, ImportsOpenCvStereoCalibOutput) {
  TempDir d;
  {
    cv::FileStorage fs(d.file("intrinsics.yml"), cv::FileStorage::WRITE);
    fs << "M1" << cv::Mat(cv::Matx33d(534.8, 0, 335.7, 0, 534.8, 240.7, 0, 0, 1));
    fs << "D1" << cv::Mat(cv::Matx<double, 1, 5>(0.1, -0.2, 0, 0, 0));
    fs << "M2" << cv::Mat(cv::Matx33d(534.8, 0, 334.6, 0, 534.8, 242.1, 0, 0, 1));
    fs << "D2" << cv::Mat(cv::Matx<double, 1, 5>(-0.17, -0.11, 0, 0, 0));
  }
  {
    cv::FileStorage fs(d.file("extrinsics.yml"), cv::FileStorage::WRITE);
    fs << "R" << cv::Mat(cv::Matx33d::eye()) << "T" << cv::Mat(cv::Vec3d(-3.34, 0.04, 0.05));
    fs << "R1" << cv::Mat(cv::Matx33d::eye());  // ignored
  }
  const StereoMoireRig rig =
      importOpenCvStereoCalibration(d.file("intrinsics.yml"), d.file("extrinsics.yml"), cv::Size(640, 480), 25.0);
  EXPECT_DOUBLE_EQ(rig.left().fx(), 534.8);
  EXPECT_DOUBLE_EQ(rig.right().cy(), 242.1);
  EXPECT_DOUBLE_EQ(rig.left().distortion()[1], -0.2);
  EXPECT_NEAR(rig.T().x(), -3.34 * 25, 1e-9);
  EXPECT_EQ(rig.left().width(), 640);
  rig.save(d.file("rig.yml"));
  EXPECT_DOUBLE_EQ(StereoMoireRig::load(d.file("rig.yml")).baseline(), rig.baseline());
  try {
    importOpenCvStereoCalibration(d.file("intrinsics.yml"), d.file("intrinsics.yml"), cv::Size(640, 480));
    FAIL() << "extrinsics without R";
  } catch (const RigError& e) {
    EXPECT_EQ(e.key(), "R");
  }
  EXPECT_THROW(importOpenCvStereoCalibration(d.file("nope.yml"), d.file("extrinsics.yml"), cv::Size(640, 480)), IoError);
}

// Three plane distances not in simple ratios decide the stripe correspondence; with the true
// cameras the projector comes out within a fraction of a mm, the period within 0.05 %.
TEST(ProjectorCalibration, ThreePlaneDistancesGiveTheSeedProjector) {
  const StereoMoireRig truth = makeSeedRig();
  std::vector<PlaneObservation> obs;
  for (double z : {420.0, 500.0, 610.0}) {
    const StereoFrame f = renderPlaneView(truth, planeAtDistance(z), test::calibrationImaging(60 + z));
    obs.push_back({std::to_string(int(z)) + " mm", planeAtDistance(z), f.left[0], f.right[0]});
  }
  ProjectorCalibrator::Params p;
  p.projector_focal_px = truth.projector().K()(0, 0);  // the datasheet value: then period and offset are comparable
  const ProjectorCalibrationResult r = ProjectorCalibrator(p).calibrate(truth, obs);
  std::printf("%s", r.report().c_str());
  ASSERT_TRUE(r.pinhole);
  ASSERT_TRUE(r.rig.hasProjector());
  EXPECT_GT(r.correspondence_margin, 5.0);
  EXPECT_LT(r.plane_fit_rms_mm, 0.05);
  EXPECT_LT(r.plane_fit_worst_rms_mm, 0.08);
  EXPECT_LT(r.model_rms_mm, 0.05);
  for (const auto& v : r.views) EXPECT_LT(v.stereo_offset_mm, 0.02);
  const ProjectorModel& cal = r.rig.projector();
  const ProjectorModel& tp = truth.projector();
  const double centre_err = (cal.centre() - tp.centre()).norm();
  EXPECT_LT(centre_err, 0.5);
  EXPECT_LT(angleDeg(r.axis_direction, tp.R().row(1).transpose()), 0.05);
  EXPECT_LT(angleDeg(cal.axis(), tp.axis()), 0.5);
  const double period_err = cal.pattern().period_px / tp.pattern().period_px - 1;
  EXPECT_LT(std::abs(period_err), 5e-4);
  EXPECT_NEAR(cal.pattern().duty, tp.pattern().duty, 0.005);
  // Every true light plane in view is matched by a calibrated one, within 0.1 mm in 400..650 mm.
  const std::vector<int> map = test::planeIndexMap(r.rig, truth);
  double worst = 0;
  int compared = 0;
  for (size_t i = 0; i < map.size(); ++i) {
    if (map[i] < 0) continue;
    const double e = test::planeError(truth.lightPlanes()[map[i]].coefficients, r.rig.lightPlanes()[i].coefficients,
                                      truth.left());
    if (std::isnan(e)) continue;
    worst = std::max(worst, e);
    ++compared;
  }
  std::printf("centre error %.3f mm, period error %.4f %%, %d light planes in view, worst plane error %.4f mm\n",
              centre_err, 100 * period_err, compared, worst);
  EXPECT_GE(compared, 14);
  EXPECT_LT(worst, 0.1);
  RecordProperty("centre_error_mm", std::to_string(centre_err));
  RecordProperty("period_error_percent", std::to_string(100 * period_err));

  // Light planes only (what a projector that is no pinhole gets).
  p.output = ProjectorCalibrator::Params::Output::LightPlanes;
  const ProjectorCalibrationResult planes = ProjectorCalibrator(p).calibrate(truth, obs);
  EXPECT_FALSE(planes.rig.hasProjector());
  EXPECT_EQ(planes.rig.lightPlanes().size(), 13u);  // those seen at two or more distances

  // Two parallel planes cannot tell stripe orders apart on this rig: refused, not guessed.
  const std::string two = errorOf([&] { ProjectorCalibrator().calibrate(truth, {obs[0], obs[2]}); });
  EXPECT_NE(two.find("ambiguous"), std::string::npos) << two;
  // ... unless the projector's rough position is known. The issue's example, 550 and 650 mm:
  // the alternatives lie z1 z2 b / (z2 - z1) = 454 mm apart, a hint within 150 mm decides.
  std::vector<PlaneObservation> issue;
  for (double z : {550.0, 650.0}) {
    const StereoFrame f = renderPlaneView(truth, planeAtDistance(z), test::calibrationImaging(60 + z));
    issue.push_back({std::to_string(int(z)) + " mm", planeAtDistance(z), f.left[0], f.right[0]});
  }
  EXPECT_NE(errorOf([&] { ProjectorCalibrator().calibrate(truth, issue); }).find("ambiguous"), std::string::npos);
  ProjectorCalibrator::Params hint = p;
  hint.output = ProjectorCalibrator::Params::Output::Auto;
  hint.use_centre_hint = true;
  hint.centre_hint_mm = Eigen::Vector3d(350, 50, -60);  // ~100 mm off the true (262, 0, 0)
  const ProjectorCalibrationResult two_hinted = ProjectorCalibrator(hint).calibrate(truth, issue);
  EXPECT_TRUE(two_hinted.pinhole);
  EXPECT_LT((two_hinted.projector.centre() - tp.centre()).norm(), 1.0);
  EXPECT_LT(std::abs(two_hinted.projector.pattern().period_px / tp.pattern().period_px - 1), 1e-3);
  std::printf("two planes with a centre hint: centre error %.3f mm, margin %.1f\n",
              (two_hinted.projector.centre() - tp.centre()).norm(), two_hinted.correspondence_margin);
  const std::string one = errorOf([&] { ProjectorCalibrator().calibrate(truth, {obs[0]}); });
  EXPECT_NE(one.find("at least two"), std::string::npos) << one;
}

// A stripe edge missed in a few rows (here: two rows blanked) must not split its line: the
// EdgeCurves pieces are joined across the gap, so every view keeps its lines and the planes fit
// as well as without the gap.
TEST(ProjectorCalibration, LinesBridgeRowsWithoutEdges) {
  const StereoMoireRig truth = makeSeedRig();
  std::vector<PlaneObservation> obs, gapped;
  for (double z : {420.0, 500.0, 610.0}) {
    const StereoFrame f = renderPlaneView(truth, planeAtDistance(z), test::calibrationImaging(60 + z));
    obs.push_back({std::to_string(int(z)) + " mm", planeAtDistance(z), f.left[0], f.right[0]});
    PlaneObservation g = obs.back();
    g.left = g.left.clone();
    g.right = g.right.clone();
    for (cv::Mat* img : {&g.left, &g.right}) img->rowRange(200, 202).setTo(cv::Scalar::all(60));
    gapped.push_back(g);
  }
  ProjectorCalibrator::Params p;
  p.projector_focal_px = truth.projector().K()(0, 0);
  const ProjectorCalibrationResult a = ProjectorCalibrator(p).calibrate(truth, obs);
  const ProjectorCalibrationResult b = ProjectorCalibrator(p).calibrate(truth, gapped);
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(b.views[i].lines, a.views[i].lines) << a.views[i].name;
    EXPECT_EQ(b.views[i].lines_both, a.views[i].lines_both) << a.views[i].name;
  }
  EXPECT_EQ(b.rig.lightPlanes().size(), a.rig.lightPlanes().size());
  EXPECT_LT(b.plane_fit_rms_mm, 0.05);
  std::printf("two blank rows: plane-fit RMS %.4f mm (without %.4f mm)\n", b.plane_fit_rms_mm, a.plane_fit_rms_mm);
}

// Planes whose pose comes from a chessboard on them: tilted planes, which also break the
// parallel-plane ambiguity.
TEST(ProjectorCalibration, BoardPosedTiltedPlanes) {
  const StereoMoireRig truth = makeSeedRig();
  const ChessboardTarget board;
  ChessboardDetector::Params bp;
  std::vector<PlaneObservation> obs;
  const double tilts[3][3] = {{440, 0.45, 0.0}, {540, -0.35, 0.15}, {630, 0.2, -0.2}};  // z, yaw, pitch
  for (const auto& t : tilts) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = (Eigen::AngleAxisd(t[1], Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(t[2], Eigen::Vector3d::UnitX()))
                        .toRotationMatrix();
    const Eigen::Vector3d centre_b(4 * board.square_mm, 2.5 * board.square_mm, 0);
    pose.translation() = Eigen::Vector3d(0, 0, t[0]) - pose.linear() * centre_b;
    ImagingParams im = test::calibrationImaging(70 + t[0]);
    im.supersampling = 2;
    const cv::Mat board_img = VirtualRig(truth, makeChessboardScene(board, pose), im).renderUniform(CameraId::Left, 1.0, 5);
    const BoardPlane b = planeFromBoard(truth.left(), board_img, bp, board.square_mm);
    const Eigen::Vector3d n_true = pose.linear().col(2);
    const Eigen::Vector3d p_true = pose.translation();
    EXPECT_LT(angleDeg(b.plane.head<3>(), n_true), 0.1);
    EXPECT_LT(std::abs(b.plane.head<3>().dot(p_true) + b.plane[3]), 0.3);  // true board origin on the found plane
    Eigen::Vector4d true_plane;
    true_plane << n_true, -n_true.dot(p_true);
    const StereoFrame f = renderPlaneView(truth, true_plane, test::calibrationImaging(80 + t[0]));
    obs.push_back({"board at " + std::to_string(int(t[0])), b.plane, f.left[0], f.right[0]});
  }
  ProjectorCalibrator::Params p;
  p.projector_focal_px = 700;
  const ProjectorCalibrationResult r = ProjectorCalibrator(p).calibrate(truth, obs);
  std::printf("%s", r.report().c_str());
  EXPECT_TRUE(r.pinhole);
  EXPECT_GT(r.correspondence_margin, 3.0);
  EXPECT_LT(r.plane_fit_rms_mm, 0.1);
  EXPECT_LT(r.model_rms_mm, 0.1);
  EXPECT_LT((r.projector.centre() - truth.projector().centre()).norm(), 2.0);
  EXPECT_LT(std::abs(r.projector.pattern().period_px / truth.projector().pattern().period_px - 1), 2e-3);
}

TEST(ProjectorCalibration, RefusesUnusableInput) {
  const StereoMoireRig truth = makeSeedRig();
  const ProjectorCalibrator cal;
  const std::string dark = errorOf([&] {
    cal.calibrate(truth, {{"dark", planeAtDistance(500), blank(30), blank(30)}, {"dark2", planeAtDistance(600), blank(30), blank(30)}});
  });
  EXPECT_NE(dark.find("plane view 'dark': only 0 stripe lines"), std::string::npos) << dark;
  const std::string size = errorOf([&] {
    cal.calibrate(truth, {{"small", planeAtDistance(500), cv::Mat(100, 100, CV_8U, cv::Scalar(0)), cv::Mat()},
                          {"b", planeAtDistance(600), blank(), blank()}});
  });
  EXPECT_NE(size.find("ImageError"), std::string::npos) << size;
  EXPECT_THROW(planeAtDistance(-5), ParameterError);
  EXPECT_THROW(planeFromBoard(truth.left(), blank(), ChessboardDetector::Params(), 25.0), CalibrationError);
}
