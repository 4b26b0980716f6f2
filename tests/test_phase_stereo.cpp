// Dense mode: the N-step phase decoder on synthetic images, and phase-shift stereo on the virtual
// rig against its ground truth (issue 11's scenes: at least 20 fringe periods across the view,
// noise sigma 2).
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/fringe/phase_shift_decoder.h"
#include "moire_pcl/reconstruction/phase_stereo_reconstructor.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/phase_unwrapping.hpp>

#include <cmath>
#include <map>
#include <memory>

using namespace moire_pcl;

namespace {

// N images of A + B cos(phi - 2 pi k / N) with phi = a ramp along x plus a slow term along y;
// with `gamma` > 0, of a projector with that response: A + B ((1 + cos(phi - 2 pi k / N)) / 2)^gamma.
std::vector<cv::Mat> synthetic(int n, int depth, double noise, cv::Mat& truth, double A = 110, double B = 70,
                               double gamma = 0) {
  const int w = 160, h = 120;
  truth.create(h, w, CV_64F);
  cv::RNG rng(7);
  std::vector<cv::Mat> out(n);
  const double scale = depth == CV_16U ? 257.0 : 1.0, maxv = depth == CV_16U ? 65535 : 255;
  for (int k = 0; k < n; ++k) out[k].create(h, w, depth);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double phi = 0.37 * x + 0.5 * std::sin(0.05 * y) - 3.0;
      truth.at<double>(y, x) = std::remainder(phi, 2 * M_PI);
      for (int k = 0; k < n; ++k) {
        const double c = std::cos(phi - 2 * M_PI * k / n);
        double I = A + B * (gamma > 0 ? std::pow(0.5 + 0.5 * c, gamma) : c) + (noise > 0 ? rng.gaussian(noise) : 0.0);
        I = std::clamp(std::round(I * scale), 0.0, maxv);
        if (depth == CV_16U) out[k].at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(I);
        else out[k].at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(I);
      }
    }
  return out;
}

double maxPhaseError(const WrappedPhase& p, const cv::Mat& truth) {
  double e = 0;
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x)
      e = std::max(e, std::abs(std::remainder(p.phase.at<float>(y, x) - truth.at<double>(y, x), 2 * M_PI)));
  return e;
}

}  // namespace

// Noise-free 8- and 16-bit images, 3, 4 and 7 steps: phase within the quantisation error,
// modulation and average as drawn.
TEST(PhaseShiftDecoder, RecoversPhaseModulationAndAverage) {
  PhaseShiftDecoder dec;
  for (int n : {3, 4, 7})
    for (int depth : {CV_8U, CV_16U}) {
      cv::Mat truth;
      const auto imgs = synthetic(n, depth, 0.0, truth);
      WrappedPhase p;
      dec.decode(imgs, p);
      // 8 bits: rounding to 0.5 gl of B = 70 moves the phase by at most ~0.5/70 rad.
      EXPECT_LT(maxPhaseError(p, truth), depth == CV_8U ? 0.012 : 1e-4) << n << " steps";
      EXPECT_NEAR(p.modulation.at<float>(60, 80), 70.0, depth == CV_8U ? 0.6 : 0.01);
      EXPECT_NEAR(p.average.at<float>(60, 80), 110.0, depth == CV_8U ? 0.5 : 0.01);
      EXPECT_EQ(p.valid, static_cast<size_t>(truth.total()));
    }
}

// The noise measured from the fit residuals (N >= 4) is the noise drawn, and the phase error
// it predicts is the phase error seen.
TEST(PhaseShiftDecoder, MeasuresNoiseAndPredictsThePhaseError) {
  for (int n : {4, 6}) {
    cv::Mat truth;
    const auto imgs = synthetic(n, CV_16U, 3.0, truth);
    WrappedPhase p;
    PhaseShiftDecoder().decode(imgs, p);
    EXPECT_NEAR(p.noise_sigma_gl, 3.0, 0.3) << n << " steps";
    double s2 = 0;
    for (int y = 0; y < truth.rows; ++y)
      for (int x = 0; x < truth.cols; ++x)
        s2 += std::pow(std::remainder(p.phase.at<float>(y, x) - truth.at<double>(y, x), 2 * M_PI), 2);
    const double rms = std::sqrt(s2 / truth.total());
    EXPECT_NEAR(rms / p.phaseSigma(70.0f), 1.0, 0.1) << n << " steps";
  }
}

// Shadows (modulation near the noise) and clipped pixels are masked; bad inputs are refused.
TEST(PhaseShiftDecoder, MasksShadowsAndSaturationAndRefusesBadInput) {
  cv::Mat truth;
  auto imgs = synthetic(4, CV_8U, 0.0, truth);
  for (auto& m : imgs) {
    m(cv::Rect(0, 0, 20, 20)).setTo(30);   // a shadow: ambient light only
    m(cv::Rect(40, 0, 20, 20)) += 150;     // overexposed: clipped at 255
  }
  WrappedPhase p;
  PhaseShiftDecoder().decode(imgs, p);
  EXPECT_EQ(cv::countNonZero(p.mask(cv::Rect(0, 0, 20, 20))), 0);
  EXPECT_EQ(cv::countNonZero(p.mask(cv::Rect(40, 0, 20, 20))), 0);
  EXPECT_EQ(cv::countNonZero(p.mask(cv::Rect(80, 40, 40, 40))), 1600);
  EXPECT_EQ(p.saturated, 400u);
  EXPECT_GE(p.low_modulation, 400u);
  EXPECT_THROW(PhaseShiftDecoder().decode({imgs[0], imgs[1]}, p), ImageError);
  auto mixed = imgs;
  mixed[2] = cv::Mat(10, 10, CV_8U, cv::Scalar(0));
  EXPECT_THROW(PhaseShiftDecoder().decode(mixed, p), ImageError);
  PhaseShiftDecoder::Params bad;
  bad.min_modulation_sigmas = -1;
  EXPECT_THROW(PhaseShiftDecoder{bad}, ParameterError);
}

namespace {

// 16-bit images of a projector with response gamma: 20 + 150 ((1 + cos) / 2)^gamma.
std::vector<cv::Mat> syntheticGamma(int n, double gamma, double noise, cv::Mat& truth) {
  return synthetic(n, CV_16U, noise, truth, 20, 150, gamma);
}

double modulationSpread(const WrappedPhase& p) {
  cv::Scalar mean, sd;
  cv::meanStdDev(p.modulation, mean, sd, p.mask);
  return sd[0] / mean[0];
}

}  // namespace

// Projector gamma 2.2: uncorrected, 3 steps bend the phase by ~0.3 rad and make the modulation
// ripple; given gamma, the correction removes both. With 4 or 5 steps the decoder measures gamma
// from the second harmonic and corrects for what it measured.
TEST(PhaseShiftDecoder, CorrectsAGivenOrMeasuredProjectorGamma) {
  cv::Mat truth;
  const auto three = syntheticGamma(3, 2.2, 0.0, truth);
  PhaseShiftDecoder::Params linear, given;
  linear.gamma = 1;
  given.gamma = 2.2;
  WrappedPhase p;
  PhaseShiftDecoder(linear).decode(three, p);
  EXPECT_GT(maxPhaseError(p, truth), 0.25);
  EXPECT_GT(modulationSpread(p), 0.1);
  EXPECT_EQ(p.gamma, 1.0f);
  PhaseShiftDecoder(given).decode(three, p);
  EXPECT_LT(maxPhaseError(p, truth), 1e-3);
  EXPECT_LT(modulationSpread(p), 0.002);
  // Three steps cannot measure it: the default (0, measure) decodes them as linear.
  PhaseShiftDecoder().decode(three, p);
  EXPECT_EQ(p.gamma, 1.0f);
  for (int n : {4, 5}) {
    const auto imgs = syntheticGamma(n, 2.2, 0.0, truth);
    PhaseShiftDecoder(linear).decode(imgs, p);
    const double uncorrected = maxPhaseError(p, truth);
    PhaseShiftDecoder().decode(imgs, p);
    // Four steps see the second harmonic at the Nyquist frequency, with the sixth folded onto
    // it: the measurement reads a little low.
    EXPECT_NEAR(p.gamma, 2.2, n == 4 ? 0.05 : 0.01) << n << " steps";
    EXPECT_LT(maxPhaseError(p, truth), 0.2 * uncorrected) << n << " steps";
  }
  // On linear images with noise it measures 1; the noise is still measured right under gamma
  // (the second harmonic is taken out of the residual, or N = 4 would read it as noise).
  for (double gamma : {1.0, 2.2}) {
    const auto noisy = syntheticGamma(4, gamma, 3.0, truth);
    PhaseShiftDecoder().decode(noisy, p);
    EXPECT_NEAR(p.gamma, gamma, 0.06);
    EXPECT_NEAR(p.noise_sigma_gl, 3.0, 0.3) << "gamma " << gamma;
  }
  for (double g : {-1.0, 0.1, 7.0}) {
    PhaseShiftDecoder::Params bad;
    bad.gamma = g;
    EXPECT_THROW(PhaseShiftDecoder{bad}, ParameterError) << g;
  }
}

namespace {

// Issue 11's scene: box and sphere before a plane at 550 mm, the seed rig with 20 mm fringes
// (22 periods across the view), noise sigma 2.
struct DenseScene {
  StereoMoireRig rig;
  Scene scene;
  ImagingParams imaging;
};
DenseScene boxAndSphere(int steps, double fringe_mm = 20) {
  SeedRigParams rp;
  rp.pattern = PatternType::Sinusoid;
  rp.steps = steps;
  rp.fringe_width_mm = fringe_mm;
  DenseScene d;
  d.rig = makeSeedRig(rp);
  d.scene.add("plane", std::make_shared<PlaneShape>(Eigen::Vector4d(0, 0, -1, 550)), 0.8);
  d.scene.add("box", std::make_shared<BoxShape>(Eigen::Vector3d(-60, 0, 480), Eigen::Vector3d(100, 120, 60)), 0.7);
  d.scene.add("sphere", std::make_shared<SphereShape>(Eigen::Vector3d(90, 20, 470), 50), 0.7);
  d.imaging.read_noise_gl = 2;
  return d;
}

// One frame of a dense scene reconstructed and judged: what the tests look at afterwards.
struct DenseRun {
  std::unique_ptr<VirtualRig> vr;
  std::unique_ptr<PhaseStereoReconstructor> rec;
  std::unique_ptr<StereoReconstructor::Workspace> ws;
  DenseReport report;
  const PhaseStereoReconstructor::Workspace& phase() const {
    return dynamic_cast<const PhaseStereoReconstructor::Workspace&>(*ws);
  }
};
DenseRun runDense(const DenseScene& d, PhaseStereoReconstructor::Params p = {}) {
  DenseRun r;
  r.vr = std::make_unique<VirtualRig>(d.rig, d.scene, d.imaging);
  p.min_depth_mm = 350;
  p.max_depth_mm = 900;
  r.rec = std::make_unique<PhaseStereoReconstructor>(d.rig, p);
  r.ws = r.rec->createWorkspace();
  r.rec->compute(r.vr->render(0), *r.ws);
  const GroundTruthEvaluator ev(*r.vr, r.rec->rectification());
  r.report = ev.evaluateDense(r.ws->matches(), r.phase().leftPhase().mask, r.phase().rightPhase().mask);
  return r;
}

}  // namespace

// Issue 11's first target, 4 steps: RMS <= 0.2 mm, wrong orders <= 0.05 % of the points
// (<= 1 % within 3 px of depth edges), >= 97 % of the pixels both cameras see lit and well
// modulated reconstructed.
TEST(PhaseStereo, BoxAndSphereFourSteps) {
  const DenseRun r = runDense(boxAndSphere(4));
  const DenseReport& d = r.report;
  EXPECT_GT(d.points, 200000u);
  EXPECT_LE(d.rms_mm, 0.2);
  EXPECT_LE(d.wrongOrderRatio(), 0.0005) << d.wrong_order << " of " << d.points;
  EXPECT_LE(d.nearEdgeWrongRatio(), 0.01) << d.near_edge_wrong << " of " << d.near_edge_points;
  EXPECT_GE(d.coverage(), 0.97) << d.found << " of " << d.eligible;
}

// Three steps (no residual to measure the noise from: the decoder's default is used).
TEST(PhaseStereo, BoxAndSphereThreeSteps) {
  const DenseRun r = runDense(boxAndSphere(3));
  const DenseReport& d = r.report;
  EXPECT_LE(d.rms_mm, 0.25);
  EXPECT_LE(d.wrongOrderRatio(), 0.0005) << d.wrong_order << " of " << d.points;
  EXPECT_GE(d.coverage(), 0.97) << d.found << " of " << d.eligible;
}

// The depth modes: projector (the long projector baseline) is precise, eq. (4) from the 13 mm
// camera baseline is not; fused, which takes both cameras' phase of the point, beats projector
// (two independent phase measurements: 1/sqrt(2) of the noise, less the common model error).
TEST(PhaseStereo, DepthModes) {
  const DenseScene d = boxAndSphere(4);
  std::map<DepthMode, double> rms;
  for (DepthMode m : {DepthMode::Projector, DepthMode::Stereo, DepthMode::Fused}) {
    PhaseStereoReconstructor::Params p;
    p.depth = m;
    rms[m] = runDense(d, p).report.rms_mm;
  }
  EXPECT_LT(rms[DepthMode::Projector], 0.2);
  EXPECT_GT(rms[DepthMode::Stereo], 3 * rms[DepthMode::Projector]);
  EXPECT_LE(rms[DepthMode::Fused], 0.9 * rms[DepthMode::Projector]);
}

// Issue 11's gamma target on the virtual rig (projector gamma 2.2, its defocus and the camera
// blur damping the harmonics): 4 steps, gamma measured per frame, RMS within 1.5x of the linear
// projector's; 3 steps, gamma given, against the same images decoded as linear, whose rippling
// contrast reads as mixed pixels and whose bent phase costs most of the depth accuracy.
TEST(PhaseStereo, ProjectorGammaIsCorrected) {
  DenseScene d = boxAndSphere(4);
  const double linear_rms = runDense(d).report.rms_mm;
  d.imaging.projector_gamma = 2.2;
  const DenseRun four = runDense(d);
  EXPECT_NEAR(four.phase().stats().gamma_left, 2.2, 0.25);
  EXPECT_LE(four.report.rms_mm, 1.5 * linear_rms) << linear_rms;
  EXPECT_GE(four.report.coverage(), 0.97);

  DenseScene d3 = boxAndSphere(3);
  d3.imaging.projector_gamma = 2.2;
  PhaseStereoReconstructor::Params as_linear, given;
  as_linear.decoder.gamma = 1;
  given.decoder.gamma = 2.2;
  const DenseRun bent = runDense(d3, as_linear), corrected = runDense(d3, given);
  EXPECT_GT(bent.report.rms_mm, 3 * corrected.report.rms_mm);
  EXPECT_LT(bent.report.coverage(), 0.7);
  EXPECT_LE(corrected.report.rms_mm, 0.25);
  EXPECT_LE(corrected.report.wrongOrderRatio(), 0.001);
  EXPECT_GE(corrected.report.coverage(), 0.92);
}

// Isolated objects more than a fringe order apart in depth, nothing behind them: spatial
// unwrapping (OpenCV's HistogramPhaseUnwrapping) joins nothing across the gap and cannot know
// the orders between them; stereo decides each object's order on its own.
TEST(PhaseStereo, IsolatedObjectsGetTheirOrdersWhereSpatialUnwrappingCannot) {
  SeedRigParams rp;
  rp.pattern = PatternType::Sinusoid;
  rp.fringe_width_mm = 20;
  DenseScene d;
  d.rig = makeSeedRig(rp);
  // One fringe order is 1/z step 20 / (550 * 262) = 1.4e-4 per mm: 420 and 640 mm are 5.7 apart.
  d.scene.add("near box", std::make_shared<BoxShape>(Eigen::Vector3d(-70, 0, 420), Eigen::Vector3d(90, 120, 40)), 0.7);
  d.scene.add("far sphere", std::make_shared<SphereShape>(Eigen::Vector3d(120, 0, 640), 70), 0.7);
  d.imaging.read_noise_gl = 2;
  const DenseRun run = runDense(d);
  const DenseReport& r = run.report;
  const VirtualRig& vr = *run.vr;
  const auto& pw = run.phase();
  // No whole-object order shift: a few pixels at the sphere's terminator (grazing light, the
  // fringes compressed below the camera's resolution) at most.
  EXPECT_LE(r.wrongOrderRatio(), 0.001) << r.wrong_order << " of " << r.points;
  EXPECT_GE(r.coverage(), 0.95);

  // Spatial unwrapping of the same left phase: the unwrapped difference between a pixel on each
  // object against the truth (projector columns in periods). Each object is one connected
  // region, so their relative order is whatever the unwrapper's path gives.
  const WrappedPhase& L = pw.leftPhase();
  cv::phase_unwrapping::HistogramPhaseUnwrapping::Params up;
  up.width = L.phase.cols;
  up.height = L.phase.rows;
  auto unwrapper = cv::phase_unwrapping::HistogramPhaseUnwrapping::create(up);
  cv::Mat unwrapped;
  unwrapper->unwrapPhaseMap(L.phase, unwrapped, L.mask);
  const CameraGroundTruth gt = vr.groundTruth(CameraId::Left);
  Eigen::Vector2d a, b;
  d.rig.left().project(Eigen::Vector3d(-70, 0, 400), a);
  d.rig.left().project(Eigen::Vector3d(120, 0, 570), b);
  const cv::Point pa(static_cast<int>(a.x()), static_cast<int>(a.y())), pb(static_cast<int>(b.x()), static_cast<int>(b.y()));
  ASSERT_TRUE(L.mask.at<std::uint8_t>(pa) && L.mask.at<std::uint8_t>(pb));
  const double period = d.rig.projector().pattern().period_px;
  const double truth_periods = (gt.projector_column.at<double>(pb) - gt.projector_column.at<double>(pa)) / period;
  const double spatial_periods = (unwrapped.at<float>(pb) - unwrapped.at<float>(pa)) / (2 * M_PI);
  EXPECT_GT(std::abs(spatial_periods - truth_periods), 0.5)
      << "spatial unwrapping got the orders between the objects right by chance";
  // Stereo: the points at those pixels lie on the objects.
  pcl::PointCloud<pcl::PointXYZ> cloud;
  run.rec->toCloud(*run.ws, cloud);
  for (const cv::Point& q : {pa, pb}) {
    const pcl::PointXYZ& pt = cloud.at(q.x, q.y);
    ASSERT_TRUE(std::isfinite(pt.z));
    EXPECT_NEAR(pt.z * 1e3, gt.depth.at<double>(q), 1.0);
  }
}

// A frame of the wrong number of images is refused with the count the rig asks for.
TEST(PhaseStereo, RefusesAFrameOfTheWrongImageCount) {
  const DenseScene d = boxAndSphere(4);
  VirtualRig vr(d.rig, d.scene, d.imaging);
  StereoFrame f = vr.render(0);
  f.left.pop_back();
  f.right.pop_back();
  const auto rec = StereoReconstructor::create(d.rig);
  auto ws = rec->createWorkspace();
  try {
    rec->compute(f, *ws);
    ADD_FAILURE() << "a 3-image frame was accepted for a 4-step rig";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("needs 4 images"), std::string::npos) << e.what();
  }
}
