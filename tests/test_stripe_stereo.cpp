// Cameras-only stripe stereo and Gray-code stereo on the virtual rig, against its truth: the same
// code paths as the real data (test_real_data), with answers known to the last digit.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/disparity_comparison.h"
#include "moire_pcl/evaluation/family_evaluation.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/fringe/gray_code_decoder.h"
#include "moire_pcl/reconstruction/gray_code_stereo.h"
#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"
#include "moire_pcl/reconstruction/temporal_correlation_stereo.h"
#include "moire_pcl/simulation/random_scenes.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace moire_pcl;

namespace {

// Gray bit b of the projector column as a stripe pattern: lit for columns n with
// bit_b(gray(n)) = 1, i.e. [2^b - 0.5, 3 * 2^b - 0.5) modulo 2^(b + 2).
FringePattern grayBit(int b, bool inverse) {
  FringePattern f;
  f.period_px = std::ldexp(1.0, b + 2);
  f.duty = 0.5;
  f.offset_px = std::ldexp(1.0, b) - 0.5 + (inverse ? 0.5 * f.period_px : 0.0);
  return f;
}

// True disparity f B / z on the left grid, NaN where the pixel is unlit or the right camera
// cannot see its point.
cv::Mat disparityTruth(const VirtualRig& vr, const StereoMoireRig& rig) {
  const CameraGroundTruth gt = vr.groundTruth(CameraId::Left);
  cv::Mat truth(gt.depth.size(), CV_32F, cv::Scalar(std::nanf("")));
  const double fb = rig.left().fx() * rig.baseline();
  for (int v = 0; v < truth.rows; ++v)
    for (int u = 0; u < truth.cols; ++u) {
      const cv::Vec3d X = gt.point.at<cv::Vec3d>(v, u);
      if (gt.lit.at<std::uint8_t>(v, u) && vr.isVisible(CameraId::Right, {X[0], X[1], X[2]}))
        truth.at<float>(v, u) = static_cast<float>(fb / gt.depth.at<double>(v, u));
    }
  return truth;
}

struct GrayScene {
  SimulatedSetup setup = makePaperScene("paper-env2");
  GrayCodeSequence left, right;
  cv::Mat truth;  // true disparity on the left grid (f B / z), NaN where the right camera cannot see
  GrayScene() {
    ImagingParams im = setup.imaging;
    im.supersampling = 3;
    const int top = 9, bottom = 3;  // the projector is 1024 columns wide: bit 9 is the MSB
    for (int b = top; b >= bottom; --b)
      for (bool inv : {false, true}) {
        StereoMoireRig rig = setup.rig;
        ProjectorModel p = rig.projector();
        p.setPattern(grayBit(b, inv));
        rig.setProjector(p);
        VirtualRig vr(rig, setup.scene, im);
        (inv ? left.inverse : left.normal).push_back(vr.renderImage(CameraId::Left, 0, 100 + 2 * b + inv));
        (inv ? right.inverse : right.normal).push_back(vr.renderImage(CameraId::Right, 0, 200 + 2 * b + inv));
      }
    VirtualRig vr(setup.rig, setup.scene, im);
    left.white = vr.renderUniform(CameraId::Left, 1.0, 7);
    right.white = vr.renderUniform(CameraId::Right, 1.0, 8);
    left.black = vr.renderUniform(CameraId::Left, 0.0, 9);
    right.black = vr.renderUniform(CameraId::Right, 0.0, 10);
    truth = disparityTruth(vr, setup.rig);
  }
};

const GrayScene& grayScene() {
  static GrayScene s;
  return s;
}

}  // namespace

TEST(GrayCodeDecoder, DecodesProjectorColumnsOfTheVirtualRig) {
  const GrayScene& g = grayScene();
  const GrayCodeDecoder dec;
  const cv::Mat codes = dec.decode(g.left.normal, g.left.inverse, g.left.white, g.left.black);
  const VirtualRig vr(g.setup.rig, g.setup.scene, g.setup.imaging);
  const CameraGroundTruth gt = vr.groundTruth(CameraId::Left);
  // 7 bits (9..3) give the column in units of 8: code = floor((column + 0.5) / 8).
  size_t lit = 0, right = 0;
  for (int v = 0; v < codes.rows; v += 3)
    for (int u = 0; u < codes.cols; u += 3) {
      const double col = gt.projector_column.at<double>(v, u);
      if (!gt.lit.at<std::uint8_t>(v, u)) continue;
      ++lit;
      const int expect = static_cast<int>(std::floor((col + 0.5) / 8.0));
      right += codes.at<int>(v, u) == expect;
    }
  ASSERT_GT(lit, 5000u);
  EXPECT_GE(right, lit * 97 / 100);  // the rest sit within blur of a code boundary
  EXPECT_EQ(GrayCodeDecoder::fromGray(GrayCodeDecoder::toGray(1234)), 1234);
  std::vector<cv::Mat> none;
  EXPECT_THROW(dec.decode(g.left.normal, none), ImageError);
}

TEST(GrayCodeStereo, SubPixelDisparityAgainstTheTruth) {
  const GrayScene& g = grayScene();
  const GrayCodeStereo gs(g.setup.rig);
  const cv::Mat d = gs.disparity(g.left, g.right);
  std::vector<float> err;
  size_t truth_n = 0;
  for (int v = 0; v < d.rows; ++v)
    for (int u = 0; u < d.cols; ++u) {
      const float t = g.truth.at<float>(v, u), x = d.at<float>(v, u);
      truth_n += std::isfinite(t);
      if (std::isfinite(t) && std::isfinite(x)) err.push_back(std::abs(x - t));
    }
  ASSERT_FALSE(err.empty());
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  const float median = err[err.size() / 2];
  std::nth_element(err.begin(), err.begin() + err.size() * 99 / 100, err.end());
  std::printf("Gray-code disparity: median error %.3f px, p99 %.3f px, %zu of %zu pixels\n", median,
              err[err.size() * 99 / 100], err.size(), truth_n);
  EXPECT_LT(median, 0.05);
  EXPECT_LT(err[err.size() * 99 / 100], 0.5);
  // Each bit is unreadable within ~1 px of its own edges (|normal - inverse| small there).
  EXPECT_GE(err.size(), truth_n * 65 / 100);
  // The classic centroid matching is as coarse as a code is wide (8 columns: ~9 px here).
  GrayCodeStereo::Params cp;
  cp.method = GrayCodeStereo::Params::Method::CodeCentroid;
  const cv::Mat c = GrayCodeStereo(g.setup.rig, cp).disparity(g.left, g.right);
  std::vector<float> ce;
  for (int v = 0; v < c.rows; v += 2)
    for (int u = 0; u < c.cols; u += 2)
      if (std::isfinite(g.truth.at<float>(v, u)) && std::isfinite(c.at<float>(v, u)))
        ce.push_back(std::abs(c.at<float>(v, u) - g.truth.at<float>(v, u)));
  std::nth_element(ce.begin(), ce.begin() + ce.size() / 2, ce.end());
  EXPECT_LT(ce[ce.size() / 2], 0.3 * 9.0);
  EXPECT_GT(ce[ce.size() / 2], median);  // sub-pixel boundaries beat integer centroids
}

// Space-time stereo on a temporal sequence: 4-step sinusoids at three periods (12 frames per
// camera), so that each column's profile over the frames is its own. Against the virtual rig's
// truth, most lit pixels both cameras see are matched within half a pixel and almost none is far
// off; a window that leaves the true disparity out finds nothing rather than an alias.
TEST(TemporalCorrelationStereo, SpaceTimeDisparityAgainstTheTruth) {
  SimulatedSetup setup = makePaperScene("paper-env2");
  setup.imaging.supersampling = 1;  // the profiles need no sub-pixel edge rendering
  std::vector<cv::Mat> l, r;
  for (double period : {13.0, 47.0, 170.0}) {
    StereoMoireRig rig = setup.rig;
    ProjectorModel pm = rig.projector();
    FringePattern f;
    f.type = PatternType::Sinusoid;
    f.period_px = period;
    f.steps = 4;
    pm.setPattern(f);
    rig.setProjector(pm);
    const VirtualRig vr(rig, setup.scene, setup.imaging);
    for (int k = 0; k < 4; ++k) {
      const std::uint64_t seed = 300 + 10 * static_cast<std::uint64_t>(period) + k;
      l.push_back(vr.renderImage(CameraId::Left, k, seed));
      r.push_back(vr.renderImage(CameraId::Right, k, seed + 5));
    }
  }
  TemporalCorrelationStereo::Params p;
  p.min_depth_mm = 300;
  p.max_depth_mm = 1500;
  const TemporalCorrelationStereo tc(setup.rig, p);
  const cv::Mat d = tc.disparity(l, r);
  const cv::Mat truth = disparityTruth(VirtualRig(setup.rig, setup.scene, setup.imaging), setup.rig);
  size_t truth_n = 0, found = 0, close = 0, far = 0;
  for (int v = 0; v < d.rows; ++v)
    for (int u = 0; u < d.cols; ++u) {
      const float t = truth.at<float>(v, u), e = d.at<float>(v, u);
      if (!std::isfinite(t)) continue;
      ++truth_n;
      if (!std::isfinite(e)) continue;
      ++found;
      close += std::abs(e - t) <= 0.5f;
      far += std::abs(e - t) > 2.0f;
    }
  std::printf("space-time stereo, %zu frames: %zu of %zu truth pixels, %zu within 0.5 px, %zu > 2 px off\n", l.size(),
              found, truth_n, close, far);
  ASSERT_GT(truth_n, 100000u);
  EXPECT_GT(found, truth_n * 6 / 10);
  EXPECT_GT(close, found * 9 / 10);
  EXPECT_LT(far, found / 200);
  // The scene lies at 500-900 mm; a window for 1.6-3 m holds none of it.
  p.min_depth_mm = 1600;
  p.max_depth_mm = 3000;
  const cv::Mat none = TemporalCorrelationStereo(setup.rig, p).disparity(l, r);
  EXPECT_LT(static_cast<size_t>(cv::countNonZero(none == none)), found / 100);  // NaN != NaN
  // 16-bit frames of the same levels read on the 8-bit scale: the same disparities.
  std::vector<cv::Mat> l16(l.size()), r16(r.size());
  for (size_t k = 0; k < l.size(); ++k) {
    l[k].convertTo(l16[k], CV_16U, 257);
    r[k].convertTo(r16[k], CV_16U, 257);
  }
  const cv::Mat d16 = tc.disparity(l16, r16);
  EXPECT_EQ(cv::countNonZero(d16 == d16), cv::countNonZero(d == d));
  EXPECT_LT(cv::norm(d16, d, cv::NORM_INF, d == d), 1e-3);
  std::vector<cv::Mat> mixed = l;
  mixed[1] = l16[1];
  EXPECT_THROW(tc.disparity(mixed, r), ImageError);
  EXPECT_THROW(tc.disparity(l, std::vector<cv::Mat>(r.begin(), r.begin() + 3)), ImageError);
  p.min_ncc = 0;
  EXPECT_THROW(TemporalCorrelationStereo(setup.rig, p), ParameterError);
}

TEST(StripeStereo, CamerasOnlyAgainstTheTruthAndTheGrayCode) {
  const GrayScene& g = grayScene();
  const auto& s = test::rendered("paper-env2");
  StereoMoireRig cams = s.setup.rig;
  cams.clearProjector();
  StripeStereoReconstructor::Params p;
  p.min_depth_mm = 300;  // disparity 13 .. 35 px: wider than one fringe order (~5 px)
  p.max_depth_mm = 800;
  const StripeStereoReconstructor rec(cams, p);
  StripeStereoReconstructor::Workspace ws;
  rec.match(s.frame.left[0], s.frame.right[0], ws);
  GroundTruthEvaluator ev(*s.rig, rec.rectification());
  const AccuracyReport r = ev.evaluate(ws.matches());
  std::printf("cameras-only stripe stereo on paper-env2: %zu points, RMS %.3f mm, ambiguous %zu\n", r.points, r.rms_mm,
              ws.stats().ambiguous);
  EXPECT_GT(r.points, 4000u);
  // Eq. (4) with a 13 mm baseline: about 1 mm, like the stereo-moire `stereo` depth mode.
  EXPECT_LT(r.rms_mm, 2.0);
  EXPECT_LT(r.max_mm, 15.0);
  // Against the dense Gray-code stereo of the same scene: within a pixel, no stripe off.
  const cv::Mat d = GrayCodeStereo(g.setup.rig).disparity(g.left, g.right);
  const DisparityAgreement a = compareWithDisparity(ws.matches(), d, 3.0);
  EXPECT_GE(a.withinRatio(), 0.97);
  EXPECT_EQ(a.order_errors, 0u);
  // A reference of another type, or no order tolerance, is refused with a typed error.
  cv::Mat d64;
  d.convertTo(d64, CV_64F);
  EXPECT_THROW(compareWithDisparity(ws.matches(), d64), ImageError);
  EXPECT_THROW(compareWithDisparity(ws.matches(), d, 0.0), ParameterError);
}

TEST(StripeStereo, AmbiguityIsCountedAndNeverGuessed) {
  // A working range of 120 mm .. 5 m holds ~15 same-type candidates per edge on the seed rig
  // (stripes ~100 px apart, disparities 2 .. 87 px): only the neighbours' evidence may decide.
  const auto& s = test::rendered("paper-env1");
  StereoMoireRig cams = s.setup.rig;
  cams.clearProjector();
  StripeStereoReconstructor::Params p;
  p.min_depth_mm = 120;
  p.max_depth_mm = 5000;
  const StripeStereoReconstructor rec(cams, p);
  StripeStereoReconstructor::Workspace ws;
  rec.match(s.frame.left[0], s.frame.right[0], ws);
  GroundTruthEvaluator ev(*s.rig, rec.rectification());
  const AccuracyReport r = ev.evaluate(ws.matches());
  size_t far = 0;
  for (const EdgeMatch& m : ws.matches()) far += ev.truthOf(m).distance_mm > 20.0;  // a stripe off: ~50+ mm
  EXPECT_EQ(far, 0u);
  EXPECT_GT(ws.stats().ambiguous + ws.stats().matched, ws.stats().right_edges / 2);
  std::printf("wide window: %zu points, RMS %.3f mm, p99 %.3f mm, max %.3f mm, ambiguous %zu\n", r.points, r.rms_mm,
              r.p99_mm, r.max_mm, ws.stats().ambiguous);
  // Eq. (4) with 13 mm: ~0.6 mm on faces, several mm at the box's silhouettes, where the two
  // cameras see different backgrounds beside the edge (measured 2.4 mm RMS, 10 mm max).
  EXPECT_LT(r.rms_mm, 3.0);
}

TEST(StripeStereo, BadInputs) {
  const auto& s = test::rendered("paper-env1");
  StripeStereoReconstructor rec(s.setup.rig);
  StripeStereoReconstructor::Workspace ws;
  EXPECT_THROW(rec.match(cv::Mat(), s.frame.right[0], ws), ImageError);
  EXPECT_THROW(rec.match(cv::Mat(10, 10, CV_8U), s.frame.right[0], ws), ImageError);
  StripeStereoReconstructor::Params p;
  p.max_candidates = 0;
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, p), ParameterError);
  for (double bad : {0.0, -0.1, 1.5}) {
    StripeStereoReconstructor::Params q;
    q.region_link_fraction = bad;
    EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, q), ParameterError) << bad;
  }
  StripeStereoReconstructor::Params r;
  r.region_margin_per_row = -1;
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, r), ParameterError);
  StripeStereoReconstructor::Params nb;
  nb.neighbourhood_edges = -1;
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError);
  nb = StripeStereoReconstructor::Params();
  nb.neighbourhood_margin = 0;  // would drop every candidate, the best too
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError);
  nb = StripeStereoReconstructor::Params();
  nb.neighbourhood_tolerance = 1.0;
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError);
  for (double bad : {0.0, 1.5, -0.5}) {
    StripeStereoReconstructor::Params q;
    q.appearance_lone_ncc = bad;
    EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, q), ParameterError) << bad;
  }
  nb = StripeStereoReconstructor::Params();
  nb.appearance_half_width = -1;
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError);
  for (double bad : {0.5, std::nan("")}) {
    nb = StripeStereoReconstructor::Params();
    nb.appearance_lone_contrast = bad;
    EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError) << bad;
  }
  nb = StripeStereoReconstructor::Params();
  nb.appearance_lone_ncc = std::nan("");
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError);
  for (int bad : {-1, 17}) {
    nb = StripeStereoReconstructor::Params();
    nb.appearance_half_height = bad;
    EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError) << bad;
  }
  nb = StripeStereoReconstructor::Params();
  nb.appearance_half_width = 65;
  EXPECT_THROW(StripeStereoReconstructor(s.setup.rig, nb), ParameterError);
  EXPECT_THROW(normalizeStripes(s.frame.left[0], cv::Mat(), cv::Mat()), ImageError);
}

// Lone candidates (StripeStereoParams::appearance_lone_ncc), on random family scenes whose
// cameras-only working range is narrowed to 0.8 stripe periods (widened where the scene is
// deeper): most edges then have one candidate and no alias within reach. The curve stages leave
// some of them open (curves whose rows disagree); the images around the pair decide those, and
// leave them out where the partner is hidden. Measured (seeds 3, 11, 16, 24): 62 766 -> 63 501
// points, 12 of the 735 added wrong, 705 more truth edges found.
namespace {
// Cameras-only reconstruction of a rendered family scene in its own working range (the other
// parameters as `p` has them), judged against the truth.
CorrespondenceReport camerasOnlyOnScene(const RenderedRandomScene& sc, StripeStereoReconstructor::Params p = {}) {
  p.min_depth_mm = sc.info.cameras_only.min_depth_mm;
  p.max_depth_mm = sc.info.cameras_only.max_depth_mm;
  const StripeStereoReconstructor rec(camerasOnly(sc.setup.rig), p);
  StripeStereoReconstructor::Workspace ws;
  rec.compute(sc.frame, ws);
  const VirtualRig vr(sc.setup.rig, sc.setup.scene, sc.setup.imaging);
  return GroundTruthEvaluator(vr, rec.rectification()).evaluateCorrespondence(ws.matches());
}
StripeStereoReconstructor::Params withoutLoneCandidates() {
  StripeStereoReconstructor::Params p;
  p.appearance_half_width = 0;
  return p;
}
}  // namespace

TEST(StripeStereo, LoneCandidatesAreConfirmedByTheImagesAroundThem) {
  RandomFamilyParams fp = RandomFamilyParams::quick();
  fp.cameras_only_window_periods = 0.8;
  size_t points[2] = {0, 0}, wrong[2] = {0, 0}, found[2] = {0, 0};
  for (std::uint64_t seed : {3, 11, 16, 24}) {
    const RenderedRandomScene sc = renderRandomScene(seed, fp);
    for (int on = 0; on < 2; ++on) {
      const CorrespondenceReport cr = on ? camerasOnlyOnScene(sc) : camerasOnlyOnScene(sc, withoutLoneCandidates());
      points[on] += cr.matches;
      wrong[on] += cr.wrong;
      found[on] += cr.truth_found;
    }
  }
  std::printf("lone candidates off: %zu points, %zu wrong, %zu truth edges found; on: %zu, %zu, %zu\n", points[0], wrong[0],
              found[0], points[1], wrong[1], found[1]);
  ASSERT_GT(points[1], points[0] + 500);
  EXPECT_GT(found[1], found[0] + 500);
  EXPECT_LE(wrong[1], wrong[0] + (points[1] - points[0]) / 20);  // <= 5 % of the added points wrong
  // Where the images decide: family seed 157 with its 3-period window has lone edges whose
  // partner is hidden. The correlation over both window halves leaves them out (measured: 16
  // wrong points with and without lone candidates; 33 with the correlation threshold near 0).
  const RenderedRandomScene sc = renderRandomScene(157, RandomFamilyParams::quick());
  const size_t off = camerasOnlyOnScene(sc, withoutLoneCandidates()).wrong, on = camerasOnlyOnScene(sc).wrong;
  std::printf("seed 157: %zu wrong points without lone candidates, %zu with\n", off, on);
  EXPECT_LE(on, off);
}

// Region links need alike right edges (StripeStereoParams::region_link_level_ratio). On family
// seeds 139 and 205 (periodic stripes of 10 and 20 px; a plane and a cylinder before a wall, and
// four objects before one) an alias continues a surface's disparity across a depth edge, and the region test
// weighed the joined surfaces as one: 30 % and 19 % of the points wrong, whole surfaces a period
// off. Measured: 6 296 -> 102 and 3 677 -> 162 wrong points, for 6 225 and 3 533 fewer points.
TEST(StripeStereo, RegionsDoNotJoinSurfacesWhoseLevelsDiffer) {
  StripeStereoReconstructor::Params off;
  off.region_link_level_ratio = 0;
  for (std::uint64_t seed : {139, 205}) {
    const RenderedRandomScene sc = renderRandomScene(seed, RandomFamilyParams::quick());
    const CorrespondenceReport a = camerasOnlyOnScene(sc, off), b = camerasOnlyOnScene(sc);
    std::printf("seed %d: without the level condition %zu points, %zu wrong; with it %zu, %zu\n", static_cast<int>(seed),
                a.matches, a.wrong, b.matches, b.wrong);
    EXPECT_LT(b.wrong * 10, a.wrong) << seed;
    ASSERT_LE(b.matches, a.matches) << seed;
    // What the condition removes is wrong: at most 5 % of the removed points were correct.
    const long correct_lost = (static_cast<long>(a.matches) - static_cast<long>(a.wrong)) -
                              (static_cast<long>(b.matches) - static_cast<long>(b.wrong));
    EXPECT_LE(correct_lost, static_cast<long>(a.matches - b.matches) / 20) << seed;
  }
}

// Texture changes the levels along a surface too; there the frame's own spread of the ratio
// (region_link_level_quantile) must keep the condition from cutting the surface's regions.
// Family seed 12 with every object's albedo a checker of 8 mm squares (0.55 of its albedo):
// measured 71.4 % coverage without the condition, 71.4 % with it, 65.5 % with the fixed 1.25
// ratio alone.
TEST(StripeStereo, RegionLinkLevelsFollowTheFramesTexture) {
  const RenderedRandomScene sc = renderRandomScene(12, RandomFamilyParams::quick());
  Scene scene;
  for (const SceneObject& o : sc.setup.scene.objects()) {
    AlbedoTexture t = o.albedo;
    t.kind = AlbedoTexture::Kind::Checker;
    t.albedo2 = 0.55 * t.albedo;
    t.period_mm = 8;
    scene.add(o.name, o.shape, t);
  }
  RenderedRandomScene textured = sc;
  textured.setup.scene = scene;
  textured.frame = VirtualRig(sc.setup.rig, scene, sc.setup.imaging).render(0);
  StripeStereoReconstructor::Params off, fixed;
  off.region_link_level_ratio = 0;
  fixed.region_link_level_quantile = 0;
  const double c_off = camerasOnlyOnScene(textured, off).coverage(), c = camerasOnlyOnScene(textured).coverage(),
               c_fixed = camerasOnlyOnScene(textured, fixed).coverage();
  std::printf("textured seed 12: coverage %.3f without the level condition, %.3f with it, %.3f with the fixed ratio\n",
              c_off, c, c_fixed);
  EXPECT_GE(c, c_off - 0.01);
  EXPECT_LT(c_fixed, c - 0.03);  // the fixed ratio alone would cut the textured surface's regions
}

TEST(StripeStereo, RegionLinkLevelParametersAreChecked) {
  for (double good : {0.0, 1.0, 1.25}) {
    StripeStereoReconstructor::Params p;
    p.region_link_level_ratio = good;
    EXPECT_NO_THROW(p.validate()) << good;
  }
  for (double good : {0.0, 1.0}) {
    StripeStereoReconstructor::Params p;
    p.region_link_level_quantile = good;
    EXPECT_NO_THROW(p.validate()) << good;
  }
  for (double bad : {0.5, -1.0, std::nan("")}) {
    StripeStereoReconstructor::Params p;
    p.region_link_level_ratio = bad;
    EXPECT_THROW(p.validate(), ParameterError) << bad;
  }
  for (double bad : {-0.1, 1.5, std::nan("")}) {
    StripeStereoReconstructor::Params p;
    p.region_link_level_quantile = bad;
    EXPECT_THROW(p.validate(), ParameterError) << bad;
  }
}
