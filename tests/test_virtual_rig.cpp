// The virtual rig: geometry of the ground truth, shadows, radiometry, noise and bit depth.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/virtual_rig.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <thread>

using namespace moire_pcl;

TEST(Scene, IntersectionsAndClosestPoints) {
  const BoxShape box(Eigen::Vector3d(0, 0, 500), Eigen::Vector3d(100, 50, 40));
  Hit h;
  ASSERT_TRUE(box.intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.01, 0, 1)}, 0, 1e9, h));
  EXPECT_NEAR(h.point.z(), 480, 1e-9);
  EXPECT_EQ(h.face, 4);  // front (-z)
  EXPECT_NEAR(h.normal.z(), -1, 1e-12);
  EXPECT_NEAR((box.closestPoint({0, 0, 470}) - Eigen::Vector3d(0, 0, 480)).norm(), 0, 1e-12);
  EXPECT_NEAR((box.closestPoint({0, 0, 495}) - Eigen::Vector3d(0, 0, 480)).norm(), 0, 1e-12);  // inside

  const CylinderShape cyl(Eigen::Vector3d(0, -100, 500), Eigen::Vector3d::UnitY(), 35, 200);
  ASSERT_TRUE(cyl.intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1)}, 0, 1e9, h));
  EXPECT_NEAR(h.point.z(), 465, 1e-9);
  EXPECT_NEAR((cyl.closestPoint({50, 0, 500}) - Eigen::Vector3d(35, 0, 500)).norm(), 0, 1e-9);

  const SphereShape sph(Eigen::Vector3d(0, 0, 300), 50);
  ASSERT_TRUE(sph.intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1)}, 0, 1e9, h));
  EXPECT_NEAR(h.point.z(), 250, 1e-9);

  // A mesh: two triangles making a square at z = 400.
  const MeshShape mesh({{-50, -50, 400}, {50, -50, 400}, {50, 50, 400}, {-50, 50, 400}}, {{0, 1, 2}, {0, 2, 3}});
  ASSERT_TRUE(mesh.intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.05, -0.05, 1)}, 0, 1e9, h));
  EXPECT_NEAR(h.point.z(), 400, 1e-9);
  EXPECT_NEAR((mesh.closestPoint({10, 10, 420}) - Eigen::Vector3d(10, 10, 400)).norm(), 0, 1e-9);
  EXPECT_FALSE(mesh.intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.5, 0, 1)}, 0, 1e9, h));

  Scene scene;
  scene.add("box", std::make_shared<BoxShape>(box), 0.5);
  scene.add("ball", std::make_shared<SphereShape>(sph), 0.5);
  EXPECT_EQ(scene.surfaceCount(), 7);
  EXPECT_EQ(scene.surfaceName(scene.surfaceId("box", 4)), "box/front (-z)");
  EXPECT_TRUE(scene.occluded({0, 0, 0}, {0, 0, 600}));
  EXPECT_FALSE(scene.occluded({0, 200, 0}, {0, 200, 600}));
  EXPECT_THROW(scene.surfaceId("nothing"), SceneError);
}

TEST(Scene, MeshFromPlyFileThroughPcl) {
  // A unit square (two triangles) written as PLY in metres, loaded in mm and placed at 500 mm.
  pcl::PointCloud<pcl::PointXYZ> v;
  v.push_back({-0.1f, -0.1f, 0.f});
  v.push_back({0.1f, -0.1f, 0.f});
  v.push_back({0.1f, 0.1f, 0.f});
  v.push_back({-0.1f, 0.1f, 0.f});
  pcl::PolygonMesh mesh;
  pcl::toPCLPointCloud2(v, mesh.cloud);
  pcl::Vertices a, b;
  a.vertices = {0, 1, 2};
  b.vertices = {0, 2, 3};
  mesh.polygons = {a, b};
  TempDir d;
  ASSERT_EQ(pcl::io::savePLYFile(d.file("square.ply"), mesh), 0);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0, 0, 500);
  const auto shape = MeshShape::load(d.file("square.ply"), 1000.0, pose);
  EXPECT_EQ(shape->triangleCount(), 2u);
  Hit h;
  ASSERT_TRUE(shape->intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.1, 0.1, 1)}, 0, 1e9, h));
  EXPECT_NEAR(h.point.z(), 500, 1e-6);
  EXPECT_FALSE(shape->intersect(Ray{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.3, 0, 1)}, 0, 1e9, h));
  EXPECT_THROW(MeshShape::load(d.file("none.ply")), SceneError);
  EXPECT_THROW(MeshShape::load(d.file("square.stl")), SceneError);
}

TEST(VirtualRig, GroundTruthDepthOnAPlane) {
  PaperSceneParams p;
  p.plane_distance_mm = 600;
  const auto& s = test::rendered("paper-plane", p, "gt600");
  const CameraGroundTruth gt = s.rig->groundTruth(CameraId::Right);
  for (int v = 0; v < gt.depth.rows; v += 37)
    for (int u = 0; u < gt.depth.cols; u += 41) {
      EXPECT_NEAR(gt.depth.at<double>(v, u), 600.0, 1e-9);
      const cv::Vec3d X = gt.point.at<cv::Vec3d>(v, u);
      // The point projects back to its pixel in the right camera.
      Eigen::Vector2d px;
      ASSERT_TRUE(s.setup.rig.right().project(s.setup.rig.toRight({X[0], X[1], X[2]}), px));
      EXPECT_NEAR(px.x(), u, 1e-6);
      EXPECT_NEAR(px.y(), v, 1e-6);
    }
}

TEST(VirtualRig, ProjectorShadowsAreDarkAndMarked) {
  const auto& s = test::rendered("paper-env2");
  const CameraGroundTruth gt = s.rig->groundTruth(CameraId::Left);
  const int ref = s.setup.scene.surfaceId("reference");
  const cv::Mat& img = s.frame.left[0];
  int shadow = 0;
  double shadow_max = 0;
  for (int v = 0; v < img.rows; v += 4)
    for (int u = 0; u < img.cols; ++u)
      if (gt.surface.at<int>(v, u) == ref && !gt.lit.at<std::uint8_t>(v, u)) {
        ++shadow;
        shadow_max = std::max(shadow_max, double(img.at<std::uint8_t>(v, u)));
      }
  // The box, 262 mm left of the projector, shades a band of the reference plane that the left
  // camera sees; it gets ambient light only (20 x albedo 0.8 + noise).
  EXPECT_GT(shadow, 5000);
  EXPECT_LT(shadow_max, 16 + 6 * 2.0);
}

TEST(VirtualRig, RadiometryAndNoise) {
  PaperSceneParams p;
  p.imaging.read_noise_gl = 3.0;
  p.plane_distance_mm = 550;
  const auto& s = test::rendered("paper-plane", p, "radiometry");
  const cv::Mat& img = s.frame.left[0];
  const CameraGroundTruth gt = s.rig->groundTruth(CameraId::Left);
  const FringePattern& pat = s.setup.rig.projector().pattern();
  // Pixels well inside lit stripes: albedo * (ambient + level * cos * falloff); a noise sample.
  std::vector<double> lit_diff;
  for (int v = 100; v < 380; v += 3)
    for (int u = 100; u < 540; ++u) {
      const double col = gt.projector_column.at<double>(v, u);
      const double f = (col - pat.offset_px) / pat.period_px - std::floor((col - pat.offset_px) / pat.period_px);
      if (f > 0.15 && f < 0.35) lit_diff.push_back(img.at<std::uint8_t>(v, u));
    }
  ASSERT_GT(lit_diff.size(), 1000u);
  double mean = 0;
  for (double d : lit_diff) mean += d;
  mean /= lit_diff.size();
  // White-ish plane (albedo 0.8) facing the projector at ~25 deg incidence, 550..610 mm away.
  EXPECT_GT(mean, 0.8 * (20 + 180 * 0.75));
  EXPECT_LT(mean, 0.8 * (20 + 180 * 1.05));
  // Noise: difference of two frames with different seeds.
  const cv::Mat a = s.rig->renderImage(CameraId::Left, 0, 11), b = s.rig->renderImage(CameraId::Left, 0, 12);
  cv::Mat d;
  cv::subtract(a, b, d, cv::noArray(), CV_32F);
  cv::Scalar m, sd;
  cv::meanStdDev(d, m, sd);
  EXPECT_NEAR(sd[0] / std::sqrt(2.0), 3.0, 0.2);
  // Same seed, same image: rendering is deterministic.
  const cv::Mat c = s.rig->renderImage(CameraId::Left, 0, 11);
  EXPECT_EQ(cv::norm(a, c, cv::NORM_INF), 0.0);
}

TEST(VirtualRig, StaticSceneIsRenderedOnceThenEachFrameOnlyDrawsItsNoise) {
  PaperSceneParams p;
  p.imaging.supersampling = 2;
  const SimulatedSetup s = makePaperScene("paper-env2", p);
  const VirtualRig warm(s.rig, s.scene, s.imaging);
  const StereoFrame f0 = warm.render(0);
  // From the cache, from two threads at once: the same bytes as a rig that renders frame 5 first.
  StereoFrame a, b;
  std::thread t1([&] { a = warm.render(5); }), t2([&] { b = VirtualRig(warm).render(5); });
  t1.join();
  t2.join();
  const StereoFrame fresh = VirtualRig(s.rig, s.scene, s.imaging).render(5);
  for (const StereoFrame* f : {&a, &b}) {
    EXPECT_EQ(cv::norm(f->left[0], fresh.left[0], cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(f->right[0], fresh.right[0], cv::NORM_INF), 0.0);
  }
  // Another frame is another noise draw over the same noise-free image (read noise 2 gl).
  cv::Mat d;
  cv::subtract(fresh.left[0], f0.left[0], d, cv::noArray(), CV_32F);
  cv::Scalar m, sd;
  cv::meanStdDev(d, m, sd);
  EXPECT_NEAR(m[0], 0.0, 0.05);
  EXPECT_NEAR(sd[0] / std::sqrt(2.0), s.imaging.read_noise_gl, 0.25);
}

TEST(VirtualRig, AdaptiveSupersamplingStaysWithinItsTolerance) {
  PaperSceneParams p;
  p.imaging.supersampling = 3;
  p.imaging.read_noise_gl = 0;
  p.imaging.bit_depth = 16;  // 1/257 gl steps: the difference is measurable
  const SimulatedSetup s = makePaperScene("paper-env2", p);
  ImagingParams adaptive = s.imaging;
  adaptive.adaptive_tolerance_gl = 0.25;
  const StereoFrame full = VirtualRig(s.rig, s.scene, s.imaging).render(0);
  const StereoFrame fast = VirtualRig(s.rig, s.scene, adaptive).render(0);
  for (int c = 0; c < 2; ++c) {
    const cv::Mat& a = c == 0 ? full.left[0] : full.right[0];
    const cv::Mat& b = c == 0 ? fast.left[0] : fast.right[0];
    cv::Mat d;
    cv::absdiff(a, b, d);
    double mx;
    cv::minMaxLoc(d, nullptr, &mx);
    EXPECT_LE(mx / 257.0, 0.25) << (c == 0 ? "left" : "right");
  }
  adaptive.adaptive_tolerance_gl = -1;
  EXPECT_THROW(VirtualRig(s.rig, s.scene, adaptive), ParameterError);
}

TEST(VirtualRig, SixteenBitAndBlurredEdges) {
  PaperSceneParams p;
  p.imaging.bit_depth = 16;
  p.imaging.read_noise_gl = 0;
  const auto& s = test::rendered("paper-plane", p, "16bit");
  const cv::Mat& img = s.frame.left[0];
  ASSERT_EQ(img.type(), CV_16UC1);
  double mn, mx;
  cv::minMaxLoc(img, &mn, &mx);
  EXPECT_GT(mx, 100 * 257.0);
  // Supersampling and blur give an edge several intermediate levels (no hard step).
  int intermediate = 0;
  const auto* row = img.ptr<std::uint16_t>(240);
  for (int u = 0; u < img.cols; ++u)
    if (row[u] > 40 * 257 && row[u] < 120 * 257) ++intermediate;
  EXPECT_GE(intermediate, 2 * 10);  // >= 2 pixels per edge on ~10 edges
}

TEST(VirtualRig, ParametersAreValidated) {
  const StereoMoireRig rig = makeSeedRig();
  Scene scene;
  ImagingParams p;
  p.supersampling = 0;
  EXPECT_THROW(VirtualRig(rig, scene, p), ParameterError);
  p = {};
  p.bit_depth = 12;
  EXPECT_THROW(VirtualRig(rig, scene, p), ParameterError);
  EXPECT_THROW(makePaperScene("paper-env9"), SceneError);
}
