// The correspondence on a quick subset of the random scene family (CI): ten 640x480 scenes drawn
// from seeds 1-10, both methods on the same frames. The bounds guard what was measured when the
// order propagation along rows and the paired test landed (stereo-moire: median coverage 93.7 %,
// 5th percentile 81.2 %, worst scene 1.35 % wrong, 0.24 % of all points; without propagation
// 89.3 %, 63.6 %, 0.26 %; stripe stereo: median 54.3 %, 3.3 % of all points wrong, 10.6 % in the worst scene),
// with a margin. Leaving out curve ends that lost their slope and isolated edges then took
// stereo-moire to 93.4 %, 80.7 %, worst 1.07 %, 0.12 % of all points (median scene 0.41 % -> 0.24 %);
// the segment test (parts of a curve that prefer another plane) then to 93.4 %, 76.9 %, 1.07 %,
// 0.14 % on these ten (over 100 held-out scenes it took 1.28 % of all points wrong to 0.57 %). They are NOT the issue's
// targets (median 97 %, <= 0.5 % wrong in every scene), which are not met yet: see
// docs/architecture.md, "Known limits".
#include "moire_pcl/evaluation/family_evaluation.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/reconstruction/phase_stereo_reconstructor.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

using namespace moire_pcl;

namespace {
struct OnOff {
  SceneScore on, off;
};
// One quick-family scene scored with the default parameters and with `off` (the test `what`
// switched off); prints both.
OnOff onAndOff(std::uint64_t seed, FamilyRig rig, const StereoReconstructor::Params& off, const char* what) {
  const RenderedRandomScene scene = renderRandomScene(seed, RandomFamilyParams::quick());
  const std::vector<SceneScore> s = scoreScene(scene, {rigMethod(rig), rigMethod(rig, off)});
  const OnOff r{s.at(0), s.at(1)};
  std::printf("%s on: %zu points, %zu wrong, coverage %.1f %%; off: %zu points, %zu wrong, %.1f %%\n", what, r.on.points,
              r.on.wrong, 100 * r.on.coverage, r.off.points, r.off.wrong, 100 * r.off.coverage);
  return r;
}
}  // namespace

TEST(FamilyQuality, QuickSubsetOfTheFamily) {
  FamilyEvaluationParams p;
  p.family = RandomFamilyParams::quick();
  // The third method is stereo-moire without order propagation along rows, on the same frames.
  StereoReconstructor::Params no_propagation;
  no_propagation.stereo_moire.propagation_passes = 0;
  // The fourth keeps every curve end (no slope test at the ends of a plane's run, no isolated
  // edges left out).
  StereoReconstructor::Params all_ends;
  all_ends.curves.min_end_slope_ratio = 0;
  all_ends.curves.drop_isolated_edges = false;
  // The fifth is cameras-only without the region test, the sixth without the neighbourhood check.
  StereoReconstructor::Params no_region_test;
  no_region_test.stripe_stereo.region_margin_per_row = 0;
  StereoReconstructor::Params no_neighbourhood;
  no_neighbourhood.stripe_stereo.neighbourhood_edges = 0;
  const std::vector<FamilyReport> r =
      evaluateFamily(1, 10,
                     {rigMethod(FamilyRig::Calibrated), rigMethod(FamilyRig::CamerasOnly),
                      rigMethod(FamilyRig::Calibrated, no_propagation), rigMethod(FamilyRig::Calibrated, all_ends),
                      rigMethod(FamilyRig::CamerasOnly, no_region_test),
                      rigMethod(FamilyRig::CamerasOnly, no_neighbourhood)},
                     p);
  ASSERT_EQ(r.size(), 6u);
  for (const FamilyReport& f : r) {
    const FamilyDistribution& d = f.distribution;
    std::printf("%-13s coverage median %.1f %%, p5 %.1f %%; wrong median %.2f %%, max %.2f %%, pooled %.2f %%\n",
                f.method.c_str(), 100 * d.median_coverage, 100 * d.p5_coverage, 100 * d.median_wrong_ratio,
                100 * d.max_wrong_ratio, 100 * d.pooled_wrong_ratio);
  }
  const FamilyDistribution& sm = r[0].distribution;
  EXPECT_GE(sm.median_coverage, 0.90);
  EXPECT_GE(sm.p5_coverage, 0.73);
  EXPECT_LE(sm.max_wrong_ratio, 0.02);
  EXPECT_LE(sm.pooled_wrong_ratio, 0.005);
  // Propagation resolves curves the likelihood left ambiguous: more coverage, and no more wrong
  // points than the margin between the two figures measured when it landed.
  const FamilyDistribution& np = r[2].distribution;
  EXPECT_GT(sm.median_coverage + sm.p5_coverage, np.median_coverage + np.p5_coverage);
  EXPECT_LE(sm.pooled_wrong_ratio, np.pooled_wrong_ratio + 0.001);
  // Curve ends that lost their slope and isolated edges are a small share of the points and a
  // large share of the wrong ones: leaving them out lowers the wrong ratio and costs little
  // coverage.
  const FamilyDistribution& ae = r[3].distribution;
  EXPECT_LE(sm.pooled_wrong_ratio, 0.85 * ae.pooled_wrong_ratio);
  EXPECT_LE(sm.median_wrong_ratio, 0.85 * ae.median_wrong_ratio);
  EXPECT_GE(sm.median_coverage, ae.median_coverage - 0.01);
  // Cameras only, measured: median coverage 85.4 %, wrong median 0.66 %, worst scene 4.85 %, pooled
  // 1.48 % (without the region test: 85.4 %, 1.21 %, 5.62 %, 1.60 %; without the neighbourhood
  // check: 46.1 %, 1.11 %, 6.41 %, 1.57 %). Before curve breaks were told from a curve's own rows
  // (StripeStereoReconstructor::ownRows): 85.3 %, 0.67 %, 4.3 %, 1.33 %, and without the region
  // test 2.52 % pooled: the curve decision now leaves fewer of the regions the test removes.
  const FamilyDistribution& ss = r[1].distribution;
  EXPECT_GE(ss.median_coverage, 0.78);
  EXPECT_LE(ss.pooled_wrong_ratio, 0.02);
  EXPECT_LE(ss.max_wrong_ratio, 0.06);
  // The row's neighbouring edges at the same distances tell a candidate from its aliases where the
  // pattern or a surface ends: much more coverage, no more wrong points.
  const FamilyDistribution& nn = r[5].distribution;
  EXPECT_GE(ss.median_coverage, nn.median_coverage + 0.15);
  EXPECT_LE(ss.pooled_wrong_ratio, nn.pooled_wrong_ratio + 0.002);
  EXPECT_LE(ss.median_wrong_ratio, nn.median_wrong_ratio + 0.002);
  // Regions that a copy shifted by a stripe period explains as well are left out: fewer wrong
  // points at little cost in coverage.
  const FamilyDistribution& nr = r[4].distribution;
  EXPECT_LT(ss.pooled_wrong_ratio, nr.pooled_wrong_ratio);
  EXPECT_LE(ss.median_wrong_ratio, 0.7 * nr.median_wrong_ratio);
  EXPECT_GE(ss.median_coverage, nr.median_coverage - 0.02);
}

// Cameras only, a region a stripe period off, linked to the correct part of its surface with
// nothing in its own curves against it: split where the disparity jumps by a period and compared
// with its shifted copies, it is left out (StripeStereoParams::region_margin_per_row). Family seed
// 54 (10.8 px stripes): measured 708 of 7848 points wrong without the test, 21 of 7161 with it.
// (The test landed on seed 47, 11 390 of 25 058 wrong without it; since curve breaks are told
// from a curve's own rows, StripeStereoReconstructor::ownRows, that region no longer forms: 82
// of 14 786 either way. Over seeds 1-120 the test takes the wrong points from 53 789 to 47 031.)
TEST(FamilyQuality, RegionsAStripePeriodOffAreLeftOutCamerasOnly) {
  StereoReconstructor::Params off;
  off.stripe_stereo.region_margin_per_row = 0;
  const OnOff s = onAndOff(54, FamilyRig::CamerasOnly, off, "region test");
  ASSERT_GT(s.off.wrong, s.off.points / 20);  // the failure is there without the test
  EXPECT_LT(s.on.wrong, s.off.wrong / 4);
  EXPECT_GT(s.on.points - s.on.wrong, (s.off.points - s.off.wrong) * 9 / 10);  // the correct points stay
}

// A curve that crosses a depth edge where the far surface's alias (three orders off, about one
// stripe period in the left image) continues the near surface's plane fits that plane along its
// whole length; the part beyond the edge fits its own plane better and must be decided on its
// own (StereoMoireParams::segment_margin_fraction). Family seed 105 (10.6 px stripes, a surface
// at ~970 mm read at ~800 mm): measured 1751 of 44 401 points wrong without the test, 631 of
// 43 293 with it (2859 of 15 896 and 1032 of 14 069 when it landed, before the region vote and
// the virtual edges past the left border).
TEST(FamilyQuality, PartsOfACurveThatPreferAnotherPlaneAreDecidedOnTheirOwn) {
  StereoReconstructor::Params off;
  off.stereo_moire.segment_margin_fraction = 0;
  const OnOff s = onAndOff(105, FamilyRig::Calibrated, off, "segment test");
  ASSERT_GT(s.off.wrong, 1000u);  // the failure is there without the test
  EXPECT_LT(s.on.wrong, s.off.wrong / 2);
  EXPECT_GT(s.on.coverage, 0.85 * s.off.coverage);
}

// Fine stripes on a short baseline (family seed 161: a plane, 8.7 px stripes, b 11.8 mm, the
// projector 176 mm aside): fringe orders alias about one stripe period apart in the left image,
// the alias's offset from the left edges is 0.1-0.4 px, and no curve can tell the orders apart, so
// without the region vote the whole scene is left out (measured: no point). Over the region the
// alias's offset varies and the true order's does not: measured 97.8 % coverage, 0.81 % of the
// points wrong, all within 2 px of the plane's outline (above the 0.5 % for every scene).
TEST(FamilyQuality, OrdersNoCurveCanTellApartAreDecidedByTheirRegion) {
  StereoReconstructor::Params off;
  off.stereo_moire.region_margin_fraction = 0;
  const OnOff s = onAndOff(161, FamilyRig::Calibrated, off, "region vote");
  ASSERT_LT(s.off.coverage, 0.05);  // the scene is ambiguous curve by curve
  EXPECT_GE(s.on.coverage, 0.90);
  EXPECT_LE(s.on.wrong, s.on.points / 80);
}

// A wall of fine stripes whose aliases lie half a sigma from the truth (family seed 120: 10.1 px
// stripes, orders 1.24 px apart, the alias twelve orders on 0.18 px off against edges of 0.37 px):
// the background's region of 27 700 undecided edges prefers its order by 1.5 % of its edges, under
// the 3 % share, but its runner-up's mean residual is 30 sigmas off the curve-bias spread and the
// best's within one. Measured: coverage 7.4 % without the waiver, 51.6 % with it, 12 of 29 510
// points wrong.
TEST(FamilyQuality, AliasesWhoseVernierIsOffDoNotHoldARegionBack) {
  StereoReconstructor::Params off;
  off.stereo_moire.region_alias_bias_test = false;
  const OnOff s = onAndOff(120, FamilyRig::Calibrated, off, "alias bias test");
  ASSERT_LT(s.off.coverage, 0.15);  // the region is left out on the share alone
  EXPECT_GE(s.on.coverage, 0.45);
  EXPECT_LE(s.on.wrong, s.on.points / 1000);
}

// A right edge whose true partner lies past the left image's border, with an alias one stripe
// inside it that fits alone: family seed 30 (13.5 px stripes, a wall tilted 24 deg beside the
// right border). Without the virtual edges past the border (StereoMoireParams::border_periods)
// whole curves took the alias.
TEST(FamilyQuality, PartnersPastTheLeftBorderDoNotLeaveTheirAliasAlone) {
  StereoReconstructor::Params off;
  off.stereo_moire.border_periods = 0;
  const OnOff s = onAndOff(30, FamilyRig::Calibrated, off, "virtual border edges");
  ASSERT_GT(s.off.wrong, s.off.points / 20);  // the failure is there without them
  EXPECT_LT(s.on.wrong, s.off.wrong / 3);
  EXPECT_LE(s.on.wrong, s.on.points / 50);
}

// A real rig's calibration is never exact. Family scenes rendered with their projector and
// reconstructed with a rig file whose projector is yawed 0.1 deg: every prediction is then off by
// about the same 0.1-0.4 px, which the model error alone can only hold by widening every gate to
// its ceiling. The common offset is measured on the first pass and removed (measured, seeds 1 / 3
// / 8: offsets -0.37 / +0.30 / +0.29 px; coverage 89.0 / 81.8 / 66.7 % -> 94.9 / 97.8 / 94.1 %,
// wrong correspondences 7 / 14 / 109 -> 1 / 5 / 13); with the exact rig nothing is removed.
TEST(FamilyQuality, ACommonOffsetFromCalibrationErrorIsMeasuredAndRemoved) {
  for (const std::uint64_t seed : {1, 3, 8}) {
    SCOPED_TRACE(seed);
    const RenderedRandomScene scene = renderRandomScene(seed, RandomFamilyParams::quick());
    const VirtualRig vr(scene.setup.rig, scene.setup.scene, scene.setup.imaging);
    struct Run {
      double coverage, offset, model;
      std::size_t points, wrong;
    };
    auto run = [&](double yaw_deg, bool remove) {
      StereoMoireRig rig = scene.setup.rig;
      const ProjectorModel& P = rig.projector();
      const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() * P.R();
      rig.setProjector(ProjectorModel(P.K(), R, P.T(), P.width(), P.height(), P.pattern()));
      StereoReconstructor::Params p;
      p.min_depth_mm = scene.info.stereo_moire.min_depth_mm;
      p.max_depth_mm = scene.info.stereo_moire.max_depth_mm;
      p.stereo_moire.remove_residual_offset = remove;
      const auto rec = StereoReconstructor::create(rig, p);
      const auto ws = rec->createWorkspace();
      rec->compute(scene.frame, *ws);
      const auto& st = static_cast<const StereoMoireReconstructor::Stats&>(ws->stats());
      const GroundTruthEvaluator ev(vr, rec->rectification());
      const CorrespondenceReport cr = ev.evaluateCorrespondence(ws->matches());
      return Run{ev.evaluate(ws->matches()).coverage(), st.residual_offset_px, st.model_sigma_px, cr.matches, cr.wrong};
    };
    const Run exact = run(0, true), off = run(0.1, false), on = run(0.1, true);
    std::printf("seed %d: exact %.1f %% (offset %.3f px); yawed 0.1 deg: %.1f %%, %zu of %zu wrong (model %.3f px) -> "
                "%.1f %%, %zu of %zu wrong (offset %.3f px, model %.3f px)\n",
                static_cast<int>(seed), 100 * exact.coverage, exact.offset, 100 * off.coverage, off.wrong, off.points,
                off.model, 100 * on.coverage, on.wrong, on.points, on.offset, on.model);
    EXPECT_EQ(exact.offset, 0.0f);
    EXPECT_GT(std::abs(on.offset), 0.15);
    EXPECT_LT(on.model, off.model);
    EXPECT_GE(on.coverage, off.coverage + 0.03);
    EXPECT_LE(on.wrong, on.points / 200);
  }
}

// The sinusoid form of the same ten scenes (N-step phase shifting, 4 steps; periods 8-32 px so
// that at least 20 fringes cross the view): a point per pixel, judged by its fringe order. The
// bounds guard what is measured (median coverage 98.0 % of the pixels both cameras see lit and
// well modulated, 0.009 % of all points in a wrong order, 0.053 % in the worst scene, seed 5: an
// 8.4 mm baseline; before the per-piece margin 98.0 %, 0.092 %, 1.15 %), with a
// margin; the worst-scene bound is issue 11's target for every scene (0.5 %). Its targets over
// the 200-scene family (median >= 95 %, <= 0.5 % wrong in every scene) are in docs/dense.md.
TEST(FamilyQuality, SinusoidFormOfTheQuickSubset) {
  RandomFamilyParams fp = RandomFamilyParams::quick();
  fp.pattern = PatternType::Sinusoid;
  fp.steps = 4;
  fp.max_period_image_px = 32;
  std::vector<double> coverage;
  size_t points = 0, wrong = 0;
  double worst = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const RenderedRandomScene s = renderRandomScene(seed, fp);
    StereoReconstructor::Params p;  // create() picks the phase method from the sinusoid rig
    p.min_depth_mm = s.info.stereo_moire.min_depth_mm;
    p.max_depth_mm = s.info.stereo_moire.max_depth_mm;
    const auto rec = StereoReconstructor::create(s.setup.rig, p);
    auto ws = rec->createWorkspace();
    rec->compute(s.frame, *ws);
    const auto& pw = dynamic_cast<const PhaseStereoReconstructor::Workspace&>(*ws);
    const VirtualRig vr(s.setup.rig, s.setup.scene, s.setup.imaging);
    const GroundTruthEvaluator ev(vr, rec->rectification());
    const DenseReport d = ev.evaluateDense(ws->matches(), pw.leftPhase().mask, pw.rightPhase().mask);
    std::printf("seed %2d: coverage %.1f %%, wrong %.3f %% of %zu\n", static_cast<int>(seed), 100 * d.coverage(),
                100 * d.wrongOrderRatio(), d.points);
    coverage.push_back(d.coverage());
    points += d.points;
    wrong += d.wrong_order;
    worst = std::max(worst, d.wrongOrderRatio());
  }
  std::sort(coverage.begin(), coverage.end());
  const double median = 0.5 * (coverage[4] + coverage[5]);
  std::printf("sinusoid form: coverage median %.1f %%; wrong pooled %.3f %%, worst scene %.3f %%\n", 100 * median,
              100.0 * wrong / points, 100 * worst);
  EXPECT_GE(median, 0.96);
  EXPECT_LE(static_cast<double>(wrong) / points, 0.001);
  EXPECT_LE(worst, 0.005);
}
