// Temporal multi-frequency phase unwrapping beside the dense mode's stereo decision (issue 11):
// the unwrapper on synthetic phases, depth from the projector column on raw (distorted) pixels,
// and on the virtual rig's isolated-objects scene of test_phase_stereo.cpp (a box at 420 mm, a
// sphere at 640 mm, 20 mm fringes, noise sigma 2) against the ground truth; then where it fails.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/fringe/phase_shift_decoder.h"
#include "moire_pcl/fringe/temporal_phase_unwrapper.h"
#include "moire_pcl/geometry/projector_column_triangulator.h"
#include "moire_pcl/reconstruction/phase_stereo_reconstructor.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

using namespace moire_pcl;

namespace {

// N images of A + B cos(2 pi (u - offset) / P - 2 pi k / N) for a column map u, with noise.
std::vector<cv::Mat> fringeImages(const cv::Mat& u, double period, double offset, int n, double noise,
                                  std::uint64_t seed, double A = 110, double B = 70) {
  cv::RNG rng(seed);
  std::vector<cv::Mat> out(n);
  for (int k = 0; k < n; ++k) {
    out[k].create(u.size(), CV_16U);
    for (int y = 0; y < u.rows; ++y)
      for (int x = 0; x < u.cols; ++x) {
        const double phi = 2 * M_PI * (u.at<double>(y, x) - offset) / period;
        const double I = A + B * std::cos(phi - 2 * M_PI * k / n) + (noise > 0 ? rng.gaussian(noise) : 0.0);
        out[k].at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(std::clamp(std::round(I * 257), 0.0, 65535.0));
      }
  }
  return out;
}

// A column ramp over the whole projector (columns 0 to 1023 of 1024) along x, a little slope
// along y.
cv::Mat columnRamp() {
  cv::Mat u(16, 512, CV_64F);
  for (int y = 0; y < u.rows; ++y)
    for (int x = 0; x < u.cols; ++x) u.at<double>(y, x) = x * (1023.0 / 511) * (1 - 0.001 * y);
  return u;
}

std::vector<WrappedPhase> decodeLevels(const cv::Mat& u, const std::vector<double>& periods, double offset,
                                       double noise) {
  std::vector<WrappedPhase> levels(periods.size());
  for (size_t i = 0; i < periods.size(); ++i)
    PhaseShiftDecoder().decode(fringeImages(u, periods[i], offset, 4, noise, 11 + i), levels[i]);
  return levels;
}

TemporalPhaseUnwrapper::Params unwrapParams(const std::vector<double>& periods, double offset, int width = 1024) {
  TemporalPhaseUnwrapper::Params p;
  p.periods_px = periods;
  p.offset_px = offset;
  p.projector_width = width;
  return p;
}

}  // namespace

// Bad periods, ordering, sizes and inputs are refused with typed exceptions.
TEST(TemporalPhaseUnwrapper, RefusesBadParametersAndMismatchedInputs) {
  using P = TemporalPhaseUnwrapper::Params;
  const auto bad = [](P p) { EXPECT_THROW(TemporalPhaseUnwrapper{p}, ParameterError); };
  bad(unwrapParams({}, 0));                       // no level
  bad(unwrapParams({25, 160, 160, 1100}, 0));     // not strictly increasing
  bad(unwrapParams({160, 25, 1100}, 0));          // coarse first
  bad(unwrapParams({25, 160, 900}, 0));           // the coarsest does not cover 1024 columns
  bad(unwrapParams({0.5, 160, 1100}, 0));         // below one projector pixel
  bad(unwrapParams({25, NAN, 1100}, 0));
  bad(unwrapParams({25, 1100}, INFINITY));
  bad(unwrapParams({25, 1100}, 0, 0));            // no projector width
  P gate = unwrapParams({25, 1100}, 0);
  gate.max_residual_sigmas = 0;
  bad(gate);
  EXPECT_NO_THROW(TemporalPhaseUnwrapper{unwrapParams({1100}, 0)});  // one absolute level is valid

  const cv::Mat u = columnRamp();
  std::vector<WrappedPhase> levels = decodeLevels(u, {25, 160, 1100}, 3.0, 0);
  const TemporalPhaseUnwrapper un(unwrapParams({25, 160, 1100}, 3.0));
  AbsolutePhase out;
  EXPECT_THROW(un.unwrap({levels[0], levels[1]}, out), ImageError);  // 2 phases for 3 periods
  std::vector<WrappedPhase> odd = levels;
  odd[1].phase = odd[1].phase(cv::Rect(0, 0, 100, 10)).clone();
  EXPECT_THROW(un.unwrap(odd, out), ImageError);
  odd = levels;
  odd[2] = WrappedPhase();
  EXPECT_THROW(un.unwrap(odd, out), ImageError);
  odd = levels;  // a phase map that did not come from the decoder (no noise model)
  odd[0] = WrappedPhase();
  odd[0].phase = levels[0].phase, odd[0].modulation = levels[0].modulation, odd[0].mask = levels[0].mask;
  EXPECT_THROW(un.unwrap(odd, out), ImageError);
}

// Three levels over the whole projector width: every pixel's column within the phase noise of
// the truth (no order error anywhere, the wrap of the coarsest level off the image at both
// ends), and the buffers reused for the next frame.
TEST(TemporalPhaseUnwrapper, RecoversTheAbsoluteColumnAcrossTheProjector) {
  const cv::Mat u = columnRamp();
  const std::vector<double> periods{25.46, 167.0, 1100.0};
  const double offset = 7.6;
  const std::vector<WrappedPhase> levels = decodeLevels(u, periods, offset, 1.0);
  const TemporalPhaseUnwrapper un(unwrapParams(periods, offset));
  AbsolutePhase out;
  un.unwrap(levels, out);
  ASSERT_EQ(out.column.type(), CV_32F);
  // The 4-sigma gate drops a true order with probability 6e-5 per level: of 8192 pixels and two
  // tested levels, about one.
  EXPECT_GE(out.valid, u.total() - 8);
  EXPECT_EQ(out.not_decoded + out.ambiguous + out.outside, 0u);
  double max_err = 0;
  for (int y = 0; y < u.rows; ++y)
    for (int x = 0; x < u.cols; ++x)
      if (out.mask.at<std::uint8_t>(y, x))
        max_err = std::max(max_err, std::abs(out.column.at<float>(y, x) - u.at<double>(y, x)));
  // Phase sigma 1 / (70 sqrt(2)) rad: 0.041 px of a 25.5 px period; 0.25 px is 6 sigma, an order
  // error would be 25 px.
  EXPECT_LT(max_err, 0.25);
  const uchar* data = out.column.data;
  un.unwrap(levels, out);
  EXPECT_EQ(out.column.data, data) << "the output buffer was reallocated";
  // One absolute level alone: the same column, 43 times noisier (sigma 1.8 px), so pixels within
  // a few px of the image's ends fall outside it and are left out.
  AbsolutePhase coarse;
  TemporalPhaseUnwrapper(unwrapParams({1100.0}, offset)).unwrap({levels[2]}, coarse);
  EXPECT_EQ(coarse.valid + coarse.outside, u.total());
  EXPECT_LE(coarse.outside, u.total() / 100);
  EXPECT_NEAR(coarse.column.at<float>(8, 256), u.at<double>(8, 256), 9.0);
}

// The reliability test: a level whose phase moved (a strip shifted by a quarter period, as
// motion between the pattern sets would) is unexplained there and left out; a ratio too large
// for the noise is ambiguous and left out; the decoder's mask is respected. With the test off,
// the same pixels get orders, and wrong ones.
TEST(TemporalPhaseUnwrapper, LeavesOutUnexplainedAndAmbiguousOrders) {
  const cv::Mat u = columnRamp();
  const std::vector<double> periods{25.46, 167.0, 1100.0};
  // Noise-free (the decoder's noise floor, 0.3 gl, far above the 16-bit quantisation): no true
  // order falls outside the gate, so the counts are exact.
  std::vector<WrappedPhase> levels = decodeLevels(u, periods, 0.0, 0.0);
  const cv::Rect strip(100, 0, 50, u.rows);
  cv::Mat moved = levels[1].phase(strip);
  moved += static_cast<float>(M_PI / 2);  // 0.25 of the middle period: 42 px, 1.6 fine periods
  levels[0].mask(cv::Rect(300, 0, 10, u.rows)).setTo(0);
  for (int y = 0; y < u.rows; ++y)
    for (int x = strip.x; x < strip.br().x; ++x)
      levels[1].phase.at<float>(y, x) = static_cast<float>(std::remainder(levels[1].phase.at<float>(y, x), 2 * M_PI));
  AbsolutePhase out;
  TemporalPhaseUnwrapper(unwrapParams(periods, 0.0)).unwrap(levels, out);
  EXPECT_EQ(out.not_decoded, 10u * u.rows);
  EXPECT_EQ(out.unexplained, static_cast<size_t>(strip.area()));
  EXPECT_EQ(cv::countNonZero(out.mask(strip)), 0);
  EXPECT_TRUE(std::isnan(out.column.at<float>(5, 120)));
  EXPECT_EQ(out.valid, u.total() - 10u * u.rows - strip.area());

  auto off = unwrapParams(periods, 0.0);
  off.reliability_test = false;
  TemporalPhaseUnwrapper(off).unwrap(levels, out);
  EXPECT_EQ(cv::countNonZero(out.mask(strip)), strip.area());
  EXPECT_GT(std::abs(out.column.at<float>(5, 120) - u.at<double>(5, 120)), 12.0);  // an order off

  // Fine 25 px straight from 1100 px (ratio 43) at noise 6 on B = 70: sigma_r = 2.6 rad, the
  // gate wider than an order: every pixel ambiguous.
  const std::vector<double> two{25.46, 1100.0};
  const std::vector<WrappedPhase> noisy = decodeLevels(u, two, 0.0, 6.0);
  TemporalPhaseUnwrapper(unwrapParams(two, 0.0)).unwrap(noisy, out);
  EXPECT_EQ(out.valid, 0u);
  EXPECT_EQ(out.not_decoded, 0u);
  EXPECT_EQ(out.ambiguous, u.total());
}

// Depth from the column on the raw left pixels of a rig with strong lens distortion, against
// the virtual rig's ray-cast truth of a slanted plane; the same columns triangulated without
// the distortion are far off (the test sees it).
TEST(ProjectorColumnTriangulator, DepthOnRawDistortedPixels) {
  SeedRigParams rp;
  rp.pattern = PatternType::Sinusoid;
  rp.image_width = 160, rp.image_height = 120, rp.focal_px = 200;
  rp.distortion = {-0.25, 0.08, 0.001, -0.002, 0};
  const StereoMoireRig rig = makeSeedRig(rp);
  Scene scene;
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.1, -1).normalized();
  scene.add("plane", std::make_shared<PlaneShape>(Eigen::Vector4d(n.x(), n.y(), n.z(), -n.dot(Eigen::Vector3d(0, 0, 520)))), 0.8);
  const VirtualRig vr(rig, scene);
  const CameraGroundTruth gt = vr.groundTruth(CameraId::Left);
  const ProjectorColumnTriangulator tri(rig);
  cv::Mat depth;
  tri.depth(gt.projector_column, depth);
  ASSERT_EQ(depth.type(), CV_32F);
  double max_err = 0;
  int n_px = 0;
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      if (!std::isfinite(gt.projector_column.at<double>(y, x))) continue;
      ASSERT_TRUE(std::isfinite(depth.at<float>(y, x))) << x << "," << y;
      max_err = std::max(max_err, std::abs(depth.at<float>(y, x) - gt.depth.at<double>(y, x)));
      const Eigen::Vector3d X = depth.at<float>(y, x) * tri.ray(x, y);
      EXPECT_LT(scene.distance(X), 1e-3);
      ++n_px;
    }
  EXPECT_GT(n_px, 18000);
  EXPECT_LT(max_err, 1e-3);  // float output: 520 mm to 3e-5 mm
  StereoMoireRig pinhole = rig;
  pinhole.setCameras(rig.left().undistorted(), rig.right().undistorted(), rig.R(), rig.T());
  ProjectorColumnTriangulator(pinhole).depth(gt.projector_column, depth);
  EXPECT_GT(std::abs(depth.at<float>(5, 5) - gt.depth.at<double>(5, 5)), 5.0);
  // Refused: a wrong size, a wrong type, a rig whose projector is light planes only.
  EXPECT_THROW(tri.depth(cv::Mat(10, 10, CV_32F), depth), ImageError);
  EXPECT_THROW(tri.depth(cv::Mat(120, 160, CV_8U), depth), ImageError);
  StereoMoireRig planes = makeSeedRig();
  planes.setLightPlanes(planes.lightPlanes());
  EXPECT_THROW(ProjectorColumnTriangulator{planes}, RigError);
}

namespace {

// The isolated-objects scene of test_phase_stereo.cpp: a box at 420 mm and a sphere at 640 mm,
// nothing behind them, 5.7 fringe orders apart; `dz` moves both (motion between pattern sets).
Scene isolatedObjects(double dz = 0) {
  Scene s;
  s.add("near box", std::make_shared<BoxShape>(Eigen::Vector3d(-70, 0, 420 + dz), Eigen::Vector3d(90, 120, 40)), 0.7);
  s.add("far sphere", std::make_shared<SphereShape>(Eigen::Vector3d(120, 0, 640 + dz), 70), 0.7);
  return s;
}

StereoMoireRig isolatedRig() {
  SeedRigParams rp;
  rp.pattern = PatternType::Sinusoid;
  rp.fringe_width_mm = 20;
  return makeSeedRig(rp);
}

ImagingParams imaging() {
  ImagingParams ip;
  ip.read_noise_gl = 2;
  // 2 x 2 rays per pixel, not the default 4 x 4: this file renders ten pattern sets. With 4 x 4
  // the rates and RMS below moved by under 1 %, counts under 100 by a few (6.4 s for the file
  // instead of 3 s).
  ip.supersampling = 2;
  return ip;
}

// The same rig showing the sinusoid at another period (same offset, same steps).
StereoMoireRig withPeriod(const StereoMoireRig& rig, double period) {
  StereoMoireRig out = rig;
  ProjectorModel pm = rig.projector();
  FringePattern f = pm.pattern();
  f.period_px = period;
  pm.setPattern(f);
  out.setProjector(pm);
  return out;
}

// The left camera's N images at `period`, decoded; noise seeds apart from every other set's.
WrappedPhase leftPhase(const StereoMoireRig& rig, const Scene& scene, double period, std::uint64_t seed) {
  const VirtualRig vr(withPeriod(rig, period), scene, imaging());
  std::vector<cv::Mat> imgs;
  for (int k = 0; k < rig.projector().pattern().steps; ++k) imgs.push_back(vr.renderImage(CameraId::Left, k, seed + 7919 * k));
  WrappedPhase w;
  PhaseShiftDecoder().decode(imgs, w);
  return w;
}

// A column map judged against the truth: a wrong order is more than half a fine period off the
// surface point the pixel sees (as GroundTruthEvaluator::evaluateDense judges the stereo
// points); eligible pixels are lit at the pixel centre and decoded at every level.
struct ColumnReport {
  size_t points = 0, wrong = 0, eligible = 0, found = 0;
  // Box and sphere (by the surface the pixel centre sees): eligible pixels, points, wrong ones.
  size_t object_eligible[2] = {0, 0}, object_points[2] = {0, 0}, object_wrong[2] = {0, 0};
  double rms_mm = 0;        // point to the true surface, over the points of a right order
  double depth_rms_mm = 0;  // z against the truth depth at the pixel centre, same points
  double wrongRatio() const { return points ? double(wrong) / points : 0; }
  double coverage() const { return eligible ? double(found) / eligible : 0; }
};
ColumnReport judge(const AbsolutePhase& abs, const std::vector<WrappedPhase>& levels, const CameraGroundTruth& gt,
                   const VirtualRig& vr, double fine_period, cv::Mat* wrong_map = nullptr) {
  ColumnReport r;
  const ProjectorColumnTriangulator tri(vr.rig());
  cv::Mat depth;
  tri.depth(abs.column, depth);
  if (wrong_map) *wrong_map = cv::Mat::zeros(abs.column.size(), CV_8U);
  double s2 = 0, d2 = 0;
  for (int y = 0; y < abs.column.rows; ++y)
    for (int x = 0; x < abs.column.cols; ++x) {
      bool decoded = gt.lit.at<std::uint8_t>(y, x) != 0;
      for (const WrappedPhase& w : levels) decoded = decoded && w.mask.at<std::uint8_t>(y, x);
      r.eligible += decoded;
      const int obj = vr.scene().objectOfSurface(gt.surface.at<int>(y, x));
      if (obj >= 0 && obj < 2) r.object_eligible[obj] += decoded;
      const float u = abs.column.at<float>(y, x);
      if (!std::isfinite(u)) continue;
      ++r.points;
      if (obj >= 0 && obj < 2) ++r.object_points[obj];
      const float z = depth.at<float>(y, x);
      double truth = gt.projector_column.at<double>(y, x);
      const Eigen::Vector3d X = double(z) * tri.ray(x, y);
      if (!std::isfinite(truth) && std::isfinite(z)) {  // the pixel centre misses: nearest surface
        Eigen::Vector3d Q;
        vr.scene().distance(X, nullptr, &Q);
        Eigen::Vector2d uq;
        if (vr.rig().projector().project(Q, uq)) truth = uq.x();
      }
      if (!std::isfinite(truth) || !std::isfinite(z) || std::abs(u - truth) > 0.5 * fine_period) {
        ++r.wrong;
        if (obj >= 0 && obj < 2) ++r.object_wrong[obj];
        if (wrong_map) wrong_map->at<std::uint8_t>(y, x) = 255;
        continue;
      }
      r.found += decoded;
      s2 += std::pow(vr.scene().distance(X), 2);
      if (std::isfinite(gt.depth.at<double>(y, x))) d2 += std::pow(z - gt.depth.at<double>(y, x), 2);
    }
  const size_t right = r.points - r.wrong;
  r.rms_mm = right ? std::sqrt(s2 / right) : 0;
  r.depth_rms_mm = right ? std::sqrt(d2 / right) : 0;
  return r;
}

void print(const char* what, const ColumnReport& r, const AbsolutePhase& a) {
  std::printf("%s: %zu points, %zu wrong (%.4f %%), coverage %zu of %zu (%.2f %%), RMS %.4f mm (depth %.4f); "
              "left out: %zu not decoded, %zu unexplained, %zu ambiguous, %zu outside; box %zu of %zu wrong "
              "(%zu eligible), sphere %zu of %zu (%zu)\n",
              what, r.points, r.wrong, 100 * r.wrongRatio(), r.found, r.eligible, 100 * r.coverage(), r.rms_mm,
              r.depth_rms_mm, a.not_decoded, a.unexplained, a.ambiguous, a.outside, r.object_wrong[0],
              r.object_points[0], r.object_eligible[0], r.object_wrong[1], r.object_points[1], r.object_eligible[1]);
}

}  // namespace

// Three levels (25.5, 167, 1100 projector px: ratios 6.6; 8 images beyond the stereo mode's 4)
// on the isolated objects: the absolute column right on >= 99 % of the pixels lit and decoded
// at every level, no object shifted by an order, and depth as precise as the stereo mode's on
// the same fine images (the precision is the fine phase's and the projector baseline's in both;
// the stereo mode's fused depth adds the right camera's phase).
TEST(TemporalUnwrapping, IsolatedObjectsBesideStereo) {
  const StereoMoireRig rig = isolatedRig();
  const Scene scene = isolatedObjects();
  const double P0 = rig.projector().pattern().period_px;
  const std::vector<double> periods{P0, 167.0, 1100.0};
  // The fine set is the stereo mode's frame (left and right); the coarse sets left only.
  const VirtualRig vr(rig, scene, imaging());
  const StereoFrame frame = vr.render(0);
  std::vector<WrappedPhase> levels(3);
  PhaseShiftDecoder().decode(frame.left, levels[0]);
  levels[1] = leftPhase(rig, scene, periods[1], 101);
  levels[2] = leftPhase(rig, scene, periods[2], 202);
  const TemporalPhaseUnwrapper un(unwrapParams(periods, rig.projector().pattern().offset_px, rig.projector().width()));
  AbsolutePhase abs;
  un.unwrap(levels, abs);
  const CameraGroundTruth gt = vr.groundTruth(CameraId::Left);
  cv::Mat wrong;
  const ColumnReport t = judge(abs, levels, gt, vr, P0, &wrong);
  // Measured: 0 of 64 074 points wrong, 99.90 % coverage (67 right orders left out as
  // unexplained, 61 of them within 3 px of a depth or shadow edge: the decoders' sigma is
  // optimistic there).
  print("temporal, 3 levels", t, abs);
  EXPECT_GE(t.coverage(), 0.99) << t.found << " of " << t.eligible;
  EXPECT_LE(t.wrongRatio(), 0.001) << t.wrong << " of " << t.points;
  // Plain rounding (no reliability test) loses nothing at these ratios: no wrong order either.
  auto plain_params = unwrapParams(periods, rig.projector().pattern().offset_px, rig.projector().width());
  plain_params.reliability_test = false;
  AbsolutePhase plain;
  TemporalPhaseUnwrapper(plain_params).unwrap(levels, plain);
  const ColumnReport tp = judge(plain, levels, gt, vr, P0);
  print("temporal, 3 levels, no test", tp, plain);
  EXPECT_LE(tp.wrongRatio(), 0.001) << tp.wrong << " of " << tp.points;
  // No whole-object order shift: at most 0.1 % of either object's points wrong (measured: none).
  for (int obj = 0; obj < 2; ++obj) {
    EXPECT_GT(t.object_points[obj], 10000u) << "object " << obj;
    EXPECT_LE(t.object_wrong[obj], t.object_points[obj] / 1000) << "object " << obj;
  }

  // The stereo mode on the same fine images, fused (its default) and projector depth (the left
  // phase on its column's plane, what temporal unwrapping computes with the order known).
  std::map<DepthMode, DenseReport> stereo;
  for (DepthMode m : {DepthMode::Fused, DepthMode::Projector}) {
    PhaseStereoReconstructor::Params sp;
    sp.min_depth_mm = 350;
    sp.max_depth_mm = 900;
    sp.depth = m;
    const PhaseStereoReconstructor rec(rig, sp);
    auto ws = rec.createWorkspace();
    rec.compute(frame, *ws);
    const auto& pw = dynamic_cast<const PhaseStereoReconstructor::Workspace&>(*ws);
    const DenseReport s = GroundTruthEvaluator(vr, rec.rectification())
                              .evaluateDense(ws->matches(), pw.leftPhase().mask, pw.rightPhase().mask);
    std::printf("stereo (%s): %zu points, %zu wrong (%.4f %%), coverage %zu of %zu (%.2f %%), RMS %.4f mm\n",
                m == DepthMode::Fused ? "fused" : "projector", s.points, s.wrong_order, 100 * s.wrongOrderRatio(),
                s.found, s.eligible, 100 * s.coverage(), s.rms_mm);
    ASSERT_GT(s.points, 50000u);
    stereo[m] = s;
    if (m != DepthMode::Projector) continue;
    // Pixel by pixel where both have a point (the rig is row-aligned: the rectified grid is the
    // raw one): the same left phase on the same plane, so the same depth once the order agrees.
    ASSERT_TRUE(rig.isRowAligned());
    const ProjectorColumnTriangulator tri(rig);
    cv::Mat depth;
    tri.depth(abs.column, depth);
    size_t common = 0, same_order = 0;
    double max_dz = 0, st2 = 0, ss2 = 0;
    for (const EdgeMatch& e : ws->matches()) {
      const long gi = detail::gridIndex(e, depth.size());
      if (gi < 0) continue;
      const int x = static_cast<int>(gi % depth.cols), y = e.row;
      const float z = depth.at<float>(y, x);
      if (!std::isfinite(z) || wrong.at<std::uint8_t>(y, x)) continue;
      ++common;
      const double dz = std::abs(z - e.point_mm.z());
      if (dz > 1.0) continue;  // stereo's order differs here (one order is ~20 mm)
      ++same_order;
      max_dz = std::max(max_dz, dz);
      st2 += std::pow(vr.scene().distance(double(z) * tri.ray(x, y)), 2);
      ss2 += std::pow(vr.scene().distance(e.point_mm.cast<double>()), 2);
    }
    std::printf("common pixels: %zu, same order %zu, max |dz| %.2e mm, RMS temporal %.4f, stereo projector %.4f\n",
                common, same_order, max_dz, std::sqrt(st2 / same_order), std::sqrt(ss2 / same_order));
    EXPECT_GE(same_order, common - s.wrong_order);
    EXPECT_LT(max_dz, 1e-3);
  }
  // Measured: temporal 0.135 mm, stereo fused 0.094, projector 0.125 (0.1248 both on the pixels
  // both have: the temporal excess is on the 2 482 points only temporal has, 0.283 mm there).
  // Bounds: twice the fused RMS, and the projector-mode RMS within 20 %.
  const double fused = stereo[DepthMode::Fused].rms_mm, projector = stereo[DepthMode::Projector].rms_mm;
  EXPECT_LE(t.rms_mm, 2.0 * fused) << "temporal " << t.rms_mm << " mm, stereo fused " << fused << " mm";
  EXPECT_NEAR(t.rms_mm, projector, 0.2 * projector) << "stereo projector " << projector << " mm";
}

// Where it fails (a): too few levels for the noise. Two levels only, the fine 25.5 px straight
// from the 1100 px one (ratio 43, 4 extra images): the order comes from the coarse phase scaled
// 43 times, sigma_r ~ 1 rad at sigma 2. Without the reliability test a measurable share of the
// orders is wrong; with it those pixels are left out (the gate then also drops many right ones:
// coverage is the price).
TEST(TemporalUnwrapping, FailsWithTooLargeAFrequencyRatioAndTheReliabilityTestLeavesItOut) {
  const StereoMoireRig rig = isolatedRig();
  const Scene scene = isolatedObjects();
  const double P0 = rig.projector().pattern().period_px;
  const std::vector<double> periods{P0, 1100.0};
  const std::vector<WrappedPhase> levels{leftPhase(rig, scene, P0, 1), leftPhase(rig, scene, 1100.0, 202)};
  const VirtualRig vr(rig, scene, imaging());
  const CameraGroundTruth gt = vr.groundTruth(CameraId::Left);
  auto params = unwrapParams(periods, rig.projector().pattern().offset_px, rig.projector().width());
  params.reliability_test = false;
  AbsolutePhase plain, tested;
  TemporalPhaseUnwrapper(params).unwrap(levels, plain);
  params.reliability_test = true;
  TemporalPhaseUnwrapper(params).unwrap(levels, tested);
  cv::Mat wrong_plain;
  const ColumnReport a = judge(plain, levels, gt, vr, P0, &wrong_plain);
  const ColumnReport b = judge(tested, levels, gt, vr, P0);
  print("temporal, 2 levels (ratio 43), no test", a, plain);
  print("temporal, 2 levels (ratio 43), tested", b, tested);
  size_t caught = 0;
  for (int y = 0; y < wrong_plain.rows; ++y)
    for (int x = 0; x < wrong_plain.cols; ++x)
      caught += wrong_plain.at<std::uint8_t>(y, x) && !tested.mask.at<std::uint8_t>(y, x);
  std::printf("wrong without the test and left out with it: %zu of %zu\n", caught, a.wrong);
  // Measured: 2.0 % wrong without the test (5.8 % on the sphere, farther and dimmer), 0.012 %
  // with it (the 4-sigma tail is 0.006 % per level: the phase sigma is a little optimistic),
  // 99.5 % of the wrong ones left out, coverage 98.0 -> 81.5 %.
  EXPECT_GE(a.wrongRatio(), 0.01) << a.wrong << " of " << a.points;
  EXPECT_LE(b.wrongRatio(), 0.0005) << b.wrong << " of " << b.points;
  EXPECT_GE(caught, a.wrong - a.wrong / 100);
  EXPECT_EQ(tested.ambiguous + tested.unexplained + tested.valid, plain.valid);
  EXPECT_GE(b.coverage(), 0.7);
  EXPECT_LT(b.coverage(), a.coverage());
}

// Where it fails (b): motion between the pattern sets. The coarse sets were taken with the
// objects `dz` nearer than the fine set: the order follows the old position. Stereo takes its
// order from one set and does not see this.
TEST(TemporalUnwrapping, FailsWhenTheSceneMovesBetweenPatternSets) {
  const StereoMoireRig rig = isolatedRig();
  const Scene scene = isolatedObjects();
  const double P0 = rig.projector().pattern().period_px;
  const std::vector<double> periods{P0, 167.0, 1100.0};
  const VirtualRig vr(rig, scene, imaging());
  const CameraGroundTruth gt = vr.groundTruth(CameraId::Left);
  const WrappedPhase fine = leftPhase(rig, scene, P0, 1);
  const auto params = unwrapParams(periods, rig.projector().pattern().offset_px, rig.projector().width());
  // One fine order on the box's front face (z = 400 mm) is a step of 25.45 / (700 * 262) in 1/z:
  // 10.8 mm nearer moves its column by half an order, 21.0 mm by a whole one.
  ColumnReport half, whole;
  for (double dz : {-10.8, -21.0}) {
    const Scene moved = isolatedObjects(dz);
    const std::vector<WrappedPhase> levels{fine, leftPhase(rig, moved, 167.0, 101), leftPhase(rig, moved, 1100.0, 202)};
    AbsolutePhase abs;
    TemporalPhaseUnwrapper(params).unwrap(levels, abs);
    char what[64];
    std::snprintf(what, sizeof what, "temporal, moved %.1f mm between sets", dz);
    (dz > -15 ? half : whole) = judge(abs, levels, gt, vr, P0);
    print(what, dz > -15 ? half : whole, abs);
  }
  // Half an order: no order explains the box; it is left out (the test sees the motion).
  EXPECT_GT(half.object_eligible[0], 40000u);
  EXPECT_LE(half.object_points[0], half.object_eligible[0] / 100);
  // A whole order: every level agrees with an order one off, the box is kept and all of it is
  // where it was when the coarse sets were shown (21 mm off); the test cannot see this.
  EXPECT_GE(whole.object_points[0], whole.object_eligible[0] / 2);
  EXPECT_GE(whole.object_wrong[0], whole.object_points[0] - whole.object_points[0] / 10);
}
