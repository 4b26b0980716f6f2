// The random scene family (simulation/random_scenes.h), the method-independent correspondence
// judge (GroundTruthEvaluator::correspondenceOf) and the family evaluation and its app.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/family_evaluation.h"
#include "moire_pcl/evaluation/row_picture.h"
#include "moire_pcl/simulation/virtual_rig.h"
#include "moire_pcl/simulation/random_scenes.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>

using namespace moire_pcl;
using moire_pcl::test::runApp;
using moire_pcl::test::TempDir;

namespace {

// Small images and one ray per pixel: the geometry of the family, cheaply.
RandomFamilyParams smallFamily() {
  RandomFamilyParams p = RandomFamilyParams::quick();
  p.image_sizes = {{320, 240}};
  p.supersampling = 1;
  return p;
}

std::string fileText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Left-image stripe period at the aim point, measured on the final rig: projector columns and
// left-image columns of two points on the plane facing the cameras through the aim point.
double measuredPeriodPx(const StereoMoireRig& rig, const Eigen::Vector3d& A) {
  const double h = 0.25;  // mm
  const Eigen::Vector3d a = A - Eigen::Vector3d(h, 0, 0), b = A + Eigen::Vector3d(h, 0, 0);
  Eigen::Vector2d pa, pb, la, lb;
  EXPECT_TRUE(rig.projector().project(a, pa) && rig.projector().project(b, pb));
  EXPECT_TRUE(rig.left().project(a, la) && rig.left().project(b, lb));
  return rig.projector().pattern().period_px * std::abs((lb.x() - la.x()) / (pb.x() - pa.x()));
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

TEST(RandomScenes, SameSeedSameSceneAndImageBytes) {
  TempDir d;
  RandomSceneInfo i1, i2;
  const SimulatedSetup a = makeRandomScene(42, smallFamily(), &i1);
  const SimulatedSetup b = makeRandomScene(42, smallFamily(), &i2);
  EXPECT_EQ(a.description, b.description);
  EXPECT_EQ(a.name, "random-42");
  a.rig.save(d.file("a.yml"));
  b.rig.save(d.file("b.yml"));
  EXPECT_EQ(fileText(d.file("a.yml")), fileText(d.file("b.yml")));
  EXPECT_FALSE(fileText(d.file("a.yml")).empty());
  EXPECT_EQ(i1.cameras_only.min_depth_mm, i2.cameras_only.min_depth_mm);
  EXPECT_EQ(i1.stereo_moire.max_depth_mm, i2.stereo_moire.max_depth_mm);
  EXPECT_EQ(a.imaging.seed, b.imaging.seed);
  EXPECT_EQ(a.scene.objects().size(), b.scene.objects().size());

  const StereoFrame fa = VirtualRig(a.rig, a.scene, a.imaging).render(0);
  const StereoFrame fb = VirtualRig(b.rig, b.scene, b.imaging).render(0);
  ASSERT_EQ(fa.left.size(), 1u);
  for (int cam = 0; cam < 2; ++cam) {
    const cv::Mat& x = cam ? fa.right.front() : fa.left.front();
    const cv::Mat& y = cam ? fb.right.front() : fb.left.front();
    ASSERT_EQ(x.size(), cv::Size(320, 240));
    ASSERT_EQ(x.type(), y.type());
    EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0) << "camera " << cam;
    EXPECT_GT(cv::countNonZero(x > 30), 320 * 240 / 50) << "the scene is lit and seen";
  }
  // Another seed is another scene.
  EXPECT_NE(makeRandomScene(43, smallFamily()).description, a.description);
}

TEST(RandomScenes, FamilyIsPinned) {
  // Reports list scenes by seed; a change of the generator would silently change them all. If the
  // family is changed on purpose, update these values and regenerate the reports.
  RandomSceneInfo info;
  const SimulatedSetup s = makeRandomScene(1, RandomFamilyParams::quick(), &info);
  EXPECT_EQ(s.description,
            "640x480 f 817 px, b 34.4 mm, projector x +168 z -17 mm yaw -12.4 deg, period 15.0 px (duty 0.51); "
            "1 object at 572 mm (box), background tilted 27 deg; ambient 11 gl, level 200 gl, blur 0.49 px, "
            "noise 0.5 gl");
  EXPECT_NEAR(info.cameras_only.min_depth_mm, 403.5138, 1e-3);
  EXPECT_NEAR(info.cameras_only.max_depth_mm, 1144.0272, 1e-3);
  EXPECT_NEAR(s.rig.projector().pattern().offset_px, 18.95900, 1e-4);
  EXPECT_NEAR(s.rig.projector().K()(0, 0), 1188.1067, 1e-3);
  EXPECT_NEAR(info.objects.at(0).centre.x(), 52.47137, 1e-4);
  EXPECT_EQ(s.imaging.seed, 8961645492274472370ull);
}

TEST(RandomScenes, RangesOverTwoHundredSeeds) {
  const RandomFamilyParams p;  // the full family
  std::vector<double> object_share, periods, baselines;
  int with_background = 0, left_side = 0;
  for (std::uint64_t seed = 1000; seed < 1200; ++seed) {
    RandomSceneInfo info;
    const SimulatedSetup s = makeRandomScene(seed, p, &info);
    SCOPED_TRACE("seed " + std::to_string(seed) + ": " + s.description);
    const StereoMoireRig& rig = s.rig;
    // Cameras: a standard size, focal in range, parallel, baseline in range.
    const cv::Size size = rig.left().imageSize();
    EXPECT_NE(std::find(p.image_sizes.begin(), p.image_sizes.end(), size), p.image_sizes.end());
    EXPECT_GE(rig.left().fx(), 500.0);
    EXPECT_LE(rig.left().fx(), 1500.0);
    EXPECT_TRUE(rig.R().isApprox(Eigen::Matrix3d::Identity(), 0));
    EXPECT_EQ(rig.T().y(), 0.0);
    EXPECT_EQ(rig.T().z(), 0.0);
    EXPECT_GE(rig.baseline(), 7.0);
    EXPECT_LE(rig.baseline(), 50.0);
    EXPECT_TRUE(rig.isRowAligned());
    baselines.push_back(rig.baseline());
    // Projector: to the side, a little behind or ahead, aimed at the scene centre +- 4 degrees.
    ASSERT_TRUE(rig.hasProjector());
    const Eigen::Vector3d C = rig.projector().centre();
    EXPECT_GE(std::abs(C.x()), 120.0);
    EXPECT_LE(std::abs(C.x()), 350.0);
    EXPECT_LE(std::abs(C.z()), 40.0 + 1e-9);
    left_side += C.x() < 0;
    const double cos_aim = rig.projector().axis().dot((info.aim_point - C).normalized());
    const double aim_deg = std::acos(std::clamp(cos_aim, -1.0, 1.0)) * 180 / M_PI;
    EXPECT_LE(aim_deg, 4.0 + 1e-6);
    // Stripes: period in the image at the scene centre, duty.
    const double period = measuredPeriodPx(rig, info.aim_point);
    EXPECT_GE(period, 8.0 * (1 - 1e-6));
    EXPECT_LE(period, 100.0 * (1 + 1e-6));
    EXPECT_NEAR(period, info.period_image_px, 1e-3 * info.period_image_px);
    periods.push_back(period);
    EXPECT_GE(rig.projector().pattern().duty, 0.3);
    EXPECT_LE(rig.projector().pattern().duty, 0.7);
    // Imaging.
    EXPECT_GE(s.imaging.ambient_level_gl, 0.0);
    EXPECT_LE(s.imaging.ambient_level_gl, 40.0);
    EXPECT_GE(s.imaging.camera_blur_px, 0.4);
    EXPECT_LE(s.imaging.camera_blur_px, 1.2);
    EXPECT_GE(s.imaging.read_noise_gl, 0.5);
    EXPECT_LE(s.imaging.read_noise_gl, 3.0);
    EXPECT_LE(s.imaging.projector_blur_px, 0.1 * rig.projector().pattern().period_px + 1e-12);
    // Objects: 1-6, centres in the depth range and inside the image.
    int objects = 0;
    for (const RandomObjectInfo& o : info.objects) {
      if (o.kind == "background") {
        ++with_background;
        EXPECT_LE(o.tilt_deg, 30.0 + 1e-9);
        continue;
      }
      ++objects;
      EXPECT_GE(o.centre.z(), 300.0);
      EXPECT_LE(o.centre.z(), 1500.0);
      EXPECT_GE(o.albedo, 0.2);
      EXPECT_LE(o.albedo, 1.0);
      if (o.kind == "plane") EXPECT_LE(o.tilt_deg, 60.0 + 1e-9);
      Eigen::Vector2d px;
      ASSERT_TRUE(rig.left().project(o.centre, px));
      EXPECT_TRUE(rig.left().contains(px));
    }
    EXPECT_GE(objects, 1);
    EXPECT_LE(objects, 6);
    // What the left camera sees (an independent coarse grid): objects on a fair share of the
    // pixels, and the projector's image covers (nearly) every seen point.
    int cells = 0, object_cells = 0, seen = 0, covered = 0;
    for (int gy = 0; gy < 30; ++gy)
      for (int gx = 0; gx < 40; ++gx) {
        const Eigen::Vector2d px((gx + 0.37) * size.width / 40.0, (gy + 0.61) * size.height / 30.0);
        ++cells;
        Hit hit;
        int object = -1;
        if (!s.scene.intersect(Ray{Eigen::Vector3d::Zero(), rig.left().backproject(px)}, 1e-6, 1e9, hit, &object))
          continue;
        ++seen;
        if (s.scene.objects()[object].name != "background") ++object_cells;
        Eigen::Vector2d uv;
        if (rig.projector().project(hit.point, uv) && rig.projector().contains(uv)) ++covered;
      }
    const double share = double(object_cells) / cells;
    EXPECT_GE(share, 0.01);
    object_share.push_back(share);
    EXPECT_GE(covered, 0.97 * seen);
  }
  EXPECT_GE(median(object_share), 0.08);
  // Both sides, with and without background, and the ranges actually spanned.
  EXPECT_GT(left_side, 60);
  EXPECT_LT(left_side, 140);
  EXPECT_GT(with_background, 60);
  EXPECT_LT(with_background, 140);
  EXPECT_LT(*std::min_element(periods.begin(), periods.end()), 10.0);
  EXPECT_GT(*std::max_element(periods.begin(), periods.end()), 80.0);
  EXPECT_LT(*std::min_element(baselines.begin(), baselines.end()), 9.0);
  EXPECT_GT(*std::max_element(baselines.begin(), baselines.end()), 48.0);
}

TEST(RandomScenes, WorkingRangesAreThreePeriodWindowsHoldingTheScene) {
  const RandomFamilyParams p = RandomFamilyParams::quick();
  int wider = 0;
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    RandomSceneInfo info;
    const SimulatedSetup s = makeRandomScene(seed, p, &info);
    SCOPED_TRACE("seed " + std::to_string(seed) + ": " + s.description);
    const double fb = s.rig.left().fx() * s.rig.baseline(), P = info.period_image_px;
    const double span = fb / info.true_min_depth_mm - fb / info.true_max_depth_mm;
    for (const WorkingRange& w : {info.cameras_only, info.stereo_moire}) {
      ASSERT_GT(w.min_depth_mm, 0.0);
      ASSERT_GT(w.max_depth_mm, w.min_depth_mm);
      const double width = fb / w.min_depth_mm - fb / w.max_depth_mm;
      if (span < 3 * P) EXPECT_NEAR(width, 3 * P, 1e-6 * P);
      else EXPECT_NEAR(width, span, 1e-6 * span);
      EXPECT_LE(w.min_depth_mm, info.true_min_depth_mm);
      EXPECT_GE(w.max_depth_mm, info.true_max_depth_mm);
    }
    wider += span > 3 * P;
    // Every depth the left camera sees (a grid the generator did not use) lies in the window.
    for (int gy = 0; gy < 24; ++gy)
      for (int gx = 0; gx < 32; ++gx) {
        const Eigen::Vector2d px((gx + 0.5) * 640 / 32.0 - 0.5, (gy + 0.5) * 480 / 24.0 - 0.5);
        Hit hit;
        if (!s.scene.intersect(Ray{Eigen::Vector3d::Zero(), s.rig.left().backproject(px)}, 1e-6, 1e9, hit)) continue;
        EXPECT_GE(hit.point.z(), info.cameras_only.min_depth_mm);
        EXPECT_LE(hit.point.z(), info.cameras_only.max_depth_mm);
      }
    // The cameras-only variant: same cameras, no projector.
    const StereoMoireRig c = camerasOnly(s.rig);
    EXPECT_FALSE(c.hasProjector());
    EXPECT_TRUE(c.lightPlanes().empty());
    EXPECT_EQ(c.left().K(), s.rig.left().K());
    EXPECT_EQ(c.T(), s.rig.T());
  }
  EXPECT_LT(wider, 60) << "most scenes fit in three periods";
}

// The order spacing is what the discrete light planes give: the right camera's ray through the
// scene centre meets the planes of one edge type one after the other; their left-image positions
// next to the scene centre are that far apart. And it shrinks with the stereo baseline.
TEST(RandomScenes, OrderSpacingIsTheLeftImageDistanceBetweenAdjacentPlanes) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    RandomSceneInfo info;
    const SimulatedSetup s = makeRandomScene(seed, RandomFamilyParams::quick(), &info);
    const StereoMoireRig& rig = s.rig;
    ASSERT_TRUE(std::isfinite(info.order_spacing_px)) << seed;
    EXPECT_DOUBLE_EQ(info.order_spacing_px, orderSpacingAt(rig, info.aim_point));
    const Eigen::Vector3d o = rig.rightCentre(), dir = (info.aim_point - o).normalized();
    const double t0 = (info.aim_point - o).norm();
    // Rising planes by column; the one whose crossing is nearest the scene centre, and its neighbours.
    std::vector<const LightPlane*> rising;
    for (const LightPlane& lp : rig.lightPlanes())
      if (lp.edge == EdgeType::Rising) rising.push_back(&lp);
    std::sort(rising.begin(), rising.end(), [](const LightPlane* a, const LightPlane* b) { return a->column < b->column; });
    auto leftX = [&](const LightPlane* lp) {
      Eigen::Vector2d px;
      const double t = lp->intersect(o, dir);
      EXPECT_TRUE(rig.left().project(o + t * dir, px));
      return px.x();
    };
    std::size_t k = 0;
    for (std::size_t i = 1; i < rising.size(); ++i)
      if (std::abs(rising[i]->intersect(o, dir) - t0) < std::abs(rising[k]->intersect(o, dir) - t0)) k = i;
    ASSERT_TRUE(k > 0 && k + 1 < rising.size()) << seed;
    const double discrete = 0.5 * std::abs(leftX(rising[k + 1]) - leftX(rising[k - 1]));
    EXPECT_NEAR(info.order_spacing_px, discrete, 0.05 * discrete) << seed;
    // Half the baseline, about half the spacing (the projector offset dominates the geometry).
    StereoMoireRig half = rig;
    half.setCameras(rig.left(), rig.right(), rig.R(), 0.5 * rig.T());
    EXPECT_NEAR(orderSpacingAt(half, info.aim_point), 0.5 * info.order_spacing_px, 0.1 * info.order_spacing_px) << seed;
  }
  RandomSceneInfo info;
  const SimulatedSetup s = makeRandomScene(1, RandomFamilyParams::quick(), &info);
  EXPECT_TRUE(std::isnan(orderSpacingAt(camerasOnly(s.rig), info.aim_point))) << "no projector, no orders";
  EXPECT_TRUE(std::isnan(orderSpacingAt(s.rig, -info.aim_point))) << "behind the cameras";
}

TEST(RandomScenes, RejectsBadParams) {
  RandomFamilyParams p;
  p.image_sizes.clear();
  EXPECT_THROW(makeRandomScene(1, p), ParameterError);
  p = RandomFamilyParams();
  p.min_baseline_mm = 60;  // above the maximum
  EXPECT_THROW(makeRandomScene(1, p), ParameterError);
  p = RandomFamilyParams();
  p.min_objects = 0;
  EXPECT_THROW(makeRandomScene(1, p), ParameterError);
  p = RandomFamilyParams();
  p.max_duty = 1.0;
  EXPECT_THROW(makeRandomScene(1, p), ParameterError);
  // A narrowed range is honoured.
  p = RandomFamilyParams::quick();
  p.min_period_image_px = p.max_period_image_px = 20;
  RandomSceneInfo info;
  const SimulatedSetup s = makeRandomScene(5, p, &info);
  EXPECT_NEAR(measuredPeriodPx(s.rig, info.aim_point), 20.0, 0.02);
}

// ------------------------------------------------------------------------------------ judge

namespace {

// Exact matches built from the ground truth: each true light-plane edge, and where the right
// image shows its surface point.
std::vector<EdgeMatch> exactMatches(const VirtualRig& vr, const StereoRectification& rect,
                                    const GroundTruthEvaluator& ev) {
  std::vector<EdgeMatch> out;
  const Eigen::Matrix3d& R1 = rect.rotation();
  const Eigen::Vector3d Cr = R1 * vr.rig().rightCentre();
  for (const TruthEdge& e : ev.truthEdges()) {
    const Eigen::Vector3d d((e.x - rect.cxLeft()) / rect.fx(), (e.row - rect.cy()) / rect.fy(), 1.0);
    Hit hit;
    if (!vr.scene().intersect(Ray{Eigen::Vector3d::Zero(), R1.transpose() * d}, 1e-6, 1e9, hit)) continue;
    const Eigen::Vector3d X = R1 * hit.point - Cr;
    EdgeMatch m;
    m.x_left = static_cast<float>(e.x);
    m.x_right = static_cast<float>(rect.fx() * X.x() / X.z() + rect.cxRight());
    m.row = e.row;
    m.plane = e.plane;
    m.point_mm = hit.point.cast<float>();
    out.push_back(m);
  }
  return out;
}

std::vector<EdgeMatch> shifted(std::vector<EdgeMatch> m, double dx) {
  for (EdgeMatch& e : m) e.x_left = static_cast<float>(e.x_left + dx);
  return m;
}

}  // namespace

TEST(CorrespondenceJudge, CatchesMatchesShiftedByAPeriod) {
  RandomFamilyParams p = smallFamily();
  p.image_sizes = {{640, 480}};
  for (std::uint64_t seed : {3, 8}) {
    RandomSceneInfo info;
    const SimulatedSetup s = makeRandomScene(seed, p, &info);
    SCOPED_TRACE(s.description);
    const VirtualRig vr(s.rig, s.scene, s.imaging);
    const StereoRectification rect(s.rig);
    const GroundTruthEvaluator ev(vr, rect);
    const std::vector<EdgeMatch> exact = exactMatches(vr, rect, ev);
    ASSERT_GT(exact.size(), 200u);
    const size_t n = exact.size();

    const CorrespondenceReport ok = ev.evaluateCorrespondence(exact);
    EXPECT_EQ(ok.matches, n);
    EXPECT_LE(ok.wrong, n / 100) << "correct matches are judged correct";
    EXPECT_EQ(ok.truth_found, ok.truth_edges);
    EXPECT_DOUBLE_EQ(ok.coverage(), 1.0);
    // The judge needs no light plane: the same matches as a cameras-only method gives them.
    std::vector<EdgeMatch> no_plane = exact;
    for (EdgeMatch& m : no_plane) m.plane = -1;
    EXPECT_EQ(ev.evaluateCorrespondence(no_plane).wrong, ok.wrong);
    // Sub-pixel noise passes; a whole period (the wrong fringe order) never does; nor 3.5 px.
    EXPECT_LE(ev.evaluateCorrespondence(shifted(exact, 0.3)).wrong, n / 50);
    EXPECT_EQ(ev.evaluateCorrespondence(shifted(exact, info.period_image_px)).wrong, n);
    EXPECT_EQ(ev.evaluateCorrespondence(shifted(exact, -info.period_image_px)).wrong, n);
    EXPECT_EQ(ev.evaluateCorrespondence(shifted(exact, 3.5)).wrong, n);
    // The local period it measures is the stripe period near the scene centre.
    std::vector<double> periods;
    for (size_t i = 0; i < n; i += 7) {
      const CorrespondenceTruth t = ev.correspondenceOf(exact[i]);
      if (std::isfinite(t.period_px)) periods.push_back(t.period_px);
      EXPECT_LE(t.tolerance_px, 3.0);
    }
    EXPECT_NEAR(median(periods), info.period_image_px, 0.35 * info.period_image_px);
  }
}

TEST(CorrespondenceJudge, MatchInEmptySpaceIsWrong) {
  const SimulatedSetup s = makeRandomScene(3, smallFamily());
  const VirtualRig vr(s.rig, s.scene, s.imaging);
  const StereoRectification rect(s.rig);
  const GroundTruthEvaluator ev(vr, rect);
  EdgeMatch m;
  m.x_left = m.x_right = -5000;  // far outside the view: the ray meets nothing
  m.row = 10;
  const CorrespondenceTruth t = ev.correspondenceOf(m);
  EXPECT_FALSE(t.surface);
  EXPECT_TRUE(t.wrong);
  EXPECT_EQ(ev.evaluateCorrespondence({m}).no_surface, 1u);
}

// ------------------------------------------------------------------------------ distribution

TEST(FamilyEvaluation, Distribution) {
  std::vector<SceneScore> s(5);
  const double cov[] = {0.95, 0.5, 1.0, 0.99, 0.2}, wrong[] = {0.0, 0.1, 0.02, 0.0, 0.3};
  for (int i = 0; i < 5; ++i) {
    s[i].seed = 10 + i;
    s[i].coverage = cov[i];
    s[i].wrong_ratio = wrong[i];
    s[i].rms_mm = i + 1.0;
    s[i].points = 100;
    s[i].wrong = static_cast<std::size_t>(100 * wrong[i]);
  }
  s[3].points = 0;  // a scene without points weighs nothing in the pooled ratio
  s[3].wrong = 0;
  s[2].rms_mm = SceneScore::kNaN;  // no points
  const double spacing[] = {0.5, 3.0, 9.0, 2.5, SceneScore::kNaN};  // the last one in no bin
  for (int i = 0; i < 5; ++i) s[i].info.order_spacing_px = spacing[i];
  const FamilyDistribution d = summarize(s, 3);
  ASSERT_EQ(d.by_order_spacing.size(), 5u);
  const std::size_t per_bin[] = {1, 0, 2, 0, 1};
  for (int b = 0; b < 5; ++b) EXPECT_EQ(d.by_order_spacing[b].scenes, per_bin[b]) << b;
  EXPECT_DOUBLE_EQ(d.by_order_spacing[2].median_coverage, 0.5 * (0.5 + 0.99));  // seeds 11 and 13
  EXPECT_EQ(d.by_order_spacing[2].scenes_over_half_percent_wrong, 1u);
  EXPECT_EQ(d.by_order_spacing[2].wrong, 10u);
  EXPECT_EQ(d.by_order_spacing[2].points, 100u);  // seed 13 has none
  EXPECT_TRUE(std::isinf(d.by_order_spacing[4].hi_px));
  EXPECT_EQ(d.scenes, 5u);
  EXPECT_DOUBLE_EQ(d.median_coverage, 0.95);
  EXPECT_NEAR(d.p5_coverage, 0.2 + 0.2 * (0.5 - 0.2), 1e-12);
  EXPECT_DOUBLE_EQ(d.median_wrong_ratio, 0.02);
  EXPECT_DOUBLE_EQ(d.max_wrong_ratio, 0.3);
  EXPECT_DOUBLE_EQ(d.pooled_wrong_ratio, (0 + 10 + 2 + 30) / 400.0);
  EXPECT_DOUBLE_EQ(d.median_rms_mm, 3.0);  // of 1, 2, 4, 5
  const std::array<std::size_t, 10> hist{0, 0, 1, 0, 0, 1, 0, 0, 0, 3};
  EXPECT_EQ(d.coverage_histogram, hist);
  EXPECT_EQ(d.worst_by_coverage, (std::vector<std::size_t>{4, 1, 0}));
  EXPECT_EQ(d.worst_by_wrong, (std::vector<std::size_t>{4, 1, 2}));
}

TEST(FamilyEvaluation, TwoMethodsOnSmallScenes) {
  FamilyEvaluationParams p;
  p.family = smallFamily();
  p.family.image_sizes = {{480, 360}};
  int calls = 0;
  p.progress = [&](const std::vector<SceneScore>& s) {
    ++calls;
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[0].seed, s[1].seed);
  };
  const std::vector<FamilyReport> r =
      evaluateFamily(7, 2, {rigMethod(FamilyRig::Calibrated), rigMethod(FamilyRig::CamerasOnly)}, p);
  EXPECT_EQ(calls, 2);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].method, "stereo-moire");
  EXPECT_EQ(r[1].method, "stripe-stereo");
  for (const FamilyReport& f : r) {
    ASSERT_EQ(f.scenes.size(), 2u);
    EXPECT_EQ(f.scenes[0].seed, 7u);
    EXPECT_EQ(f.scenes[1].seed, 8u);
    const auto& h = f.distribution.coverage_histogram;
    EXPECT_EQ(std::accumulate(h.begin(), h.end(), std::size_t(0)), 2u);
    EXPECT_LE(f.distribution.p5_coverage, f.distribution.median_coverage);
    for (const SceneScore& s : f.scenes) {
      EXPECT_GT(s.truth_edges, 0u);
      EXPECT_GE(s.coverage, 0.0);
      EXPECT_LE(s.coverage, 1.0);
      EXPECT_LE(s.wrong, s.points);
      EXPECT_LE(s.truth_found, s.truth_edges);
    }
  }
  // The same frame for both methods, so the same truth.
  EXPECT_EQ(r[0].scenes[0].truth_edges, r[1].scenes[0].truth_edges);
  EXPECT_GT(r[0].scenes[0].points + r[0].scenes[1].points, 0u) << "stereo-moire finds something";
  const std::string md = familyMarkdown(r, "moire_eval --family 2 --seed 7", "moire_eval", "h.png");
  EXPECT_NE(md.find("moire_eval --method stereo-moire --scene-seed 7"), std::string::npos);
  EXPECT_NE(md.find("![scenes per coverage bin](h.png)"), std::string::npos);
  const std::string csv = familyCsv(r);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 2 scenes x 2 methods
  const cv::Mat png = drawCoverageHistogram(r);
  EXPECT_EQ(png.type(), CV_8UC3);
  EXPECT_THROW(evaluateFamily(1, 0, rigMethod(FamilyRig::Calibrated), p), ParameterError);
}

// ----------------------------------------------------------------------------- row picture

// What the order assignment weighed, as the row picture draws it: every kept match of a row is
// one of its right edge's candidates, the assigned one, on the match's plane and left edge; the
// other candidates of an edge are other planes. Family seed 120 (a wall of fine stripes whose
// orders alias: several candidates an edge).
TEST(RowPicture, CandidatesHoldEveryKeptMatchAndThePictureShowsThem) {
  RandomFamilyParams fp = RandomFamilyParams::quick();
  fp.supersampling = 2;
  const RenderedRandomScene s = renderRandomScene(120, fp);
  const StereoMoireReconstructor rec(s.setup.rig,
                                     StereoMoireReconstructor::Params(withWorkingRange(s.info.stereo_moire), StereoMoireParams()));
  StereoMoireReconstructor::Workspace ws;
  rec.compute(s.frame, ws);
  const int v = 240;
  const StripeEdges& RE = ws.rightEdges();
  size_t kept = 0, several = 0;
  for (const EdgeMatch& m : ws.matches()) {
    if (m.row != v) continue;
    int j = -1;
    for (int k = 0; k < RE.count(v); ++k)
      if (RE.row(v)[k].x == m.x_right) j = k;
    ASSERT_GE(j, 0);
    const auto c = rec.candidates(ws, v, j);
    ASSERT_FALSE(c.empty());
    EXPECT_LE(c.size(), static_cast<size_t>(StereoMoireReconstructor::Workspace::kMaxCandidates));
    int assigned = 0;
    for (const auto& ci : c) {
      if (!ci.assigned) continue;
      ++assigned;
      EXPECT_EQ(ci.plane, m.plane);
      EXPECT_FLOAT_EQ(ci.x_left, m.x_left);
      EXPECT_LE(std::abs(ci.residual_px), ci.tolerance_px);
    }
    EXPECT_EQ(assigned, 1);
    for (size_t a = 0; a < c.size(); ++a)
      for (size_t b = a + 1; b < c.size(); ++b) EXPECT_NE(c[a].plane, c[b].plane);
    several += c.size() > 1;
    ++kept;
  }
  ASSERT_GE(kept, 10u);
  EXPECT_GE(several, kept / 2) << "the row's orders alias: most edges weigh several planes";
  EXPECT_TRUE(rec.candidates(ws, v, RE.count(v)).empty());
  EXPECT_TRUE(rec.candidates(ws, -1, 0).empty());

  const VirtualRig vr(s.setup.rig, s.setup.scene, s.setup.imaging);
  const GroundTruthEvaluator truth(vr, rec.rectification());
  RowPictureParams rp;
  rp.row = v;
  rp.x_begin = 100;
  rp.x_end = 420;
  rp.scale = 2;
  rp.period_px = s.setup.rig.projector().pattern().period_px;
  const cv::Mat img = drawRowAssignment(rec, ws, rp, &truth);
  ASSERT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.cols, 640);
  // The kept correspondences are drawn green (none is wrong here), the candidates blue.
  auto count = [&](const cv::Vec3b& c) {
    size_t n = 0;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) n += img.at<cv::Vec3b>(y, x) == c;
    return n;
  };
  EXPECT_GT(count(cv::Vec3b(60, 190, 60)), 500u);
  EXPECT_GT(count(cv::Vec3b(230, 170, 40)), 500u);
  EXPECT_EQ(count(cv::Vec3b(40, 40, 230)), 0u);
  rp.row = 480;
  EXPECT_THROW(drawRowAssignment(rec, ws, rp), ParameterError);
  rp.row = v;
  rp.x_end = 700;
  EXPECT_THROW(drawRowAssignment(rec, ws, rp), ParameterError);
}

// ------------------------------------------------------------------------------------- app

TEST(MoireEval, OneSceneImagesReportAndRerunWithMoireScan) {
  TempDir d;
  const std::string dir = d.file("scene");
  const auto r = runApp("moire_eval --scene-seed 3 --quick --supersampling 1 --save-images " + dir + " --report " +
                        d.file("r.md") + " --csv " + d.file("r.csv"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("seed 3:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("stereo-moire"), std::string::npos);
  EXPECT_NE(r.output.find("stripe-stereo"), std::string::npos);
  for (const char* f : {"left.png", "right.png", "rig.yml", "rig-cameras-only.yml"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  for (const char* f : {"r.md", "r-coverage.png", "r.csv"}) EXPECT_TRUE(std::filesystem::exists(d.file(f))) << f;
  const auto rp = runApp("moire_eval --scene-seed 3 --quick --supersampling 1 --method stereo-moire --row 200 "
                         "--columns 100,300 --row-picture " + d.file("row.png") + " -q");
  ASSERT_EQ(rp.code, 0) << rp.output;
  EXPECT_EQ(cv::imread(d.file("row.png")).cols, 3 * 200);
  EXPECT_NE(fileText(d.file("r.md")).find("--scene-seed 3"), std::string::npos);
  // The saved scene is a valid moire_scan input, with and without the projector.
  for (const char* rig : {"rig.yml", "rig-cameras-only.yml"}) {
    const auto s = runApp("moire_scan --rig " + dir + "/" + rig + " --left " + dir + "/left.png --right " + dir +
                          "/right.png --out " + d.file("cloud.pcd") + " -q");
    EXPECT_EQ(s.code, 0) << rig << ": " << s.output;
  }
}

TEST(MoireEval, BadOptionsFailCleanly) {
  TempDir d;
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"--family 0", "--family must be >= 1"},
      {"--family 2 --scene-seed 1", "either --family"},
      {"--scene-seed 1 --seed 4", "--scene-seed K alone"},
      {"", "either --family"},
      {"--family 2 --save-images " + d.file("x"), "--save-images needs --scene-seed"},
      {"--family 2 --method foo", "--method must be"},
      {"--family 2 --report " + d.file("none/r.md"), "does not exist"},
      {"--scene-seed -1", "--scene-seed must be >= 0"},
      {"--family 2 --supersampling 40", "supersampling"},
      {"--scene-seed 1 --row-picture " + d.file("r.png"), "--row-picture needs"},
      {"--family 2 --row 3 --row-picture " + d.file("r.png"), "--row-picture needs"},
      {"--scene-seed 1 --row 3 --columns 5 --row-picture " + d.file("r.png"), "--columns must be A,B"},
      {"--scene-seed 1 --row 3 --row-picture " + d.file("none/r.png"), "does not exist"},
      {"--scene-seed 1 --quick --supersampling 1 --row 999 --row-picture " + d.file("r.png"), "outside the image"},
  };
  for (const Case& c : cases) {
    const auto r = runApp("moire_eval " + c.args);
    EXPECT_EQ(r.code, 2) << c.args << ": " << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << ": " << r.output;
  }
  EXPECT_TRUE(std::filesystem::is_empty(d.path())) << "no output on failure";
}
