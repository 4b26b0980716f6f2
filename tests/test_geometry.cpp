// Camera, projector and rig geometry: round trips and the paper's projection matrices.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/simulation/paper_scenes.h"

#include <gtest/gtest.h>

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
