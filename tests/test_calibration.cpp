// Calibration against known truth on the virtual rig: stereo cameras from rendered chessboard
// views (Zhang), the projector from stripe views of flat planes.
#include "moire_pcl/calibration/stereo_calibrator.h"
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/simulation/calibration_targets.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

using namespace moire_pcl;

namespace {

ImagingParams boardImaging() {
  ImagingParams im;
  im.supersampling = 2;
  im.read_noise_gl = 1.5;
  im.seed = 11;
  return im;
}

}  // namespace

TEST(StereoCalibration, RecoversTheSeedRigFromRenderedBoards) {
  const StereoMoireRig truth = makeSeedRig();
  const ChessboardTarget board;
  const auto poses = randomBoardPoses(truth, board, 12);
  const auto views = renderChessboardViews(truth, board, poses, boardImaging());
  std::vector<cv::Mat> L, R;
  for (const auto& v : views) {
    L.push_back(v.left[0]);
    R.push_back(v.right[0]);
  }
  StereoCalibrator::Params p;
  p.square_mm = board.square_mm;
  const StereoCalibrationResult r = StereoCalibrator(p).calibrate(L, R);
  std::printf("%s", r.report().c_str());
  const double f = truth.left().fx();
  EXPECT_EQ(r.used_views, views.size());
  EXPECT_LT(std::abs(r.rig.left().fx() / f - 1), 1e-3);
  EXPECT_LT(std::abs(r.rig.left().fy() / f - 1), 1e-3);
  EXPECT_LT(std::abs(r.rig.right().fx() / f - 1), 1e-3);
  EXPECT_LT(std::abs(r.rig.right().fy() / f - 1), 1e-3);
  EXPECT_NEAR(r.baseline_mm, truth.baseline(), 0.05);
  EXPECT_LT(r.rms_stereo_px, 0.2);
  EXPECT_LT(r.rms_left_px, 0.2);
}
