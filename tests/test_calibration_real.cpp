// OpenCV's own stereo chessboard photos (../shared/data/real/opencv-stereo-chessboard, 13 pairs,
// 9x6 inner corners, square size unknown) against OpenCV's published calibration of them
// (PROVENANCE.md there): left fx = fy = 535.9, (cx, cy) = (342.3, 235.6), RMS 0.39 px,
// |T| = 3.34 squares. Skipped when the folder is absent.
#include "moire_pcl/calibration/stereo_calibrator.h"
#include "moire_pcl/geometry/rectification.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <unistd.h>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {
const fs::path kDir = fs::path(MOIRE_SHARED_DATA_DIR) / "opencv-stereo-chessboard";
}

TEST(RealChessboardPhotos, MatchOpenCVsPublishedCalibration) {
  if (!fs::exists(kDir / "left01.jpg")) GTEST_SKIP() << kDir << " is absent";
  const auto left = globFiles((kDir / "left*.jpg").string());
  const auto right = globFiles((kDir / "right*.jpg").string());
  ASSERT_EQ(left.size(), 13u);
  ASSERT_EQ(right.size(), 13u);
  StereoCalibrator::Params p;
  p.square_mm = 25.0;  // unknown; |T| is compared in squares
  const StereoCalibrationResult r = StereoCalibrator(p).calibrateFiles(left, right);
  std::printf("%s", r.report().c_str());
  EXPECT_EQ(r.used_views, 13u);  // all 13 pairs detected and used
  const CameraModel& L = r.rig.left();
  EXPECT_LT(std::abs(L.fx() / 535.9157 - 1), 0.01);
  EXPECT_LT(std::abs(L.fy() / 535.9157 - 1), 0.01);
  EXPECT_NEAR(L.cx(), 342.2832, 5.0);
  EXPECT_NEAR(L.cy(), 235.5708, 5.0);
  EXPECT_LT(r.rms_left_px, 0.5);
  EXPECT_NEAR(L.distortion()[0], -0.27, 0.05);  // strong barrel distortion
  const double squares = r.baseline_mm / p.square_mm;
  EXPECT_NEAR(squares, 3.34, 0.05);
  EXPECT_LT(r.rig.T().x(), 0);  // right camera on the right
  EXPECT_LT(r.rotation_deg, 1.0);
  EXPECT_LT(r.mean_rectified_row_error_px, 0.5);
  std::printf("left fx %.3f fy %.3f cx %.3f cy %.3f RMS %.3f px; |T| %.4f squares; rotation %.3f deg\n", L.fx(), L.fy(),
              L.cx(), L.cy(), r.rms_left_px, squares, r.rotation_deg);

  // The reconstruction's own rectification (maps precomputed once) makes the pairs row-aligned:
  // corners found again in the rectified images agree in y.
  const StereoRectification rect(r.rig);
  ASSERT_FALSE(rect.isIdentity());
  const ChessboardDetector det(p.board);
  double sum = 0;
  size_t n = 0, pairs = 0;
  for (const auto& v : r.views) {
    cv::Mat l = cv::imread(v.left_name, cv::IMREAD_GRAYSCALE), rr = cv::imread(v.right_name, cv::IMREAD_GRAYSCALE);
    cv::Mat lr, rrr;
    rect.rectifyLeft(l, lr);
    rect.rectifyRight(rr, rrr);
    std::vector<cv::Point2f> cl, cr;
    if (!det.detect(lr, cl) || !det.detect(rrr, cr)) continue;
    if ((cl.back() - cl.front()).dot(cr.back() - cr.front()) < 0) std::reverse(cr.begin(), cr.end());
    ++pairs;
    for (size_t k = 0; k < cl.size(); ++k, ++n) sum += std::abs(cl[k].y - cr[k].y);
  }
  EXPECT_GE(pairs, 11u);
  const double row_err = n ? sum / n : 1e9;
  std::printf("rectified images: mean |y_L - y_R| of re-detected corners %.3f px over %zu pairs\n", row_err, pairs);
  EXPECT_LT(row_err, 0.5);
}

TEST(RealChessboardPhotos, ImportOpenCVsIntrinsics) {
  if (!fs::exists(kDir / "intrinsics.yml")) GTEST_SKIP() << kDir << " is absent";
  // No extrinsics.yml ships with the samples: use our own R, T with stereo_calib's keys.
  const fs::path ext = fs::temp_directory_path() / ("moire_ext_" + std::to_string(::getpid()) + ".yml");
  {
    cv::FileStorage f(ext.string(), cv::FileStorage::WRITE);
    f << "R" << cv::Mat(cv::Matx33d::eye()) << "T" << cv::Mat(cv::Vec3d(-3.3442, 0.0417, 0.0528));
  }
  const StereoMoireRig rig =
      importOpenCvStereoCalibration((kDir / "intrinsics.yml").string(), ext.string(), cv::Size(640, 480), 25.0);
  fs::remove(ext);
  EXPECT_NEAR(rig.left().fx(), 534.8033, 1e-3);
  EXPECT_NEAR(rig.right().cx(), 334.5574, 1e-3);
  EXPECT_NEAR(rig.left().distortion()[0], 0.29589, 1e-4);
  EXPECT_NEAR(rig.baseline(), 3.345 * 25, 0.1);
}
