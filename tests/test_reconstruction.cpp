// End to end on the virtual rig: every built-in scene against its true surfaces, the seed's
// 2-pi failure of plain moire, depth modes, the cloud's PCL contract, and hard rigs.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/reconstruction/moire_profilometry.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"
#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"
#include "moire_pcl/reconstruction/phase_stereo_reconstructor.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <random>

using namespace moire_pcl;

namespace {

struct Result {
  AccuracyReport all;
  StereoMoireReconstructor::Stats stats;
  std::vector<EdgeMatch> matches;
};

Result run(const test::RenderedScene& s, DepthMode mode = DepthMode::Fused, const std::set<int>& surfaces = {}) {
  StereoMoireReconstructor::Params p;
  p.depth = mode;
  StereoMoireReconstructor rec(s.setup.rig, p);
  StereoMoireReconstructor::Workspace ws;
  rec.match(s.frame.left[0], s.frame.right[0], ws);
  GroundTruthEvaluator ev(*s.rig, rec.rectification());
  return {ev.evaluate(ws.matches(), surfaces), ws.stats(), ws.matches()};
}

// Median signed distance to the reference plane of the points on one true surface, mm.
double medianHeight(const test::RenderedScene& s, const std::vector<EdgeMatch>& matches, int surface) {
  const Eigen::Vector4d rp = *s.setup.rig.referencePlane();
  GroundTruthEvaluator ev(*s.rig, StereoRectification(s.setup.rig));
  std::vector<double> h;
  for (const EdgeMatch& m : matches) {
    Eigen::Vector2d px;
    Hit hit;
    if (s.setup.rig.left().project(m.point_mm.cast<double>(), px) && s.rig->castPixel(CameraId::Left, px, hit) &&
        hit.surface == surface)
      h.push_back(rp.head<3>().dot(m.point_mm.cast<double>()) + rp[3]);
  }
  if (h.empty()) return std::nan("");
  std::nth_element(h.begin(), h.begin() + h.size() / 2, h.end());
  return h[h.size() / 2];
}

}  // namespace

// The acceptance figures, on the seed rig with noise sigma = 2 grey levels.
TEST(StereoMoire, PaperEnv2MeetsTheFoundationTargets) {
  const auto& s = test::rendered("paper-env2");
  const Result r = run(s);
  EXPECT_LE(r.all.rms_mm, 0.5);
  EXPECT_LE(r.all.rms_mm, 0.1) << "regression: this scene measured ~0.025 mm";
  EXPECT_LE(r.all.wrongOrderRatio(), 0.001);
  EXPECT_GE(r.all.coverage(), 0.90);
  EXPECT_GE(r.all.coverage(), 0.97) << "regression: this scene measured ~99 %";
  EXPECT_EQ(r.all.off_plane, 0u);
  // The step reads 140 mm.
  const double h = medianHeight(s, r.matches, s.setup.scene.surfaceId("box", 4));
  EXPECT_NEAR(h, 140.0, 0.5);
  RecordProperty("fused_rms_mm", std::to_string(r.all.rms_mm));
}

TEST(StereoMoire, PaperEnv2StereoDepthIsReportedNotHidden) {
  // Eq. (4) with a 13 mm baseline: errors of a few tenths to a few mm, as in the seed (2-5 mm);
  // the fringe order still comes out right.
  const auto& s = test::rendered("paper-env2");
  const Result st = run(s, DepthMode::Stereo), pr = run(s, DepthMode::Projector), fu = run(s, DepthMode::Fused);
  std::printf("paper-env2 depth error RMS: stereo %.3f mm, projector %.3f mm, fused %.3f mm\n", st.all.rms_mm,
              pr.all.rms_mm, fu.all.rms_mm);
  RecordProperty("stereo_rms_mm", std::to_string(st.all.rms_mm));
  EXPECT_GT(st.all.rms_mm, 0.2);   // z^2 / (f T) * 0.03 px: cannot be better
  EXPECT_LT(st.all.rms_mm, 3.0);
  EXPECT_EQ(st.all.wrong_order, 0u);
  EXPECT_LT(pr.all.rms_mm, 0.1);
  EXPECT_LT(fu.all.rms_mm, pr.all.rms_mm);  // two cameras beat one
  EXPECT_LT(fu.all.rms_mm * 10, st.all.rms_mm);
}

TEST(StereoMoire, EveryBuiltInSceneWithinTolerance) {
  for (const std::string& name : paperSceneNames()) {
    const auto& s = test::rendered(name);
    const Result r = run(s);
    SCOPED_TRACE(name);
    std::printf("%-15s rms %.3f mm  p99 %.3f mm  wrong order %zu  coverage %.1f %%\n", name.c_str(), r.all.rms_mm,
                r.all.p99_mm, r.all.wrong_order, 100 * r.all.coverage());
    EXPECT_LE(r.all.rms_mm, 0.15);
    EXPECT_LE(r.all.max_mm, 1.0);
    EXPECT_LE(r.all.wrongOrderRatio(), 0.001);
    EXPECT_GE(r.all.coverage(), 0.90);
    EXPECT_GT(r.stats.matched, 3000u);
  }
}

TEST(StereoMoire, PlaneDistancesOfFig8) {
  for (double z : {400.0, 650.0, 900.0}) {
    PaperSceneParams p;
    p.plane_distance_mm = z;
    const auto& s = test::rendered("paper-plane", p, "z" + std::to_string(z));
    const Result r = run(s);
    SCOPED_TRACE(z);
    // Error grows with distance (z^2), but stays far under the seed's 2-5 mm.
    EXPECT_LE(r.all.rms_mm, 0.4 * (z / 900) * (z / 900) + 0.05);
    EXPECT_EQ(r.all.wrong_order, 0u);
    EXPECT_GE(r.all.coverage(), 0.97);
  }
}

TEST(StereoMoire, TableIIIBaselinesAndTableIIFringeWidths) {
  for (auto [baseline, width] : {std::pair{7.0, 70.0}, std::pair{25.0, 70.0}, std::pair{13.0, 40.0}, std::pair{13.0, 130.0}}) {
    PaperSceneParams p;
    p.rig.baseline_mm = baseline;
    p.rig.fringe_width_mm = width;
    for (const char* name : {"paper-env2", "paper-env3"}) {
      const auto& s = test::rendered(name, p, std::to_string(baseline) + "/" + std::to_string(width));
      const Result r = run(s);
      SCOPED_TRACE(std::string(name) + " baseline " + std::to_string(baseline) + " width " + std::to_string(width));
      EXPECT_LE(r.all.rms_mm, 0.2);
      EXPECT_LE(r.all.wrongOrderRatio(), 0.001);
      EXPECT_GE(r.all.coverage(), 0.85);
    }
  }
}

TEST(StereoMoire, AlbedoEdgesAreNotTakenForLightPlanes) {
  // Banded albedo on the box adds strong edges both cameras see; none may become points.
  PaperSceneParams p;
  auto setup = makePaperScene("paper-env2", p);
  Scene scene;
  AlbedoTexture bands;
  bands.kind = AlbedoTexture::Kind::VerticalBands;
  bands.albedo = 0.85;
  bands.albedo2 = 0.35;
  bands.period_mm = 37;
  for (const auto& o : setup.scene.objects()) scene.add(o.name, o.shape, o.name == "box" ? bands : o.albedo);
  test::RenderedScene s;
  s.setup = setup;
  s.setup.scene = scene;
  s.rig = std::make_unique<VirtualRig>(s.setup.rig, scene, s.setup.imaging);
  s.frame = s.rig->render(0);
  const Result r = run(s);
  EXPECT_LE(r.all.rms_mm, 0.15);
  EXPECT_LE(r.all.wrongOrderRatio(), 0.001);
  EXPECT_LE(r.all.off_plane, r.all.points / 1000);
  EXPECT_GE(r.all.coverage(), 0.85);
}

TEST(StereoMoire, AmbiguousEdgesAreCountedNotGuessed) {
  // A 0.5 mm baseline with 40 mm fringes puts neighbouring fringe orders ~0.1 px apart in the
  // left image: a shadow boundary would pass as a light-plane edge of some order too often for
  // any order to be trusted (2 z sigma_c / spacing > max_false_plane_rate), so the curves must
  // be left out, not guessed.
  PaperSceneParams p;
  p.rig.baseline_mm = 0.5;
  p.rig.fringe_width_mm = 40.0;
  const auto& s = test::rendered("paper-env2", p, "b05");
  const Result r = run(s);
  std::printf("b0.5: %zu ambiguous of %zu right edges, %zu points, %zu wrong order\n", r.stats.ambiguous,
              r.stats.right_edges, r.all.points, r.all.wrong_order);
  EXPECT_GT(r.stats.ambiguous, r.stats.right_edges / 2);
  EXPECT_LE(r.all.wrong_order, std::max<size_t>(2, r.all.points / 100));
}

TEST(StereoMoire, CurvesResolveOrdersTooCloseForSingleEdges) {
  // 2 mm baseline, 40 mm fringes: orders 0.4 px apart, about 10 sigma of one edge pair, which the
  // per-edge gate of the first implementation could not separate (everything ambiguous); a whole
  // curve's evidence separates them, and the box's shadow boundary is still rejected.
  PaperSceneParams p;
  p.rig.baseline_mm = 2.0;
  p.rig.fringe_width_mm = 40.0;
  const auto& s = test::rendered("paper-env2", p, "b2");
  const Result r = run(s);
  EXPECT_GE(r.all.coverage(), 0.9);
  EXPECT_EQ(r.all.wrong_order, 0u);
  EXPECT_LE(r.all.rms_mm, 0.1);
  EXPECT_GT(r.stats.biased_curves, 0u);
}

TEST(StereoMoire, RigWithDistortionAndRotationIsRectified) {
  PaperSceneParams p;
  p.rig.distortion = {-0.12, 0.03, 0.0005, -0.0004, 0.0};
  auto setup = makePaperScene("paper-env1", p);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.012, Eigen::Vector3d(0.2, 1.0, -0.3).normalized()).toRotationMatrix();
  setup.rig.setCameras(setup.rig.left(), setup.rig.right(), R, Eigen::Vector3d(-13.0, 0.3, -0.2));
  test::RenderedScene s;
  s.setup = setup;
  s.rig = std::make_unique<VirtualRig>(setup.rig, setup.scene, setup.imaging);
  s.frame = s.rig->render(0);
  StereoMoireReconstructor rec(setup.rig);
  ASSERT_FALSE(rec.rectification().isIdentity());
  const Result r = run(s);
  // Resampling costs some accuracy; it must stay far under the seed's errors.
  EXPECT_LE(r.all.rms_mm, 0.3);
  EXPECT_LE(r.all.wrongOrderRatio(), 0.001);
  EXPECT_GT(r.stats.matched, 3000u);
}

TEST(StereoMoire, CloudFollowsThePclContract) {
  const auto& s = test::rendered("paper-env2");
  StereoMoireReconstructor rec(s.setup.rig);
  StereoMoireReconstructor::Workspace ws;
  StereoFrame frame = s.frame;
  frame.stamp_us = 1700000000123456ull;
  frame.seq = 42;
  frame.sensor_origin = Eigen::Vector4f(1, 2, 3, 1);
  pcl::PointCloud<pcl::PointXYZI> cloud;
  rec.reconstruct(frame, cloud, ws);
  EXPECT_EQ(cloud.width, 640u);
  EXPECT_EQ(cloud.height, 480u);
  EXPECT_TRUE(cloud.isOrganized());
  EXPECT_FALSE(cloud.is_dense);
  EXPECT_EQ(cloud.header.stamp, frame.stamp_us);
  EXPECT_EQ(cloud.header.seq, 42u);
  EXPECT_EQ(cloud.header.frame_id, "moire_left");
  EXPECT_TRUE(cloud.sensor_origin_.isApprox(frame.sensor_origin));
  size_t finite = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const auto& p = cloud.at(u, v);
      if (!std::isfinite(p.z)) continue;
      ++finite;
      // Metres, on the pixel grid: the point projects to its own pixel (within the edge's
      // sub-pixel offset).
      EXPECT_GT(p.z, 0.3f);
      EXPECT_LT(p.z, 0.6f);
      Eigen::Vector2d px;
      ASSERT_TRUE(s.setup.rig.left().project(Eigen::Vector3d(p.x, p.y, p.z) * 1000.0, px));
      EXPECT_NEAR(px.x(), u, 0.6);
      EXPECT_NEAR(px.y(), v, 0.6);
      EXPECT_GT(p.intensity, 20.0f);  // the edge's bright level
    }
  EXPECT_EQ(finite, ws.stats().matched);
  // XYZ and an unorganized cloud carry the same points.
  StereoMoireReconstructor::Params up;
  up.organized = false;
  StereoMoireReconstructor rec2(s.setup.rig, up);
  pcl::PointCloud<pcl::PointXYZ> flat;
  rec2.reconstruct(frame, flat, ws);
  EXPECT_EQ(flat.size(), finite);
  EXPECT_EQ(flat.height, 1u);
  EXPECT_TRUE(flat.is_dense);
}

TEST(StereoMoire, WorkspaceReuseGivesIdenticalResults) {
  const auto& s = test::rendered("paper-env1");
  StereoMoireReconstructor rec(s.setup.rig);
  StereoMoireReconstructor::Workspace ws;
  pcl::PointCloud<pcl::PointXYZ> a, b;
  rec.reconstruct(s.frame, a, ws);
  rec.reconstruct(test::rendered("paper-env2").frame, b, ws);  // a different frame between
  rec.reconstruct(s.frame, b, ws);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i)
    if (std::isfinite(a[i].z)) EXPECT_EQ(a[i].z, b[i].z);
    else EXPECT_FALSE(std::isfinite(b[i].z));
}

TEST(StereoMoire, BadInputsThrowTypedErrors) {
  const auto& s = test::rendered("paper-env1");
  StereoMoireReconstructor rec(s.setup.rig);
  StereoMoireReconstructor::Workspace ws;
  EXPECT_THROW(rec.match(cv::Mat(), s.frame.right[0], ws), ImageError);
  EXPECT_THROW(rec.match(cv::Mat(480, 640, CV_8UC3), s.frame.right[0], ws), ImageError);
  EXPECT_THROW(rec.match(cv::Mat(240, 320, CV_8U), s.frame.right[0], ws), ImageError);
  cv::Mat deep;
  s.frame.left[0].convertTo(deep, CV_16U, 257);
  EXPECT_THROW(rec.match(deep, s.frame.right[0], ws), ImageError);
  StereoMoireRig cams = s.setup.rig;
  cams.clearProjector();
  EXPECT_THROW(StereoMoireReconstructor{cams}, RigError);
  StereoMoireReconstructor::Params p;
  p.min_depth_mm = 800;
  p.max_depth_mm = 300;
  EXPECT_THROW(StereoMoireReconstructor(s.setup.rig, p), ParameterError);
  StereoMoireReconstructor::Params q;
  q.segment_margin_fraction = -0.1;
  EXPECT_THROW(StereoMoireReconstructor(s.setup.rig, q), ParameterError);
  for (int which = 0; which < 3; ++which) {  // the region vote's and the border's domains
    q = StereoMoireReconstructor::Params();
    if (which == 0) q.region_min_margin_edges = -1;
    if (which == 1) q.region_margin_fraction = std::numeric_limits<double>::quiet_NaN();
    if (which == 2) q.border_periods = -1;
    EXPECT_THROW(StereoMoireReconstructor(s.setup.rig, q), ParameterError) << which;
  }
  q = StereoMoireReconstructor::Params();
  q.curves.min_end_slope_ratio = 1.5;  // a ratio above 1 would drop every run end
  EXPECT_THROW(StereoMoireReconstructor(s.setup.rig, q), ParameterError);
  EXPECT_THROW(StripeStereoReconstructor(cams, StripeStereoReconstructor::Params(q, StripeStereoParams())), ParameterError);
  // A multi-image (phase-shift or Gray code) frame is not silently read as its first image.
  StereoFrame two = s.frame;
  two.left.push_back(s.frame.left[0]);
  two.right.push_back(s.frame.right[0]);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  EXPECT_THROW(rec.reconstruct(two, cloud, ws), ImageError);
  StereoFrame none;
  EXPECT_THROW(rec.reconstruct(none, cloud, ws), ImageError);
}

namespace {
EdgeMatch rowMatch(float x_left, float x_right, int plane, float residual) {
  EdgeMatch m;
  m.x_left = x_left;
  m.x_right = x_right;
  m.plane = plane;
  m.residual_px = residual;
  m.tolerance_px = 1.0f;
  return m;
}
}  // namespace

// The row constraints on hand-made rows, where the right answer is known.
TEST(StereoMoire, RowConstraintsKeepTheBestOfOnePlaneAndDropCrossings) {
  std::vector<char> drop;
  std::vector<int> kept;
  {  // one plane on three consecutive edges: only the one nearest its prediction stays
    std::vector<EdgeMatch> m = {rowMatch(10, 20, 5, 0.1f), rowMatch(12, 22, 5, 0.5f), rowMatch(14, 24, 5, 0.3f)};
    StereoMoireReconstructor::RowConflicts c;
    ASSERT_EQ(StereoMoireReconstructor::enforceRowConstraints(m.data(), 3, true, c, drop, kept), 1);
    EXPECT_EQ(m[0].x_left, 10);
    EXPECT_EQ(c.shared, 2);
    EXPECT_EQ(c.order, 0);
  }
  {  // the best of a same-plane pair may be the later one
    std::vector<EdgeMatch> m = {rowMatch(10, 20, 5, 0.9f), rowMatch(12, 22, 5, -0.2f), rowMatch(14, 24, 6, 0.0f)};
    StereoMoireReconstructor::RowConflicts c;
    ASSERT_EQ(StereoMoireReconstructor::enforceRowConstraints(m.data(), 3, true, c, drop, kept), 2);
    EXPECT_EQ(m[0].x_left, 12);
    EXPECT_EQ(m[1].x_left, 14);
  }
  {  // C2 across a dropped match: x_left 10, (shared, dropped), 8 -> the crossing pair goes
    std::vector<EdgeMatch> m = {rowMatch(10, 20, 1, 0), rowMatch(30, 22, 2, 0), rowMatch(30, 23, 3, 0),
                                rowMatch(8, 24, 4, 0), rowMatch(40, 26, 5, 0)};
    StereoMoireReconstructor::RowConflicts c;
    ASSERT_EQ(StereoMoireReconstructor::enforceRowConstraints(m.data(), 5, true, c, drop, kept), 1);
    EXPECT_EQ(m[0].x_left, 40);
    EXPECT_EQ(c.shared, 2);
    EXPECT_EQ(c.order, 2);
    // Without C2 only the shared left edge goes.
    std::vector<EdgeMatch> m2 = {rowMatch(10, 20, 1, 0), rowMatch(30, 22, 2, 0), rowMatch(30, 23, 3, 0),
                                 rowMatch(8, 24, 4, 0), rowMatch(40, 26, 5, 0)};
    StereoMoireReconstructor::RowConflicts c2;
    EXPECT_EQ(StereoMoireReconstructor::enforceRowConstraints(m2.data(), 5, false, c2, drop, kept), 3);
    EXPECT_EQ(c2.order, 0);
  }
  {  // an ordered row of distinct planes is left alone
    std::vector<EdgeMatch> m = {rowMatch(1, 5, 0, 0), rowMatch(2, 6, 1, 0), rowMatch(3, 7, 2, 0)};
    StereoMoireReconstructor::RowConflicts c;
    EXPECT_EQ(StereoMoireReconstructor::enforceRowConstraints(m.data(), 3, true, c, drop, kept), 3);
    EXPECT_EQ(c.shared + c.order, 0);
  }
}

// A rig file may list its light planes in any order and with either normal sign: the rig puts
// them in crossing order, so the matcher (which searches the ordered planes) finds the same points.
TEST(StereoMoire, LightPlanesInAnyOrderGiveTheSamePoints) {
  const auto& s = test::rendered("paper-env2");
  StereoMoireReconstructor::Workspace ws_ref;
  StereoMoireReconstructor(s.setup.rig).match(s.frame.left[0], s.frame.right[0], ws_ref);
  const auto& ref = ws_ref.matches();
  ASSERT_GT(ref.size(), 3000u);
  std::vector<LightPlane> planes = s.setup.rig.lightPlanes();
  for (auto& p : planes) p.coefficients *= (p.index % 3 == 0 ? -2.0 : 0.5);  // scale and sign are free
  std::vector<std::vector<LightPlane>> orders = {planes, planes, planes};
  std::reverse(orders[1].begin(), orders[1].end());
  std::mt19937 rng(7);
  std::shuffle(orders[2].begin(), orders[2].end(), rng);
  for (size_t o = 0; o < orders.size(); ++o) {
    SCOPED_TRACE(o == 0 ? "as listed" : o == 1 ? "reversed" : "shuffled");
    StereoMoireRig rig = s.setup.rig;
    rig.setLightPlanes(orders[o]);
    StereoMoireReconstructor::Workspace ws;
    StereoMoireReconstructor(rig).match(s.frame.left[0], s.frame.right[0], ws);
    const auto& m = ws.matches();
    ASSERT_EQ(m.size(), ref.size());
    size_t same = 0;
    for (size_t i = 0; i < m.size(); ++i)
      same += m[i].plane == ref[i].plane && (m[i].point_mm - ref[i].point_mm).norm() < 1e-3f;
    EXPECT_EQ(same, m.size());
  }
}

// A wide fan's outer planes can miss the view altogether (the random family's seed 29 at full
// size: 972 planes, the outer ones nearly frontal, at z ~ 30 mm): they light nothing the cameras
// match, so they are left out and the rest gives the same points. A plane inside the view that
// the cameras cannot triangulate (one containing the baseline) is still refused.
TEST(StereoMoire, PlanesOutsideTheViewAreLeftOutNotRefused) {
  const auto& s = test::rendered("paper-env2");
  StereoMoireReconstructor::Workspace ws_ref;
  StereoMoireReconstructor(s.setup.rig).match(s.frame.left[0], s.frame.right[0], ws_ref);
  std::vector<LightPlane> planes = s.setup.rig.lightPlanes();
  const size_t K = planes.size();
  for (double z : {5.0, 12.0}) {  // nearly frontal (normal almost along z: nearly parallel to the baseline)
    LightPlane lp;
    lp.coefficients = Eigen::Vector4d(0.001, 0.0, 1.0, -z);
    planes.push_back(lp);
  }
  StereoMoireRig rig = s.setup.rig;
  rig.setLightPlanes(planes);
  ASSERT_EQ(rig.lightPlanes().size(), K + 2);
  const StereoMoireReconstructor rec(rig);
  EXPECT_NE(rec.searchSummary().find("2 of the rig's do not"), std::string::npos) << rec.searchSummary();
  StereoMoireReconstructor::Workspace ws;
  rec.match(s.frame.left[0], s.frame.right[0], ws);
  ASSERT_EQ(ws.matches().size(), ws_ref.matches().size());
  for (size_t i = 0; i < ws.matches().size(); ++i)
    ASSERT_LT((ws.matches()[i].point_mm - ws_ref.matches()[i].point_mm).norm(), 1e-3f) << i;

  // A plane through the view that contains the baseline direction: no depth from it.
  LightPlane flat;
  flat.coefficients = Eigen::Vector4d(0.0, 1.0, 0.0, -10.0);  // y = 10 mm, crosses every depth in view
  std::vector<LightPlane> bad = s.setup.rig.lightPlanes();
  bad.push_back(flat);
  StereoMoireRig bad_rig = s.setup.rig;
  bad_rig.setLightPlanes(bad);
  EXPECT_THROW(StereoMoireReconstructor{bad_rig}, RigError);
  // Every plane outside the view: nothing to search.
  StereoMoireRig none = s.setup.rig;
  none.setLightPlanes({planes[K], planes[K + 1]});
  EXPECT_THROW(StereoMoireReconstructor{none}, RigError);
}

// create() picks the method from the rig and gives exactly what the chosen reconstructor gives;
// a method that cannot run on the rig is a RigError.
TEST(StereoReconstructor, CreatePicksTheMethodFromTheRig) {
  const auto& s = test::rendered("paper-env2");
  const StereoReconstructor::Ptr sm = StereoReconstructor::create(s.setup.rig);
  ASSERT_NE(dynamic_cast<const StereoMoireReconstructor*>(sm.get()), nullptr);
  EXPECT_EQ(sm->methodName(), "stereo-moire (fused depth)");
  // Every plane of the seed rig lights the view within the default working range.
  EXPECT_EQ(sm->searchSummary(),
            std::to_string(s.setup.rig.lightPlanes().size()) + " light planes cross the view within the working range");
  const auto ws = sm->createWorkspace();
  pcl::PointCloud<pcl::PointXYZ> a, b;
  StereoFrame frame = s.frame;
  frame.seq = 17;
  frame.stamp_us = 1234;
  sm->reconstruct(frame, a, *ws);
  EXPECT_EQ(a.header.seq, 17u);
  EXPECT_EQ(a.header.stamp, 1234u);
  EXPECT_EQ(a.header.frame_id, "moire_left");
  StereoMoireReconstructor::Workspace ws_ref;
  StereoMoireReconstructor(s.setup.rig).reconstruct(s.frame, b, ws_ref);
  ASSERT_EQ(a.size(), b.size());
  size_t same = 0, valid = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    valid += std::isfinite(b[i].z);
    same += std::isfinite(a[i].z) ? a[i].z == b[i].z : !std::isfinite(b[i].z);
  }
  EXPECT_EQ(same, a.size());
  EXPECT_GT(valid, 3000u);
  EXPECT_EQ(ws->matches().size(), ws_ref.matches().size());
  EXPECT_EQ(ws->stats().matched, ws_ref.stats().matched);
  const std::string line = sm->summary(*ws);
  EXPECT_NE(line.find("matched " + std::to_string(ws_ref.stats().matched)), std::string::npos) << line;
  // Depth mode is a parameter of the one interface, not another method.
  StereoReconstructor::Params stereo;
  stereo.stereo_moire.depth = DepthMode::Stereo;
  EXPECT_EQ(StereoReconstructor::create(s.setup.rig, stereo)->methodName(), "stereo-moire (stereo depth)");

  StereoMoireRig cams = s.setup.rig;
  cams.clearProjector();
  const StereoReconstructor::Ptr ss = StereoReconstructor::create(cams);
  ASSERT_NE(dynamic_cast<const StripeStereoReconstructor*>(ss.get()), nullptr);
  EXPECT_EQ(ss->methodName(), "stripe stereo (eq. 4 depth)");
  EXPECT_NE(ss->searchSummary().find("disparity window ["), std::string::npos);
  const auto ws2 = ss->createWorkspace();
  ss->reconstruct(s.frame, a, *ws2);
  EXPECT_GT(ws2->matches().size(), 1000u);
  EXPECT_NE(ss->summary(*ws2).find("cameras only"), std::string::npos);
  // A workspace of the other method is refused, not misread.
  EXPECT_THROW(ss->compute(s.frame, *ws), ParameterError);
  // A frame of N images passes through whole; the stripe methods need one per camera.
  StereoFrame two = s.frame;
  two.left.push_back(two.left[0]);
  two.right.push_back(two.right[0]);
  EXPECT_THROW(sm->compute(two, *ws), ImageError);
  EXPECT_THROW(ss->compute(two, *ws2), ImageError);

  // Stereo-moire forced on a cameras-only rig: RigError. Stripe stereo forced on a rig with a
  // projector ignores the projector.
  EXPECT_THROW(StereoMoireReconstructor{cams}, RigError);
  EXPECT_GT(StripeStereoReconstructor(s.setup.rig).maxDisparity(), 0.0);
  // A sinusoid projector: the dense phase-shift method; the stripe methods refuse it by key.
  StereoMoireRig sine = s.setup.rig;
  ProjectorModel proj = sine.projector();
  FringePattern pattern = proj.pattern();
  pattern.type = PatternType::Sinusoid;
  proj.setPattern(pattern);
  sine.setProjector(proj);
  EXPECT_NE(dynamic_cast<PhaseStereoReconstructor*>(StereoReconstructor::create(sine).get()), nullptr);
  try {
    StereoMoireReconstructor{sine};
    ADD_FAILURE() << "stereo-moire accepted a sinusoid rig";
  } catch (const RigError& e) {
    EXPECT_EQ(e.key(), "pattern_type");
  }
  EXPECT_THROW(PhaseStereoReconstructor{s.setup.rig}, RigError);
  EXPECT_THROW(StereoMoireReconstructor{sine}, RigError);
}

// A reused organized cloud, refilled incrementally, equals one written from scratch: frame after
// frame with different point sets, and after the grid changes.
TEST(EdgeMatchCloud, IncrementalRefillEqualsAFreshCloud) {
  std::vector<std::vector<EdgeMatch>> frames(3);
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 200; ++i) {
      EdgeMatch m;
      m.row = (i * 7 + k * 3) % 48;
      m.x_left = static_cast<float>((i * 13 + k * 5) % 64) + 0.3f;
      m.point_mm = Eigen::Vector3f(i, k, 500 + i);
      m.intensity = static_cast<float>(k + 1);
      frames[k].push_back(m);
    }
  pcl::PointCloud<pcl::PointXYZI> reused;
  std::vector<int> written;
  auto check = [&](const std::vector<EdgeMatch>& m, cv::Size grid) {
    updateOrganizedCloud(m, grid, reused, written);
    pcl::PointCloud<pcl::PointXYZI> fresh;
    matchesToCloud(m, grid, true, fresh);
    ASSERT_EQ(reused.width, fresh.width);
    ASSERT_EQ(reused.height, fresh.height);
    EXPECT_FALSE(reused.is_dense);
    size_t same = 0;
    for (size_t i = 0; i < fresh.size(); ++i) {
      const bool f = std::isfinite(fresh[i].z);
      same += f == std::isfinite(reused[i].z) && (!f || (fresh[i].x == reused[i].x && fresh[i].z == reused[i].z &&
                                                        fresh[i].intensity == reused[i].intensity));
    }
    EXPECT_EQ(same, fresh.size());
  };
  for (int k : {0, 1, 2, 0, 2}) check(frames[k], cv::Size(64, 48));
  check(frames[1], cv::Size(40, 30));  // a new grid: rebuilt, stale indices not reused
  check(frames[0], cv::Size(40, 30));
  check(frames[2], cv::Size(64, 48));
}

TEST(PlainMoire, WrapsThe140mmStepTo38mmLikeTheSeed) {
  const auto& s = test::rendered("paper-env2");
  MoireProfilometry m(s.setup.rig);
  VirtualRig ref(s.setup.rig, s.setup.reference_scene, s.setup.imaging);
  m.setReference(ref.renderImage(CameraId::Left, 0, 777));
  MoireProfilometry::Workspace ws;
  m.match(s.frame.left[0], ws);
  const double wrapped = medianHeight(s, ws.matches(), s.setup.scene.surfaceId("box", 4));
  std::printf("plain moire reads the 140 mm step as %.2f mm (seed: 38)\n", wrapped);
  RecordProperty("moire_step_mm", std::to_string(wrapped));
  EXPECT_NEAR(wrapped, 38.0, 5.0);
  // Below one order it is right: object 1 (50 mm) reads 50.
  const auto& e1 = test::rendered("paper-env1");
  MoireProfilometry::Workspace ws1;
  m.match(e1.frame.left[0], ws1);
  EXPECT_NEAR(medianHeight(e1, ws1.matches(), e1.setup.scene.surfaceId("box", 4)), 50.0, 0.5);
}

TEST(PlainMoire, NeedsAReference) {
  const auto& s = test::rendered("paper-env1");
  MoireProfilometry m(s.setup.rig);
  MoireProfilometry::Workspace ws;
  EXPECT_THROW(m.match(s.frame.left[0], ws), ParameterError);
  StereoMoireRig no_ref = s.setup.rig;
  no_ref.setReferencePlane(std::nullopt);
  EXPECT_THROW(MoireProfilometry{no_ref}, RigError);
}
