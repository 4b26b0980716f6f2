#pragma once
// Helpers of the calibration tests: comparing a calibrated rig with the true one, and scanning a
// rendered scene with the calibrated rig against the truth of the rig that rendered it.
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"
#include "moire_pcl/simulation/calibration_targets.h"
#include "test_util.h"

#include <cmath>
#include <vector>

namespace moire_pcl::test {

/// For each light plane of `calibrated`, the index of the same light plane of `truth` (same edge
/// type, within 10 mm on the left optical axis' 500 mm plane), or -1. A calibrated projector
/// numbers its stripes from its own first column (the principal point is a convention), so the
/// indices differ by a constant; geometry decides.
inline std::vector<int> planeIndexMap(const StereoMoireRig& calibrated, const StereoMoireRig& truth) {
  auto xAt = [](const Eigen::Vector4d& p) { return -(p[2] * 500.0 + p[3]) / p[0]; };
  const auto& cp = calibrated.lightPlanes();
  const auto& tp = truth.lightPlanes();
  std::vector<int> map(cp.size(), -1);
  for (size_t i = 0; i < cp.size(); ++i) {
    double best = 10.0;
    for (const LightPlane& t : tp)
      if (t.edge == cp[i].edge && std::abs(xAt(t.coefficients) - xAt(cp[i].coefficients)) < best) {
        best = std::abs(xAt(t.coefficients) - xAt(cp[i].coefficients));
        map[i] = t.index;
      }
  }
  return map;
}

/// Largest distance, mm, from points of the true plane seen by `cam` at depths 400..650 mm to
/// the calibrated plane; NaN when the true plane is not in view there.
inline double planeError(const Eigen::Vector4d& truth, const Eigen::Vector4d& cal, const CameraModel& cam) {
  double worst = std::nan("");
  for (double z : {400.0, 500.0, 650.0})
    for (double v : {0.0, 0.5, 1.0}) {
      const double y = (v * (cam.height() - 1) - cam.cy()) / cam.fy() * z;
      const double x = -(truth[1] * y + truth[2] * z + truth[3]) / truth[0];
      const double u = cam.fx() * x / z + cam.cx();
      if (u < 0 || u > cam.width() - 1) continue;
      const double d = std::abs(cal.head<3>().dot(Eigen::Vector3d(x, y, z)) + cal[3]) / cal.head<3>().norm();
      worst = std::isnan(worst) ? d : std::max(worst, d);
    }
  return worst;
}

struct ScanFigures {
  AccuracyReport report;
  StereoMoireReconstructor::Stats stats;
};

/// Reconstructs the rendered scene `s` (rendered with the TRUE rig) with `rig` (e.g. the
/// calibrated one) and evaluates against the truth of the rig that rendered it.
inline ScanFigures scanWith(const StereoMoireRig& rig, const RenderedScene& s) {
  StereoMoireReconstructor rec(rig);
  StereoMoireReconstructor::Workspace ws;
  rec.match(s.frame.left[0], s.frame.right[0], ws);
  std::vector<EdgeMatch> m = ws.matches();
  const std::vector<int> map = planeIndexMap(rig, s.setup.rig);
  for (EdgeMatch& e : m) e.plane = e.plane >= 0 && e.plane < static_cast<int>(map.size()) ? map[e.plane] : -1;
  GroundTruthEvaluator ev(*s.rig, rec.rectification());
  return {ev.evaluate(m), ws.stats()};
}

inline void printScan(const char* what, const ScanFigures& f) {
  std::printf("%s: %zu points, RMS %.4f mm, median %.4f mm, p99 %.4f mm, max %.3f mm, wrong order %zu (%.3f %%), "
              "coverage %.2f %% (%zu of %zu)\n",
              what, f.report.points, f.report.rms_mm, f.report.median_mm, f.report.p99_mm, f.report.max_mm,
              f.report.wrong_order, 100.0 * f.report.wrongOrderRatio(), 100.0 * f.report.coverage(),
              f.report.truth_found, f.report.truth_edges);
}

/// The virtual rig's calibration imaging: noise sigma 1.5 grey levels, supersampling 4.
inline ImagingParams calibrationImaging(std::uint64_t seed) {
  ImagingParams im;
  im.read_noise_gl = 1.5;
  im.seed = seed;
  return im;
}

}  // namespace moire_pcl::test
