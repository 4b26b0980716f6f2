// Camera, projector and rig geometry: round trips and the paper's projection matrices.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/simulation/paper_scenes.h"

#include "moire_pcl/geometry/code_rectification.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <cmath>

using namespace moire_pcl;

namespace {
Eigen::Matrix3d K(double f, double cx, double cy, double s = 0) {
  Eigen::Matrix3d k;
  k << f, s, cx, 0, f * 1.01, cy, 0, 0, 1;
  return k;
}
}  // namespace

TEST(CameraModel, ProjectBackprojectRoundTripWithoutDistortion) {
  const CameraModel cam(K(800, 320, 240, 0.5), {}, cv::Size(640, 480));
  for (double u : {0.0, 13.3, 320.0, 639.0})
    for (double v : {0.0, 240.5, 479.0}) {
      const Eigen::Vector3d ray = cam.backproject({u, v});
      EXPECT_DOUBLE_EQ(ray.z(), 1.0);
      Eigen::Vector2d px;
      ASSERT_TRUE(cam.project(ray * 733.0, px));
      EXPECT_NEAR(px.x(), u, 1e-9);
      EXPECT_NEAR(px.y(), v, 1e-9);
    }
}

TEST(CameraModel, ProjectBackprojectRoundTripWithDistortion) {
  for (const std::vector<double>& d :
       {std::vector<double>{-0.26, 0.08, 0.001, -0.0005, 0.02}, std::vector<double>{0.1, -0.05, 0, 0},
        std::vector<double>{-0.2, 0.05, 0.001, 0.001, 0.0, 0.01, 0.002, 0.0}}) {
    const CameraModel cam(K(536, 342, 235), d, cv::Size(640, 480));
    ASSERT_TRUE(cam.hasDistortion());
    for (double u : {5.0, 100.0, 342.0, 600.0})
      for (double v : {5.0, 235.0, 470.0}) {
        const Eigen::Vector3d ray = cam.backproject({u, v});
        Eigen::Vector2d px;
        ASSERT_TRUE(cam.project(ray * 500.0, px));
        EXPECT_NEAR(px.x(), u, 1e-6) << "distortion with " << d.size() << " coefficients";
        EXPECT_NEAR(px.y(), v, 1e-6);
      }
  }
}

TEST(CameraModel, PointsBehindTheCameraDoNotProject) {
  const CameraModel cam(K(800, 320, 240), {}, cv::Size(640, 480));
  Eigen::Vector2d px(-7, -7);
  EXPECT_FALSE(cam.project({0, 0, -10}, px));
  EXPECT_FALSE(cam.project({0, 0, 0}, px));
  EXPECT_EQ(px.x(), -7);
}

TEST(CameraModel, RejectsUnsupportedDistortionLength) {
  EXPECT_THROW(CameraModel(K(800, 320, 240), {0.1, 0.2, 0.3}, cv::Size(640, 480)), ParameterError);
}

TEST(ProjectorModel, LightPlanesContainTheProjectorCentreAndTheirEdgeColumn) {
  const StereoMoireRig rig = makeSeedRig();
  const ProjectorModel& p = rig.projector();
  const auto planes = rig.lightPlanes();
  ASSERT_GT(planes.size(), 10u);
  for (const LightPlane& lp : planes) {
    EXPECT_NEAR(lp.coefficients.head<3>().norm(), 1.0, 1e-12);
    EXPECT_NEAR(lp.signedDistance(p.centre()), 0.0, 1e-9);
    // A point on the plane projects onto the plane's column, whatever its row and depth.
    for (double z : {300.0, 900.0})
      for (double vp : {10.0, 400.0}) {
        const Eigen::Vector3d Xp((lp.column - p.K()(0, 2)) / p.K()(0, 0) * z, (vp - p.K()(1, 2)) / p.K()(1, 1) * z, z);
        const Eigen::Vector3d X = p.R().transpose() * (Xp - p.T());
        EXPECT_NEAR(lp.signedDistance(X), 0.0, 1e-9);
        Eigen::Vector2d uv;
        ASSERT_TRUE(p.project(X, uv));
        EXPECT_NEAR(uv.x(), lp.column, 1e-9);
      }
  }
  // Ordered by column, alternating rising / falling, positive side = larger columns.
  for (size_t k = 1; k < planes.size(); ++k) {
    EXPECT_GT(planes[k].column, planes[k - 1].column);
    EXPECT_NE(planes[k].edge, planes[k - 1].edge);
    EXPECT_EQ(planes[k].index, static_cast<int>(k));
    Eigen::Vector2d uv;
    const Eigen::Vector3d X(0, 0, 550);
    ASSERT_TRUE(p.project(X, uv));
    EXPECT_EQ(planes[k].signedDistance(X) > 0, uv.x() > planes[k].column);
  }
}

TEST(ProjectorModel, StripePatternMatchesTheConvention) {
  FringePattern f;
  f.period_px = 20;
  f.duty = 0.4;
  f.offset_px = 3;
  // lit where frac((u - offset) / period) < duty
  EXPECT_DOUBLE_EQ(f.value(3.5), 1.0);
  EXPECT_DOUBLE_EQ(f.value(3 + 7.9), 1.0);
  EXPECT_DOUBLE_EQ(f.value(3 + 8.1), 0.0);
  EXPECT_DOUBLE_EQ(f.value(3 + 19.9), 0.0);
  EXPECT_DOUBLE_EQ(f.value(3 - 0.1), 0.0);
  // Blur keeps the edge at the half level.
  EXPECT_NEAR(f.value(3.0, 0.8), 0.5, 1e-6);
  EXPECT_NEAR(f.value(11.0, 0.8), 0.5, 1e-6);
  f.type = PatternType::Sinusoid;
  f.steps = 4;
  EXPECT_NEAR(f.value(3.0, 0.0, 0), 1.0, 1e-12);
  EXPECT_NEAR(f.value(3.0, 0.0, 2), 0.0, 1e-12);
  EXPECT_NEAR(f.value(8.0, 0.0, 1), 1.0, 1e-12);  // shifted by a quarter period
}

TEST(StereoMoireRig, ProjectionMatricesAreThePapersML_MR) {
  const StereoMoireRig rig = makeSeedRig();
  const auto ML = rig.leftProjectionMatrix(), MR = rig.rightProjectionMatrix();
  for (const Eigen::Vector3d X : {Eigen::Vector3d(10, -20, 450), Eigen::Vector3d(-100, 60, 700)}) {
    const Eigen::Vector3d l = ML * X.homogeneous(), r = MR * X.homogeneous();
    Eigen::Vector2d pl, pr;
    ASSERT_TRUE(rig.left().project(X, pl));
    ASSERT_TRUE(rig.right().project(rig.toRight(X), pr));
    EXPECT_NEAR(l.x() / l.z(), pl.x(), 1e-9);
    EXPECT_NEAR(r.x() / r.z(), pr.x(), 1e-9);
    EXPECT_NEAR(r.y() / r.z(), pr.y(), 1e-9);
    // Eq. (4): z = T f / d on the parallel seed rig.
    EXPECT_NEAR(rig.baseline() * rig.left().fx() / (pl.x() - pr.x()), X.z(), 1e-9);
  }
  EXPECT_NEAR(rig.baseline(), 13.0, 1e-12);
  EXPECT_TRUE(rig.isRowAligned());
}

TEST(StereoMoireRig, SeedRigFringeWidthOnTheReferencePlane) {
  for (double width : {40.0, 70.0, 130.0}) {
    SeedRigParams p;
    p.fringe_width_mm = width;
    const StereoMoireRig rig = makeSeedRig(p);
    // Two consecutive rising planes cut the reference plane (z = 550) `width` apart in x.
    const auto& planes = rig.lightPlanes();
    const Eigen::Vector3d o(0, 0, 550), dx = Eigen::Vector3d::UnitX();
    std::vector<double> xs;
    for (const auto& lp : planes)
      if (lp.edge == EdgeType::Rising) xs.push_back(lp.intersect(o, dx));
    ASSERT_GE(xs.size(), 3u);
    EXPECT_NEAR(xs[2] - xs[1], width, 1e-6);
  }
}

TEST(StereoRectification, RowAlignedRigIsUsedAsItIs) {
  const StereoMoireRig rig = makeSeedRig();
  const StereoRectification r(rig);
  EXPECT_TRUE(r.isIdentity());
  EXPECT_DOUBLE_EQ(r.baseline(), 13.0);
  EXPECT_DOUBLE_EQ(r.fx(), 800.0);
  EXPECT_TRUE(r.rotation().isIdentity());
}

TEST(StereoRectification, GeneralRigRectifiesToCommonRows) {
  StereoMoireRig rig = makeSeedRig();
  Eigen::Matrix3d R = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  rig.setCameras(CameraModel(rig.left().K(), {-0.2, 0.05, 0.001, 0, 0}, rig.left().imageSize()),
                 CameraModel(rig.right().K(), {-0.18, 0.04, 0, 0.001, 0}, rig.right().imageSize()), R,
                 Eigen::Vector3d(-13, 0.4, 0.3));
  const StereoRectification r(rig);
  EXPECT_FALSE(r.isIdentity());
  EXPECT_NEAR(r.baseline(), Eigen::Vector3d(-13, 0.4, 0.3).norm(), 1e-6);
  // A point seen by both cameras lands on the same rectified row, and its rectified disparity
  // gives its depth (eq. 4) in the rectified frame.
  for (const Eigen::Vector3d X : {Eigen::Vector3d(20, -30, 500), Eigen::Vector3d(-80, 50, 650)}) {
    const Eigen::Vector3d Xr = r.rotation() * X;
    const double yl = r.fy() * Xr.y() / Xr.z() + r.cy();
    const Eigen::Vector3d Xr2 = Xr - Eigen::Vector3d(r.baseline(), 0, 0);
    const double yr = r.fy() * Xr2.y() / Xr2.z() + r.cy();
    EXPECT_NEAR(yl, yr, 1e-9);
    const double d = (r.fx() * Xr.x() / Xr.z() + r.cxLeft()) - (r.fx() * Xr2.x() / Xr2.z() + r.cxRight());
    EXPECT_NEAR(r.fx() * r.baseline() / (d + r.cxRight() - r.cxLeft()), Xr.z(), 1e-6);
  }
}

TEST(StereoRectification, RightCameraOnTheLeftIsAnError) {
  StereoMoireRig rig = makeSeedRig();
  rig.setCameras(rig.left(), rig.right(), Eigen::Matrix3d::Identity(), Eigen::Vector3d(13, 0, 0));
  EXPECT_THROW(StereoRectification{rig}, RigError);
}

// Uncalibrated rectification from point matches: a pair with a rotated, shifted right camera (no
// common image rows), points of a tilted plane and a box; after it, matches share a row, the
// images keep their orientation, and disparities start where the params say.
TEST(UncalibratedRectification, AlignsTheRowsOfAnUnrectifiedPair) {
  const double f = 800, cx = 320, cy = 240;
  const cv::Matx33d K(f, 0, cx, 0, f, cy, 0, 0, 1);
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(0.02, -0.05, 0.03), R);  // right camera: yawed, pitched and rolled
  const cv::Vec3d t(-60, 3, 2);                   // mm, mostly along x
  cv::RNG rng(7);
  CodeCorrespondences m;
  for (int i = 0; i < 4000; ++i) {
    const double u = rng.uniform(20.0, 620.0), v = rng.uniform(20.0, 460.0);
    const double z = 700 + 0.3 * (u - cx) + (u > 300 && v > 200 ? -120 : 0);  // a plane and a box before it
    const cv::Vec3d X((u - cx) / f * z, (v - cy) / f * z, z);
    const cv::Vec3d xr = K * (R * X + t);
    const cv::Point2f pr(float(xr[0] / xr[2]), float(xr[1] / xr[2]));
    if (pr.x < 0 || pr.x > 639 || pr.y < 0 || pr.y > 479) continue;
    m.left.emplace_back(float(u + rng.gaussian(0.05)), float(v + rng.gaussian(0.05)));
    m.right.push_back(pr + cv::Point2f(float(rng.gaussian(0.05)), float(rng.gaussian(0.05))));
  }
  for (int i = 0; i < 200; ++i) {  // 5 % wrong matches
    m.left.emplace_back(float(rng.uniform(0.0, 640.0)), float(rng.uniform(0.0, 480.0)));
    m.right.emplace_back(float(rng.uniform(0.0, 640.0)), float(rng.uniform(0.0, 480.0)));
  }
  ASSERT_GT(m.size(), 3000u);
  UncalibratedRectification::Params p;
  p.min_disparity_px = 20;
  const UncalibratedRectification r = UncalibratedRectification::compute(m, {640, 480}, p);
  EXPECT_GT(r.inliers(), (m.size() - 200) * 9 / 10);
  EXPECT_LT(r.verticalRmsPx(), 0.2);
  EXPECT_NEAR(r.minDisparityPx(), 20.0, 1e-9);
  double worst = 0;
  for (size_t i = 0; i + 200 < m.size(); ++i) {
    const cv::Point2d a = r.rectifyLeft(m.left[i]), b = r.rectifyRight(m.right[i]);
    worst = std::max(worst, std::abs(a.y - b.y));
  }
  EXPECT_LT(worst, 1.0);
  // Orientation: left to right and top to bottom stay so.
  const cv::Point2d o = r.rectifyLeft({320, 240}), px = r.rectifyLeft({330, 240}), py = r.rectifyLeft({320, 250});
  EXPECT_GT(px.x - o.x, 5.0);
  EXPECT_GT(py.y - o.y, 5.0);
  // The box is nearer: larger disparity than the plane beside it.
  double box = 0, plane = 0;
  int nb = 0, np = 0;
  for (size_t i = 0; i + 200 < m.size(); ++i) {
    const double d = r.rectifyLeft(m.left[i]).x - r.rectifyRight(m.right[i]).x;
    if (m.left[i].x > 310 && m.left[i].x < 330 && m.left[i].y > 250) box += d, ++nb;
    if (m.left[i].x > 270 && m.left[i].x < 290 && m.left[i].y > 250) plane += d, ++np;
  }
  ASSERT_GT(nb, 5);
  ASSERT_GT(np, 5);
  EXPECT_GT(box / nb, plane / np + 3.0);
  // Warping keeps the size and type.
  const cv::Mat w = r.warpLeft(cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000)));
  EXPECT_EQ(w.type(), CV_16UC1);
  EXPECT_EQ(w.size(), cv::Size(640, 480));
  EXPECT_THROW(r.warpRight(cv::Mat(10, 10, CV_8UC1)), ImageError);
}

TEST(UncalibratedRectification, RefusesTooFewOrInconsistentMatches) {
  CodeCorrespondences few;
  for (int i = 0; i < 20; ++i) {
    few.left.emplace_back(float(i * 10), float(i * 7 % 50));
    few.right.emplace_back(float(i * 10 - 5), float(i * 7 % 50));
  }
  EXPECT_THROW(UncalibratedRectification::compute(few, {640, 480}), CalibrationError);
  cv::RNG rng(3);
  CodeCorrespondences noise;
  for (int i = 0; i < 2000; ++i) {
    noise.left.emplace_back(float(rng.uniform(0.0, 640.0)), float(rng.uniform(0.0, 480.0)));
    noise.right.emplace_back(float(rng.uniform(0.0, 640.0)), float(rng.uniform(0.0, 480.0)));
  }
  EXPECT_THROW(UncalibratedRectification::compute(noise, {640, 480}), CalibrationError);
  UncalibratedRectification::Params bad;
  bad.ransac_threshold_px = 0;
  EXPECT_THROW(UncalibratedRectification::compute(noise, {640, 480}, bad), ParameterError);
  EXPECT_THROW(UncalibratedRectification().warpLeft(cv::Mat(4, 4, CV_8UC1)), ParameterError);
}

// One match per (column, row) code both views see, at each view's centroid of that code.
TEST(UncalibratedRectification, CodeCentroidsMatchEqualCodes) {
  cv::Mat lc(4, 6, CV_32S, cv::Scalar(-1)), lr = lc.clone(), rc = lc.clone(), rr = lc.clone();
  // Code (2, 1) on two left pixels (x 1 and 2 of row 0) and one right pixel (x 4, row 3).
  lc.at<int>(0, 1) = lc.at<int>(0, 2) = 2;
  lr.at<int>(0, 1) = lr.at<int>(0, 2) = 1;
  rc.at<int>(3, 4) = 2;
  rr.at<int>(3, 4) = 1;
  // Code (5, 0) only on the left; (2, 2) only on the right: no match.
  lc.at<int>(2, 2) = 5;
  lr.at<int>(2, 2) = 0;
  rc.at<int>(1, 1) = 2;
  rr.at<int>(1, 1) = 2;
  const CodeCorrespondences m = matchCodeCentroids(lc, lr, rc, rr);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_FLOAT_EQ(m.left[0].x, 1.5f);
  EXPECT_FLOAT_EQ(m.left[0].y, 0.0f);
  EXPECT_FLOAT_EQ(m.right[0].x, 4.0f);
  EXPECT_FLOAT_EQ(m.right[0].y, 3.0f);
  EXPECT_EQ(matchCodeCentroids(lc, lr, rc, rr, 2).size(), 0u);  // the right code has one pixel
  EXPECT_THROW(matchCodeCentroids(lc, lr, rc, cv::Mat(4, 6, CV_32F)), ImageError);
}
