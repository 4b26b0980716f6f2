// Stripe edge detection on rendered edges: sub-pixel accuracy against the virtual rig's truth,
// its claimed uncertainty, and robustness to ambient light, albedo and bit depth.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numeric>

using namespace moire_pcl;

namespace {

struct EdgeErrors {
  size_t truth = 0, found = 0;
  double mean = 0, rms = 0, normalized_rms = 0;  // normalized: error / claimed sigma
};

// Detected left-image edges against the true light-plane edges of a rendered plane.
EdgeErrors compare(const VirtualRig& vr, const cv::Mat& image) {
  const StereoRectification rect(vr.rig());
  GroundTruthEvaluator ev(vr, rect);
  StripeEdges edges;
  StripeEdgeDetector().detect(image, edges);
  EdgeErrors r;
  double s = 0, s2 = 0, n2 = 0;
  for (const TruthEdge& t : ev.truthEdges()) {
    if (t.x < 8 || t.x > image.cols - 9) continue;  // plateaus need room at the borders
    ++r.truth;
    const StripeEdge* row = edges.row(t.row);
    for (int i = 0; i < edges.count(t.row); ++i) {
      const double e = row[i].x - t.x;
      if (std::abs(e) < 1.0) {
        ++r.found;
        s += e;
        s2 += e * e;
        n2 += (e / edges.positionSigma(row[i])) * (e / edges.positionSigma(row[i]));
        break;
      }
    }
  }
  if (r.found) {
    r.mean = s / r.found;
    r.rms = std::sqrt(s2 / r.found);
    r.normalized_rms = std::sqrt(n2 / r.found);
  }
  return r;
}

PaperSceneParams planeAt(double z, double noise) {
  PaperSceneParams p;
  p.plane_distance_mm = z;
  p.imaging.read_noise_gl = noise;
  return p;
}

}  // namespace

TEST(StripeEdgeDetector, SubPixelAccuracyWithoutNoise) {
  const auto& s = test::rendered("paper-plane", planeAt(520, 0.0), "noiseless");
  const EdgeErrors e = compare(*s.rig, s.frame.left[0]);
  ASSERT_GT(e.truth, 4000u);
  EXPECT_GE(e.found, e.truth * 99 / 100);
  // Quantisation to 8 bits is the only noise: the interpolator's bias must be far below it.
  EXPECT_LT(std::abs(e.mean), 0.01) << "mean error " << e.mean;
  EXPECT_LT(e.rms, 0.015) << "rms error " << e.rms;
}

TEST(StripeEdgeDetector, SubPixelAccuracyAndHonestUncertaintyAtSigma2) {
  const auto& s = test::rendered("paper-plane", planeAt(520, 2.0), "sigma2");
  const EdgeErrors e = compare(*s.rig, s.frame.left[0]);
  EXPECT_GE(e.found, e.truth * 99 / 100);
  EXPECT_LT(std::abs(e.mean), 0.01) << "mean error " << e.mean;
  EXPECT_LT(e.rms, 0.06) << "rms error " << e.rms;
  // The claimed per-edge sigma is what the matcher's gates are built on: it must be right
  // within a factor of 1.5 either way.
  EXPECT_GT(e.normalized_rms, 1 / 1.5) << "claimed sigma too pessimistic";
  EXPECT_LT(e.normalized_rms, 1.5) << "claimed sigma too optimistic";
}

TEST(StripeEdgeDetector, NoiseEstimateFollowsTheRenderedNoise) {
  for (double sigma : {1.0, 2.0, 5.0}) {
    const auto& s = test::rendered("paper-plane", planeAt(520, sigma), "noise" + std::to_string(sigma));
    const double est = StripeEdgeDetector::estimateNoise(s.frame.left[0]);
    // Quantisation adds 1/sqrt(12) in quadrature; the estimate may run a little high.
    const double truth = std::sqrt(sigma * sigma + 1.0 / 12);
    EXPECT_GT(est, 0.9 * truth) << "sigma " << sigma;
    EXPECT_LT(est, 1.25 * truth) << "sigma " << sigma;
  }
}

TEST(StripeEdgeDetector, EdgesDoNotMoveWithAmbientLightOrAlbedo) {
  // Same geometry and noise seed, different photometry: edge positions stay put.
  PaperSceneParams a = planeAt(520, 1.0), b = a;
  b.imaging.ambient_level_gl = 90;   // strong ambient light
  b.plane_albedo = 0.35;             // dark surface
  const auto& sa = test::rendered("paper-plane", a, "photometry-a");
  const auto& sb = test::rendered("paper-plane", b, "photometry-b");
  const EdgeErrors ea = compare(*sa.rig, sa.frame.left[0]);
  const EdgeErrors eb = compare(*sb.rig, sb.frame.left[0]);
  EXPECT_GE(eb.found, eb.truth * 98 / 100);
  EXPECT_LT(std::abs(eb.mean), 0.02);
  EXPECT_LT(eb.rms, 3 * ea.rms + 0.02) << "ambient/albedo moved the edges";
}

TEST(StripeEdgeDetector, SixteenBitImagesGiveTheSameEdges) {
  const auto& s = test::rendered("paper-plane", planeAt(520, 2.0), "sigma2");
  cv::Mat img16;
  s.frame.left[0].convertTo(img16, CV_16U, 257.0);
  // The noise estimates agree (16-bit data made from 8-bit data is coarsely quantised, so only
  // roughly); with the same noise, detection is the same to rounding.
  EXPECT_NEAR(StripeEdgeDetector::estimateNoise(s.frame.left[0]), StripeEdgeDetector::estimateNoise(img16), 0.5);
  StripeEdgeDetector::Params p;
  p.noise_sigma_gl = 2.0;
  StripeEdges e8, e16;
  StripeEdgeDetector(p).detect(s.frame.left[0], e8);
  StripeEdgeDetector(p).detect(img16, e16);
  ASSERT_EQ(e8.total(), e16.total());
  for (int v = 0; v < e8.rows(); v += 7)
    for (int i = 0; i < e8.count(v); ++i) {
      EXPECT_NEAR(e8.row(v)[i].x, e16.row(v)[i].x, 1e-3);
      EXPECT_NEAR(e8.row(v)[i].contrast, e16.row(v)[i].contrast, 1e-2);
      EXPECT_EQ(e8.row(v)[i].type, e16.row(v)[i].type);
    }
}

TEST(StripeEdgeDetector, SyntheticStepsTypesAndWeakEdges) {
  // Hand-made row: dark 20, bright 180 from x = 40.3 to 90.7 (blurred), a weak 5-level ripple
  // at 120 and a shading ramp; expect exactly one rising and one falling edge.
  cv::Mat img(3, 200, CV_8U);
  for (int x = 0; x < 200; ++x) {
    auto step = [](double x, double e) { return 0.5 * std::erfc(-(x - e) / (1.0 * M_SQRT2)); };
    double v = 20 + 160 * (step(x, 40.3) - step(x, 90.7)) + 5 * step(x, 120.0) + 0.2 * x;
    for (int r = 0; r < 3; ++r) img.at<std::uint8_t>(r, x) = static_cast<std::uint8_t>(std::lround(v));
  }
  StripeEdge e[16];
  const int n = StripeEdgeDetector().detectRow(img, 1, e, 16, 1.0);
  ASSERT_EQ(n, 2);
  EXPECT_EQ(e[0].type, EdgeType::Rising);
  EXPECT_EQ(e[1].type, EdgeType::Falling);
  EXPECT_NEAR(e[0].x, 40.3, 0.05);
  EXPECT_NEAR(e[1].x, 90.7, 0.05);
  EXPECT_NEAR(e[0].contrast, 160, 8);
}

TEST(StripeEdgeDetector, TwoStepsBesideEachOtherAreSplit) {
  // A silhouette (bright 240 -> 180) 3.7 px before a stripe edge (180 -> 15): the stripe edge
  // must come out at its own position, not pulled by the silhouette.
  cv::Mat img(1, 120, CV_8U);
  auto step = [](double x, double e) { return 0.5 * std::erfc(-(x - e) / (0.9 * M_SQRT2)); };
  for (int x = 0; x < 120; ++x)
    img.at<std::uint8_t>(0, x) = static_cast<std::uint8_t>(
        std::lround(15 + 225 * (1 - step(x, 60.0)) + 165 * (step(x, 60.0) - step(x, 63.7)) - 0 * x));
  StripeEdge e[16];
  const int n = StripeEdgeDetector().detectRow(img, 0, e, 16, 1.0);
  bool found = false;
  for (int i = 0; i < n; ++i)
    if (std::abs(e[i].x - 63.7) < 0.5) {
      found = true;
      EXPECT_NEAR(e[i].x, 63.7, 0.08);
    }
  EXPECT_TRUE(found);
}

TEST(StripeEdgeDetector, BadImagesThrow) {
  StripeEdges edges;
  EXPECT_THROW(StripeEdgeDetector().detect(cv::Mat(), edges), ImageError);
  EXPECT_THROW(StripeEdgeDetector().detect(cv::Mat(10, 10, CV_8UC3), edges), ImageError);
  EXPECT_THROW(StripeEdgeDetector().detect(cv::Mat(10, 10, CV_32F), edges), ImageError);
  StripeEdgeDetector::Params bad;
  bad.min_gradient_gl = 0;
  EXPECT_THROW(StripeEdgeDetector{bad}, ParameterError);
}
