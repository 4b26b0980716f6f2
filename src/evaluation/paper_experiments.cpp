#include "moire_pcl/evaluation/paper_experiments.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/measurement/plane_measurement.h"
#include "moire_pcl/measurement/shape_measurement.h"
#include "moire_pcl/reconstruction/moire_profilometry.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <pcl/point_types.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <sstream>

namespace moire_pcl {

std::string toString(ExperimentMethod m) {
  switch (m) {
    case ExperimentMethod::PlainMoire: return "moire";
    case ExperimentMethod::Fused: return "fused";
    case ExperimentMethod::Stereo: return "stereo";
    case ExperimentMethod::Dense: return "dense";
  }
  return "?";
}

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// The seed's numbers (Tables I-III).
constexpr double kSeedTable1[3][3] = {{50, 54, 55}, {140, 38, 144}, {95, 25, 93}};  // real, moire, proposed
const std::vector<double> kFringeWidths = {40, 70, 100, 130};
const std::vector<double> kBaselines = {7, 10, 13, 25};
const std::vector<double> kSeedWidthObj1 = {81, 71, 69, 66};
const std::vector<double> kSeedWidthObj2 = {95, 98, 87, 77};
const std::vector<double> kSeedDiameter2 = {70, 72, 59, 64};
const std::vector<double> kSeedThickness3 = {49, 54, 52, 55};
const std::vector<double> kSeedDistance3 = {143, 141, 139, 130};
const std::vector<double> kSeedDiameter3 = {73, 74, 72, 77};
const std::vector<double> kSeedRadius3 = {102, 97, 97, 109};

std::string fmt(double v, int decimals = 2) {
  if (!std::isfinite(v)) return "not found";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

/// One rendered frame of a scene.
// One row of Tables II and III: what is measured, on which scene, how, its true value and the
// seed's readings per setting.
struct RowSpec {
  const char* quantity;
  const char* scene;
  const char* how;
  double real;
  std::vector<double> seed;
};

struct Frame {
  SimulatedSetup setup;
  std::unique_ptr<VirtualRig> vr;
  StereoFrame frame;
};

class Runner {
 public:
  explicit Runner(const ExperimentParams& p) : p_(p) {}

  void say(const std::string& line) const {
    if (p_.progress) p_.progress(line);
  }

  PaperSceneParams sceneParams(double fringe_mm = 70, double baseline_mm = 13, double phase = 0.3,
                               PatternType pattern = PatternType::Stripes) const {
    PaperSceneParams sp;
    sp.rig.pattern = pattern;
    sp.rig.steps = 4;
    sp.rig.fringe_width_mm = fringe_mm;
    sp.rig.baseline_mm = baseline_mm;
    sp.rig.pattern_phase = phase;
    sp.imaging.read_noise_gl = p_.noise_gl;
    return sp;
  }

  /// Renders a built-in scene; "paper-env2-94" is environment 2 with a 94 mm wide box (the width
  /// Table II gives for object 2), same depth, height and place. Frames of the seed rig's stripe
  /// phase are kept: Table I, Table II's 70 mm column and Table III's 13 mm column share scenes.
  const Frame& render(const std::string& name, const PaperSceneParams& sp) {
    std::ostringstream key;
    key.precision(17);
    key << name << "|" << sp.rig.fringe_width_mm << "|" << sp.rig.baseline_mm << "|" << sp.rig.pattern_phase << "|"
        << sp.plane_distance_mm << "|" << toString(sp.rig.pattern);
    const bool keep = sp.rig.pattern_phase == 0.3 && sp.rig.pattern == PatternType::Stripes;
    if (keep) {
      auto it = cache_.find(key.str());
      if (it != cache_.end()) return *it->second;
    }
    auto fp = std::make_shared<Frame>();
    Frame& f = *fp;
    if (name == "paper-env2-94") {
      f.setup = makePaperScene("paper-env2", sp);
      const double zr = sp.rig.reference_distance_mm, xc = 0.5 * sp.rig.baseline_mm;
      Scene scene;
      scene.add("reference", std::make_shared<PlaneShape>(Eigen::Vector4d(0, 0, -1, zr)), sp.plane_albedo);
      scene.add("box", std::make_shared<BoxShape>(Eigen::Vector3d(xc, 0, zr - 100), Eigen::Vector3d(94, 400, 80)), sp.object_albedo);
      f.setup.scene = scene;
      f.setup.name = name;
      f.setup.description = "box 94x400x80 mm, front face 140 mm in front of the reference plane";
    } else {
      f.setup = makePaperScene(name, sp);
    }
    f.vr = std::make_unique<VirtualRig>(f.setup.rig, f.setup.scene, f.setup.imaging);
    f.frame = f.vr->render(0);
    ++scans_;
    if (keep) return *(cache_[key.str()] = fp);
    last_ = fp;  // sweep frames: only the latest is kept
    return *last_;
  }

  /// Reconstructs a frame; `matches` receives the edge matches (for ground truth), `biased_curves`
  /// the edges the stereo-moire reconstruction left out as off-plane curves.
  Cloud::Ptr reconstruct(const Frame& f, ExperimentMethod m, std::vector<EdgeMatch>* matches = nullptr,
                         std::unique_ptr<StereoRectification>* rect = nullptr,
                         std::size_t* biased_curves = nullptr) const {
    Cloud::Ptr cloud(new Cloud);
    if (m == ExperimentMethod::PlainMoire) {
      MoireProfilometry mp(f.setup.rig);
      VirtualRig ref(f.setup.rig, f.setup.reference_scene, f.setup.imaging);
      mp.setReference(ref.renderImage(CameraId::Left, 0, f.setup.imaging.seed + 1000));
      MoireProfilometry::Workspace ws;
      mp.reconstruct(f.frame, *cloud, ws);
      if (matches) *matches = ws.matches();
      if (rect) *rect = std::make_unique<StereoRectification>(f.setup.rig);
    } else {
      // Eq. (4) against fused depth is a parameter of the one reconstruction the rig picks
      // (stereo-moire: every paper rig has a calibrated projector; phase stereo for Dense, whose
      // frames show a sinusoid).
      StereoReconstructor::Params rp;
      rp.stereo_moire.depth = m == ExperimentMethod::Stereo ? DepthMode::Stereo : DepthMode::Fused;
      const auto rec = StereoReconstructor::create(f.setup.rig, rp);
      const auto ws = rec->createWorkspace();
      rec->reconstruct(f.frame, *cloud, *ws);
      if (matches) *matches = ws->matches();
      if (rect) *rect = std::make_unique<StereoRectification>(rec->rectification());
      if (biased_curves) {
        const auto* sm = dynamic_cast<const StereoMoireReconstructor::Workspace*>(ws.get());
        *biased_curves = sm ? sm->stats().biased_curves : 0;
      }
    }
    return cloud;
  }

  /// Robust sigma (1.4826 MAD) of the points near `prior` about the plane refitted to them, m.
  static double robustSigma(const Cloud::Ptr& cloud, const Eigen::Vector4f& prior) {
    PlaneMeasurementParams pp;
    pp.distance_threshold_m = 10e-3;
    pp.reference_band_m = 15e-3;
    PlaneMeasurement<pcl::PointXYZ> pm(pp);
    pm.setInputCloud(cloud);
    const PlaneResult r = pm.refine(prior);
    if (!r.success) return 0.3e-3;
    std::vector<double> d;
    d.reserve(r.inliers.size());
    for (pcl::index_t i : r.inliers) d.push_back(std::abs(signedDistance(r.coefficients, cloud->points[i].getVector3fMap())));
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return 1.4826 * d[d.size() / 2];
  }

  /// The measurement recipe (see the file comment of paper_experiments.h).
  ShapeReport measure(const Frame& f, const Cloud::Ptr& cloud, ExperimentMethod method, bool thickness, bool cylinder,
                      bool width) const {
    const Eigen::Vector4d rp = *f.setup.rig.referencePlane();
    const Eigen::Vector4f prior(static_cast<float>(rp[0]), static_cast<float>(rp[1]), static_cast<float>(rp[2]),
                                static_cast<float>(rp[3] * 1e-3));
    const double sigma = robustSigma(cloud, prior);
    ShapeMeasurementParams p;
    p.reference_plane = prior;
    p.thickness = thickness;
    p.cylinder = cylinder;
    p.width = width;
    // Plain moire puts the parts of an object more than half an order high behind the plane (the
    // wrap); for it those points are part of what it measured. Nothing else lies there.
    p.object_both_sides = method == ExperimentMethod::PlainMoire;
    p.plane.distance_threshold_m = std::clamp(3 * sigma, 1e-3, 15e-3);
    p.plane.reference_band_m = std::max(10e-3, 2 * p.plane.distance_threshold_m);
    p.cylinder_params.distance_threshold_m = std::max(2e-3, 3 * sigma);
    ShapeMeasurement<pcl::PointXYZ> sm(p);
    sm.setInputCloud(cloud);
    return sm.compute();
  }

  // ------------------------------------------------------------------------------------------
  void fig8(PaperExperimentResults& out) {
    out.fig8_distances_mm = p_.quick ? std::vector<double>{400, 650, 900}
                                     : std::vector<double>{400, 450, 500, 550, 600, 650, 700, 750, 800, 850, 900};
    for (double z : out.fig8_distances_mm) {
      PaperSceneParams sp = sceneParams();
      sp.plane_distance_mm = z;
      const Frame& f = render("paper-plane", sp);
      std::ostringstream line;
      line << "[fig8] plane at " << z << " mm:";
      for (ExperimentMethod m : {ExperimentMethod::Stereo, ExperimentMethod::Fused}) {
        std::vector<EdgeMatch> matches;
        std::unique_ptr<StereoRectification> rect;
        const Cloud::Ptr cloud = reconstruct(f, m, &matches, &rect);
        GroundTruthEvaluator ev(*f.vr, *rect);
        Fig8Point pt;
        pt.distance_mm = z;
        pt.method = m;
        {
          double top = 0;
          cv::minMaxLoc(f.frame.left.front(), nullptr, &top);
          const double full = f.frame.left.front().depth() == CV_16U ? 65535 : 255;
          pt.saturated = top >= full ? cv::countNonZero(f.frame.left.front() == full) / static_cast<double>(f.frame.left.front().total()) : 0.0;
        }
        double s = 0, s2 = 0;
        std::size_t n = 0;
        for (const EdgeMatch& em : matches) {
          const double e = ev.truthOf(em).depth_error_mm;
          if (!std::isfinite(e)) continue;
          s += e;
          s2 += e * e;
          ++n;
        }
        pt.points = n;
        if (n > 1) {
          pt.mean_error_mm = s / n;
          pt.std_mm = std::sqrt(std::max(0.0, (s2 - s * s / n) / (n - 1)));
        }
        // The plane as a measurement: fitted with a threshold from the cloud's own noise.
        const double sigma = robustSigma(cloud, Eigen::Vector4f(0, 0, -1, static_cast<float>(z * 1e-3)));
        PlaneMeasurementParams pp;
        pp.distance_threshold_m = std::clamp(3 * sigma, 1e-3, 40e-3);
        PlaneMeasurement<pcl::PointXYZ> pm(pp);
        pm.setInputCloud(cloud);
        const PlaneResult pr = pm.compute();
        if (pr.success) pt.plane_error_mm = pr.coefficients[3] * 1e3 - z;
        out.fig8.push_back(pt);
        line << "  " << toString(m) << " mean " << fmt(pt.mean_error_mm, 3) << " mm, std " << fmt(pt.std_mm, 3) << " mm ("
             << n << " points)";
      }
      say(line.str());
    }
  }

  MeasuredValue thicknessOf(const ShapeReport& r) const {
    MeasuredValue v;
    if (r.thickness && r.thickness->success) {
      v.value_mm = r.thickness->distance_m * 1e3;
      v.points = r.thickness->face.inliers.size();
      v.spread_mm = r.thickness->distance_std_m * 1e3;
    } else v.reason = r.thickness ? r.thickness->reason : "not measured";
    return v;
  }
  MeasuredValue radiusOf(const ShapeReport& r, double scale = 1.0) const {
    MeasuredValue v;
    if (r.cylinder && r.cylinder->success) {
      v.value_mm = r.cylinder->radius_m * 1e3 * scale;
      v.points = r.cylinder->inliers.size();
      v.spread_mm = r.cylinder->rms_m * 1e3;
      v.arc_deg = r.cylinder->arc_rad * 180 / M_PI;
    } else v.reason = r.cylinder ? r.cylinder->reason : "not measured";
    return v;
  }
  MeasuredValue widthOf(const ShapeReport& r) const {
    MeasuredValue v;
    if (r.width && r.width->success) {
      v.value_mm = r.width->width_m * 1e3;
      v.points = r.width->points;
      v.samples = r.width->samples_per_slice;
    } else v.reason = r.width ? r.width->reason : "not measured";
    return v;
  }

  void table1(PaperExperimentResults& out) {
    const char* scenes[3] = {"paper-env1", "paper-env2", "paper-env3"};
    const char* quantities[3] = {"thickness of object 1", "distance of object 2's front face to the reference plane",
                                 "radius of object 3"};
    for (int k = 0; k < 3; ++k) {
      const Frame& f = render(scenes[k], sceneParams());
      TableOneRow row;
      row.quantity = quantities[k];
      row.scene = scenes[k];
      row.real_mm = kSeedTable1[k][0];
      row.seed_moire_mm = kSeedTable1[k][1];
      row.seed_proposed_mm = kSeedTable1[k][2];
      for (ExperimentMethod m : {ExperimentMethod::PlainMoire, ExperimentMethod::Fused, ExperimentMethod::Stereo}) {
        const ShapeReport r = measure(f, reconstruct(f, m), m, k < 2, k == 2, false);
        const MeasuredValue v = k < 2 ? thicknessOf(r) : radiusOf(r);
        (m == ExperimentMethod::PlainMoire ? row.moire : m == ExperimentMethod::Fused ? row.fused : row.stereo) = v;
        say("[table1] " + row.quantity + " (" + row.scene + "), " + toString(m) + ": " + fmt(v.value_mm) + " mm (real " +
            fmt(row.real_mm, 0) + ")" + (v.found() ? "" : ": " + v.reason));
      }
      out.table1.push_back(row);
    }
  }

  void table2(PaperExperimentResults& out) {
    out.fringe_widths_mm = kFringeWidths;
    const int phases = p_.quick ? 1 : std::max(1, p_.width_phases);
    out.width_phases = phases;
    const std::vector<double> none(kFringeWidths.size(), kNaN);
    const std::vector<RowSpec> specs = {
        {"width of object 1", "paper-env1", "span across X", 80, kSeedWidthObj1},
        {"width of object 2 (our scene: 222 mm)", "paper-env2", "span across X", 222, none},
        {"width of object 2 (94 mm variant)", "paper-env2-94", "span across X", 94, kSeedWidthObj2},
        {"diameter of the cylinder", "paper-cylinder", "span across X", 70, kSeedDiameter2},
        {"diameter of the cylinder", "paper-cylinder", "cylinder fit", 70, none},
    };
    for (const RowSpec& s : specs) {
      SweepRow row;
      row.quantity = s.quantity;
      row.scene = s.scene;
      row.how = s.how;
      row.real_mm = s.real;
      row.seed_mm = s.seed;
      out.table2.push_back(row);
    }
    // Dense rows after the stripe rows, in the same order; the quick run keeps object 1's.
    const std::size_t dense_rows = !p_.dense ? 0 : p_.quick ? 1 : specs.size();
    for (std::size_t k = 0; k < dense_rows; ++k) {
      SweepRow row = out.table2[k];
      row.method = ExperimentMethod::Dense;
      out.table2.push_back(row);
    }
    for (std::size_t c = 0; c < kFringeWidths.size(); ++c) {
      const double fw = kFringeWidths[c];
      for (std::size_t k = 0; k < specs.size(); ++k) {
        if (k == 4) continue;  // filled with row 3 (same scans)
        const RowSpec& s = specs[k];
        const bool cyl = k == 3;
        SweepCell cell, fit;
        std::vector<double> spans, intervals;
        // Phase 0.3 is the seed rig's; the others show the spread over stripe phases.
        for (int ph = 0; ph <= (phases > 1 ? phases : 0); ++ph) {
          const double phase = ph == 0 ? 0.3 : static_cast<double>(ph - 1) / phases;
          const Frame& f = render(s.scene, sceneParams(fw, 13, phase));
          const ShapeReport r = measure(f, reconstruct(f, ExperimentMethod::Fused), ExperimentMethod::Fused, false, cyl && ph == 0, true);
          const MeasuredValue w = widthOf(r);
          if (ph == 0) {
            cell.value = w;
            if (r.width && r.width->success) {
              cell.interval_mm = r.width->sampling_interval_m * 1e3;
              cell.estimate_mm = r.width->width_estimate_m * 1e3;
            }
            if (cyl) fit.value = radiusOf(r, 2.0);
            if (k == 0) out.obj1_interval_mm.push_back(cell.interval_mm);
          } else if (w.found()) {
            spans.push_back(w.value_mm);
            if (std::isfinite(r.width->sampling_interval_m)) intervals.push_back(r.width->sampling_interval_m * 1e3);
          }
        }
        if (!spans.empty()) {
          double s1 = 0, s2 = 0;
          for (double x : spans) s1 += x, s2 += x * x;
          const double n = static_cast<double>(spans.size());
          cell.phases = static_cast<int>(spans.size());
          cell.phase_mean_mm = s1 / n;
          cell.phase_std_mm = spans.size() > 1 ? std::sqrt(std::max(0.0, (s2 - s1 * s1 / n) / (n - 1))) : 0.0;
          cell.phase_min_mm = *std::min_element(spans.begin(), spans.end());
          cell.phase_max_mm = *std::max_element(spans.begin(), spans.end());
          if (!intervals.empty()) {
            std::nth_element(intervals.begin(), intervals.begin() + intervals.size() / 2, intervals.end());
            cell.phase_interval_mm = intervals[intervals.size() / 2];
            cell.phase_estimate_mm = cell.phase_mean_mm + cell.phase_interval_mm;
          }
        }
        out.table2[k].cells.push_back(cell);
        std::string line = "[table2] fringe " + fmt(fw, 0) + " mm, " + s.quantity + ": span " + fmt(cell.value.value_mm) +
                           " mm, sampling interval " + fmt(cell.interval_mm) + " mm, estimate " + fmt(cell.estimate_mm) +
                           " mm (real " + fmt(s.real, 0) + ")";
        if (cell.phases)
          line += "; over " + std::to_string(cell.phases) + " stripe phases: span " + fmt(cell.phase_mean_mm) + " +- " +
                  fmt(cell.phase_std_mm) + " mm, + interval = " + fmt(cell.phase_estimate_mm) + " mm";
        say(line);
        if (cyl) {
          out.table2[4].cells.push_back(fit);
          say("[table2] fringe " + fmt(fw, 0) + " mm, cylinder fit diameter: " + fmt(fit.value.value_mm) + " mm" +
              (fit.value.found() ? "" : " (" + fit.value.reason + ")"));
        }
      }
      // Dense: a point per pixel, so no stripe phase to sweep; the width is the span of the
      // face's pixels, and s their spacing.
      for (std::size_t k = 0; k < dense_rows; ++k) {
        if (k == 4) continue;  // filled with row 3 (same scans)
        const RowSpec& s = specs[k];
        const bool cyl = k == 3;
        const Frame& f = render(s.scene, sceneParams(fw, 13, 0.3, PatternType::Sinusoid));
        const ShapeReport r = measure(f, reconstruct(f, ExperimentMethod::Dense), ExperimentMethod::Dense, false, cyl, true);
        SweepCell cell, fit;
        cell.value = widthOf(r);
        if (r.width && r.width->success) {
          cell.interval_mm = r.width->sampling_interval_m * 1e3;
          cell.estimate_mm = r.width->width_estimate_m * 1e3;
        }
        out.table2[specs.size() + k].cells.push_back(cell);
        say("[table2] dense, fringe " + fmt(fw, 0) + " mm, " + s.quantity + ": span " + fmt(cell.value.value_mm) +
            " mm, sample spacing " + fmt(cell.interval_mm) + " mm, estimate " + fmt(cell.estimate_mm) + " mm (real " +
            fmt(s.real, 0) + ")");
        if (cyl) {
          fit.value = radiusOf(r, 2.0);
          out.table2[specs.size() + 4].cells.push_back(fit);
          say("[table2] dense, fringe " + fmt(fw, 0) + " mm, cylinder fit diameter: " + fmt(fit.value.value_mm) + " mm");
        }
      }
    }
  }

  void table3(PaperExperimentResults& out) {
    out.baselines_mm = kBaselines;
    const std::vector<RowSpec> specs = {
        {"thickness of object 1", "paper-env1", "parallel planes", 50, kSeedThickness3},
        {"distance of object 2's front face to the reference plane", "paper-env2", "parallel planes", 140, kSeedDistance3},
        {"diameter of the cylinder", "paper-cylinder", "cylinder fit", 70, kSeedDiameter3},
        {"diameter of the cylinder", "paper-cylinder", "span across X", 70, kSeedDiameter3},
        {"radius of object 3", "paper-env3", "cylinder fit", 95, kSeedRadius3},
    };
    const ExperimentMethod methods[2] = {ExperimentMethod::Fused, ExperimentMethod::Stereo};
    for (ExperimentMethod m : methods)
      for (const RowSpec& s : specs) {
        SweepRow row;
        row.quantity = s.quantity;
        row.scene = s.scene;
        row.how = s.how;
        row.method = m;
        row.real_mm = s.real;
        row.seed_mm = s.seed;
        out.table3.push_back(row);
      }
    const std::size_t ns = specs.size();
    for (double b : kBaselines) {
      for (const char* scene : {"paper-env1", "paper-env2", "paper-cylinder", "paper-env3"}) {
        const Frame& f = render(scene, sceneParams(70, b));
        for (int mi = 0; mi < 2; ++mi) {
          std::size_t biased_curves = 0;
          const Cloud::Ptr cloud = reconstruct(f, methods[mi], nullptr, nullptr, &biased_curves);
          const std::string sc = scene;
          const bool planes = sc == "paper-env1" || sc == "paper-env2";
          const ShapeReport r = measure(f, cloud, methods[mi], planes, !planes, sc == "paper-cylinder");
          for (std::size_t k = 0; k < ns; ++k) {
            if (specs[k].scene != sc) continue;
            SweepCell cell;
            const std::string how = specs[k].how;
            cell.value = how == "parallel planes" ? thicknessOf(r)
                         : how == "span across X" ? widthOf(r)
                                                  : radiusOf(r, std::string(specs[k].quantity).rfind("diameter", 0) == 0 ? 2.0 : 1.0);
            cell.dropped_curve_points = biased_curves;
            if (how == "span across X" && r.width && r.width->success) {
              cell.interval_mm = r.width->sampling_interval_m * 1e3;
              cell.estimate_mm = r.width->width_estimate_m * 1e3;
            }
            out.table3[mi * ns + k].cells.push_back(cell);
            say("[table3] baseline " + fmt(b, 0) + " mm, " + toString(methods[mi]) + ", " + specs[k].quantity + " (" + how +
                "): " + fmt(cell.value.value_mm) + " mm (real " + fmt(specs[k].real, 0) + ")" +
                (cell.value.found() ? "" : ": " + cell.value.reason));
          }
        }
      }
    }
  }

  std::size_t scans() const { return scans_; }

 private:
  ExperimentParams p_;
  std::size_t scans_ = 0;
  std::map<std::string, std::shared_ptr<Frame>> cache_;
  std::shared_ptr<Frame> last_;
};

}  // namespace

PaperExperimentResults runPaperExperiments(const ExperimentParams& params) {
  if (!(params.noise_gl >= 0)) throw ParameterError("experiments: noise_gl must be >= 0");
  PaperExperimentResults out;
  out.quick = params.quick;
  out.noise_gl = params.noise_gl;
  Runner run(params);
  run.say(std::string("moire_experiments: ") + (params.quick ? "quick" : "full") + " run, read noise sigma " +
          fmt(params.noise_gl, 1) + " grey levels");
  run.fig8(out);
  run.table1(out);
  run.table2(out);
  run.table3(out);
  out.scans = run.scans();
  return out;
}

}  // namespace moire_pcl
