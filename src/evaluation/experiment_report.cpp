// The experiments report: Markdown with tables and explanations, CSV per experiment, PNG plots
// drawn with OpenCV. Everything is written through temporary files and renames; a failure removes
// what this call wrote.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/paper_experiments.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/image_io.h"
#include "moire_pcl/simulation/paper_scenes.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

namespace moire_pcl {

namespace {

namespace fs = std::filesystem;

// ============================================================================================
// Plots

struct Series {
  std::string label;
  cv::Scalar color;
  std::vector<double> x, y, err;  // err: +- bars (empty = none)
  bool dashed = false;
  bool markers = true;
};

struct Panel {
  std::string title, xlabel, ylabel;
  bool log_y = false;
  std::vector<double> xticks;  // empty: automatic
  std::vector<Series> series;
};

double niceStep(double range, int target) {
  if (!(range > 0)) return 1.0;
  const double raw = range / target, mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (raw <= m * mag) return m * mag;
  return 10 * mag;
}

std::string tickLabel(double v, double step) {
  char b[32];
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(b, sizeof b, "%.*f", std::min(decimals, 4), v);
  return b;
}

void dashedLine(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& c, int thickness) {
  const double len = cv::norm(b - a);
  const int n = std::max(1, static_cast<int>(len / 6));
  for (int i = 0; i < n; i += 2) {
    const cv::Point2d p = a + (b - a) * (static_cast<double>(i) / n), q = a + (b - a) * (static_cast<double>(i + 1) / n);
    cv::line(img, p, q, c, thickness, cv::LINE_AA);
  }
}

cv::Mat drawPanel(const Panel& p, cv::Size size) {
  cv::Mat img(size, CV_8UC3, cv::Scalar(255, 255, 255));
  // Legend items flow in rows under the x axis label.
  const int font_legend_w = 7, item_gap = 18;
  int legend_rows = p.series.empty() ? 0 : 1;
  {
    int x = 62;
    for (const Series& s : p.series) {
      const int w = 26 + font_legend_w * static_cast<int>(s.label.size()) + item_gap;
      if (x + w > size.width - 8 && x > 62) ++legend_rows, x = 62;
      x += w;
    }
  }
  const int L = 62, R = 12, T = 28, B = 44 + 16 * legend_rows;
  const cv::Rect box(L, T, size.width - L - R, size.height - T - B);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  // Data range.
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const Series& s : p.series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      const double e = s.err.empty() || !std::isfinite(s.err[i]) ? 0.0 : s.err[i];
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      double lo = s.y[i] - e, hi = s.y[i] + e;
      if (p.log_y) lo = s.y[i] > 0 ? (lo > 0 ? lo : s.y[i] / 2) : NAN, hi = s.y[i] > 0 ? hi : NAN;
      if (std::isfinite(lo)) y0 = std::min(y0, lo);
      if (std::isfinite(hi)) y1 = std::max(y1, hi);
    }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 <= x0) x0 -= 1, x1 += 1;
  auto ty = [&](double y) { return p.log_y ? std::log10(y) : y; };
  double Y0 = ty(std::max(y0, p.log_y ? 1e-6 : -INFINITY)), Y1 = ty(y1);
  if (!(Y1 > Y0)) Y0 -= 1, Y1 += 1;
  const double pad = 0.08 * (Y1 - Y0);
  Y0 -= pad, Y1 += pad;
  const double xpad = 0.05 * (x1 - x0);
  const double X0 = x0 - xpad, X1 = x1 + xpad;
  auto px = [&](double x) { return box.x + (x - X0) / (X1 - X0) * box.width; };
  auto py = [&](double y) { return box.y + box.height - (ty(y) - Y0) / (Y1 - Y0) * box.height; };
  // Grid and ticks.
  const cv::Scalar grid(225, 225, 225), ink(40, 40, 40);
  if (p.log_y) {
    for (int e = static_cast<int>(std::floor(Y0)); e <= static_cast<int>(std::ceil(Y1)); ++e)
      for (int m : {1, 2, 5}) {
        const double v = m * std::pow(10.0, e);
        if (ty(v) < Y0 || ty(v) > Y1) continue;
        const double yy = py(v);
        cv::line(img, cv::Point2d(box.x, yy), cv::Point2d(box.x + box.width, yy), grid, 1);
        cv::putText(img, tickLabel(v, v), cv::Point2d(4, yy + 4), font, 0.38, ink, 1, cv::LINE_AA);
      }
  } else {
    const double st = niceStep(Y1 - Y0, 5);
    for (double v = std::ceil(Y0 / st) * st; v <= Y1; v += st) {
      const double yy = py(v);
      cv::line(img, cv::Point2d(box.x, yy), cv::Point2d(box.x + box.width, yy), grid, 1);
      cv::putText(img, tickLabel(std::abs(v) < 1e-9 ? 0.0 : v, st), cv::Point2d(4, yy + 4), font, 0.38, ink, 1, cv::LINE_AA);
    }
  }
  std::vector<double> xt = p.xticks;
  if (xt.empty()) {
    const double st = niceStep(X1 - X0, 6);
    for (double v = std::ceil(X0 / st) * st; v <= X1; v += st) xt.push_back(v);
  }
  for (double v : xt) {
    const double xx = px(v);
    cv::line(img, cv::Point2d(xx, box.y), cv::Point2d(xx, box.y + box.height), grid, 1);
    const std::string t = tickLabel(v, 1);
    cv::putText(img, t, cv::Point2d(xx - 4 * t.size(), box.y + box.height + 15), font, 0.38, ink, 1, cv::LINE_AA);
  }
  cv::rectangle(img, box, ink, 1);
  cv::putText(img, p.title, cv::Point(L, 18), font, 0.47, ink, 1, cv::LINE_AA);
  cv::putText(img, p.xlabel, cv::Point(box.x + box.width / 2 - 4 * static_cast<int>(p.xlabel.size()), box.y + box.height + 30),
              font, 0.4, ink, 1, cv::LINE_AA);
  cv::putText(img, p.ylabel, cv::Point(L + 4, T + 12), font, 0.36, cv::Scalar(110, 110, 110), 1, cv::LINE_AA);
  // Series.
  for (const Series& s : p.series) {
    cv::Point2d prev;
    bool have = false;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || (p.log_y && !(s.y[i] > 0))) {
        have = false;
        continue;
      }
      const cv::Point2d q(px(s.x[i]), py(s.y[i]));
      if (have) {
        if (s.dashed) dashedLine(img, prev, q, s.color, 2);
        else cv::line(img, prev, q, s.color, 2, cv::LINE_AA);
      }
      if (!s.err.empty() && std::isfinite(s.err[i]) && s.err[i] > 0) {
        const double lo = p.log_y && s.y[i] - s.err[i] <= 0 ? s.y[i] / 2 : s.y[i] - s.err[i];
        const cv::Point2d a(q.x, py(lo)), b(q.x, py(s.y[i] + s.err[i]));
        cv::line(img, a, b, s.color, 1, cv::LINE_AA);
        cv::line(img, a - cv::Point2d(4, 0), a + cv::Point2d(4, 0), s.color, 1, cv::LINE_AA);
        cv::line(img, b - cv::Point2d(4, 0), b + cv::Point2d(4, 0), s.color, 1, cv::LINE_AA);
      }
      if (s.markers) cv::circle(img, q, 3, s.color, cv::FILLED, cv::LINE_AA);
      prev = q;
      have = true;
    }
  }
  // Legend.
  int lx = L, ly = box.y + box.height + 44;
  for (const Series& s : p.series) {
    const int w = 26 + font_legend_w * static_cast<int>(s.label.size()) + item_gap;
    if (lx + w > size.width - 8 && lx > L) lx = L, ly += 16;
    if (s.dashed) dashedLine(img, cv::Point2d(lx, ly - 4), cv::Point2d(lx + 20, ly - 4), s.color, 2);
    else cv::line(img, cv::Point(lx, ly - 4), cv::Point(lx + 20, ly - 4), s.color, 2, cv::LINE_AA);
    if (s.markers) cv::circle(img, cv::Point(lx + 10, ly - 4), 3, s.color, cv::FILLED, cv::LINE_AA);
    cv::putText(img, s.label, cv::Point(lx + 26, ly), font, 0.38, ink, 1, cv::LINE_AA);
    lx += w;
  }
  return img;
}

cv::Mat drawGrid(const std::vector<Panel>& panels, int cols, cv::Size size) {
  const int rows = (static_cast<int>(panels.size()) + cols - 1) / cols;
  cv::Mat out(rows * size.height, cols * size.width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t k = 0; k < panels.size(); ++k)
    drawPanel(panels[k], size).copyTo(out(cv::Rect(static_cast<int>(k % cols) * size.width, static_cast<int>(k / cols) * size.height,
                                                   size.width, size.height)));
  return out;
}

const cv::Scalar kBlack(30, 30, 30), kSeed(40, 40, 210), kFused(190, 100, 20), kStereo(20, 150, 240), kPhase(50, 150, 50),
    kFit(160, 50, 160), kMoire(120, 120, 120);

// ============================================================================================
// Files

class Writer {
 public:
  void text(const std::string& path, const std::string& content) {
    writeTextFileAtomic(path, content);
    files_.push_back(path);
  }
  void image(const std::string& path, const cv::Mat& img) {
    writeImageAtomic(path, img);
    files_.push_back(path);
  }
  void rollback() {
    for (const std::string& f : files_) std::remove(f.c_str());
    files_.clear();
  }
  const std::vector<std::string>& files() const { return files_; }

 private:
  std::vector<std::string> files_;
};

std::string num(double v, int decimals = 2) {
  if (!std::isfinite(v)) return "nan";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

std::string csvText(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return q + "\"";
}

// Markdown cells.
std::string md(double v, int decimals = 1) { return std::isfinite(v) ? num(v, decimals) : "—"; }
std::string ours(const MeasuredValue& v, int decimals = 2) { return v.found() ? num(v.value_mm, decimals) : "not found"; }
std::string signedMm(double v, int decimals = 2) {
  if (!std::isfinite(v)) return "—";
  return (v >= 0 ? "+" : "") + num(v, decimals);
}

// ============================================================================================
// Geometry for the explanations (the seed rig's defaults, simulation/paper_scenes.h)

/// Height above the reference plane of half a fringe order: plain moire reads higher points wrapped.
double halfOrderHeightMm(const SeedRigParams& r) {
  const double step = r.fringe_width_mm / (r.reference_distance_mm * r.projector_offset_mm);  // 1/z per order
  return r.reference_distance_mm - 1.0 / (1.0 / r.reference_distance_mm + 0.5 * step);
}
double ordersOf(double height_mm, const SeedRigParams& r) {
  const double step = r.fringe_width_mm / (r.reference_distance_mm * r.projector_offset_mm);
  return (1.0 / (r.reference_distance_mm - height_mm) - 1.0 / r.reference_distance_mm) / step;
}

/// X extent (mm) of the part of a vertical cylinder (centre x, z; radius) that both cameras see
/// and the projector lights.
double litVisibleExtentMm(double cx, double cz, double radius, const SeedRigParams& r) {
  double lo = INFINITY, hi = -INFINITY;
  for (int k = 0; k < 36000; ++k) {
    const double t = 2 * M_PI * k / 36000.0;
    const double nx = std::sin(t), nz = -std::cos(t), x = cx + radius * nx, z = cz + radius * nz;
    auto faces = [&](double ox, double oz) { return nx * (ox - x) + nz * (oz - z) > 0; };
    if (faces(0, 0) && faces(r.baseline_mm, 0) && faces(r.projector_offset_mm, r.projector_depth_mm)) {
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
  }
  return hi - lo;
}

const SweepRow* findRow(const std::vector<SweepRow>& rows, const std::string& scene, const std::string& how,
                        ExperimentMethod m = ExperimentMethod::Fused) {
  for (const SweepRow& r : rows)
    if (r.scene == scene && r.how == how && r.method == m) return &r;
  return nullptr;
}

std::string joinValues(const SweepRow& row, int decimals = 1) {
  std::string s;
  for (std::size_t i = 0; i < row.cells.size(); ++i) s += (i ? "/" : "") + (row.cells[i].value.found() ? num(row.cells[i].value.value_mm, decimals) : "—");
  return s;
}
std::string joinSeed(const SweepRow& row) {
  std::string s;
  for (std::size_t i = 0; i < row.seed_mm.size(); ++i) s += (i ? "/" : "") + md(row.seed_mm[i], 0);
  return s;
}
double maxAbsError(const SweepRow& row) {
  double e = 0;
  for (const SweepCell& c : row.cells)
    if (c.value.found()) e = std::max(e, std::abs(c.value.value_mm - row.real_mm));
  return e;
}
std::string listSettings(const std::vector<double>& v, const std::vector<bool>& take) {
  std::string s;
  int n = 0;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (take[i]) s += (n++ ? ", " : "") + num(v[i], 0);
  return n ? s : "none";
}

// ============================================================================================
// The report

std::string markdown(const PaperExperimentResults& R, const std::string& assets_rel) {
  const SeedRigParams rig;
  std::ostringstream o;
  auto asset = [&](const std::string& f) { return assets_rel.empty() ? f : assets_rel + "/" + f; };
  o << "# The seed paper's experiments on the virtual rig\n\n"
    << "*Generated by `build/bin/moire_experiments" << (R.quick ? " --quick" : "") << "` (" << R.scans
    << " scans); do not edit by hand. The numbers are also in the CSV files next to the plots ("
    << "[`" << asset("fig8.csv") << "`](" << asset("fig8.csv") << "), [`" << asset("table1.csv") << "`](" << asset("table1.csv")
    << "), [`" << asset("table2.csv") << "`](" << asset("table2.csv") << "), [`" << asset("table3.csv") << "`]("
    << asset("table3.csv") << ")).*\n\n";
  o << "Every number below is a measurement of a reconstructed cloud, made the way a user would make it "
       "(`moire_measure`, `include/moire_pcl/measurement/`): the seed rig (two parallel cameras "
    << rig.baseline_mm << " mm apart, reference plane at " << rig.reference_distance_mm << " mm, " << rig.fringe_width_mm
    << " mm stripes from a projector " << rig.projector_offset_mm << " mm to the side) renders the scene with camera read noise "
    << "σ = " << num(R.noise_gl, 1) << " grey levels; the frame is reconstructed by\n\n"
    << "- **plain moiré** (`moire`): one camera against an image of the bare reference plane, the smallest fringe shift "
       "(N = 0), the seed's baseline;\n"
    << "- **stereo-moiré, fused depth** (`fused`, ours and the default): the camera pair picks the fringe order, the depth "
       "is the point on the light plane that best explains both cameras;\n"
    << "- **stereo-moiré, eq. (4) depth** (`stereo`): the same correspondences, depth z = T f / d, the seed's own formula;\n\n"
    << "and measured by RANSAC (PCL `SACSegmentation`, `SACSegmentationFromNormals`): the rig's reference plane refitted "
       "on the cloud, the object = the points in front of it by more than max(3 mm, 4 × its RMS) (for plain moiré "
       "also those behind it, where its wrapped readings fall), then the largest face "
       "parallel to it (thickness, distance), a cylinder (radius |r| refined as the mean radial distance of its inliers), "
       "or the width across X (median span over image rows). Inlier thresholds follow each cloud's noise: 3 × the robust "
       "σ of the points near the reference plane, at least 1 mm for planes and 2 mm for cylinders. RANSAC runs with "
       "PCL's fixed seed, so a rerun gives the same numbers.\n\n";

  // ------------------------------------------------------------------------------ Fig. 8
  o << "## Fig. 8: a flat plane at " << md(R.fig8_distances_mm.front(), 0) << "–" << md(R.fig8_distances_mm.back(), 0) << " mm\n\n"
    << "![mean depth error and its standard deviation against the distance of a flat plane](" << asset("fig8.png") << ")\n\n"
    << "| distance (mm) | eq. (4) mean error | eq. (4) std | fused mean error | fused std | plane fit error eq. (4) | plane fit error fused | points | saturated pixels |\n"
    << "|---|---|---|---|---|---|---|---|---|\n";
  auto fig8At = [&](double z, ExperimentMethod m) -> const Fig8Point* {
    for (const Fig8Point& p : R.fig8)
      if (p.distance_mm == z && p.method == m) return &p;
    return nullptr;
  };
  for (double z : R.fig8_distances_mm) {
    const Fig8Point* s = fig8At(z, ExperimentMethod::Stereo);
    const Fig8Point* f = fig8At(z, ExperimentMethod::Fused);
    if (!s || !f) continue;
    o << "| " << md(z, 0) << " | " << signedMm(s->mean_error_mm, 3) << " | " << num(s->std_mm, 3) << " | " << signedMm(f->mean_error_mm, 3)
      << " | " << num(f->std_mm, 3) << " | " << signedMm(s->plane_error_mm, 3) << " | " << signedMm(f->plane_error_mm, 3) << " | "
      << f->points << " | " << num(100 * f->saturated, 1) << " % |\n";
  }
  {
    const double z0 = R.fig8_distances_mm.front(), z1 = R.fig8_distances_mm.back();
    const Fig8Point *s0 = fig8At(z0, ExperimentMethod::Stereo), *s1 = fig8At(z1, ExperimentMethod::Stereo);
    const Fig8Point *f0 = fig8At(z0, ExperimentMethod::Fused), *f1 = fig8At(z1, ExperimentMethod::Fused);
    double max_se = 0, max_plane_fused = 0, max_plane_stereo = 0, fused_lo = INFINITY, fused_hi = -INFINITY;
    for (const Fig8Point& p : R.fig8) {
      if (p.method == ExperimentMethod::Stereo && p.points > 1 && p.std_mm > 0)
        max_se = std::max(max_se, std::abs(p.mean_error_mm) / (p.std_mm / std::sqrt(double(p.points))));
      if (p.method == ExperimentMethod::Fused) fused_lo = std::min(fused_lo, p.mean_error_mm), fused_hi = std::max(fused_hi, p.mean_error_mm);
      double& mp = p.method == ExperimentMethod::Fused ? max_plane_fused : max_plane_stereo;
      if (std::isfinite(p.plane_error_mm)) mp = std::max(mp, std::abs(p.plane_error_mm));
    }
    o << "\n*Mean error* is the mean of (measured − true) depth along each point's pixel ray, *std* its standard deviation "
         "over the plane's points (both mm); *plane fit error* is the distance of the RANSAC plane minus the true distance.\n\n";
    if (s0 && s1 && f0 && f1)
      o << "**Beside the seed.** The seed plots the same two curves for its sensor and observes that the standard deviation "
           "grows with the distance because the disparity shrinks; its values are not in the paper's text, so they cannot be "
           "printed here. Ours grow the same way: eq. (4), whose depth error is z²/(f T) times the disparity error, goes from σ = "
        << num(s0->std_mm, 2) << " mm at " << md(z0, 0) << " mm to " << num(s1->std_mm, 2) << " mm at " << md(z1, 0) << " mm (×"
        << num(s1->std_mm / s0->std_mm, 1) << "; (z1/z0)² = " << num((z1 / z0) * (z1 / z0), 1)
        << (s1->std_mm / s0->std_mm > (z1 / z0) * (z1 / z0)
                ? ", and more, because the farther plane is also dimmer, by (r_ref/r)², and the edges' position noise grows as "
                  "their contrast falls"
                : std::string())
        << "), and fused depth, which "
           "takes its accuracy from the projector "
        << rig.projector_offset_mm << " mm away instead of the " << rig.baseline_mm << " mm camera pair, from " << num(f0->std_mm, 3)
        << " to " << num(f1->std_mm, 3) << " mm. Eq. (4)'s mean errors are within " << num(max_se, 1)
        << " standard errors (std/√N) of zero, so no bias shows under its noise; fused depth has a small resolved bias of "
        << signedMm(fused_lo, 3) << " to " << signedMm(fused_hi, 3)
        << " mm, the reconstruction's own: the virtual rig has no calibration error, which on a real rig adds a bias that "
           "averaging cannot remove. The planes fitted to the fused clouds are within "
        << num(max_plane_fused, 2) << " mm of the true distance; those fitted to the eq. (4) clouds scatter by up to "
        << num(max_plane_stereo, 2)
        << " mm, because their inlier band (3σ of the cloud's noise) is wide and cuts a skewed distribution: z = T f / d "
           "is convex in d, so symmetric disparity noise gives depths with a longer tail beyond the plane than before it.";
    // Where fused depth is less precise closer in, say why (the near plane saturates the camera).
    for (std::size_t k = 0; k + 1 < R.fig8_distances_mm.size(); ++k) {
      const Fig8Point* a = fig8At(R.fig8_distances_mm[k], ExperimentMethod::Fused);
      const Fig8Point* b = fig8At(R.fig8_distances_mm[k + 1], ExperimentMethod::Fused);
      if (a && b && a->std_mm > b->std_mm && a->saturated > b->saturated)
        o << " Fused depth is less precise at " << md(a->distance_mm, 0) << " mm (σ " << num(a->std_mm, 3) << " mm) than at "
          << md(b->distance_mm, 0) << " mm (" << num(b->std_mm, 3) << " mm): that close the plane is bright enough to saturate "
          << num(100 * a->saturated, 1) << " % of the camera's pixels (" << num(100 * b->saturated, 1)
          << " %), which flattens the tops of the stripes and shifts their edges; the seed's sensor would need its exposure "
             "set for the nearest object too.";
    }
    o << "\n\n";
  }

  // ------------------------------------------------------------------------------ Table I
  o << "## Table I: three objects, plain moiré against stereo-moiré\n\n"
    << "| dimension (mm) | real | seed: moiré | seed: proposed | ours: plain moiré | ours: stereo-moiré (fused) | ours: eq. (4) stereo |\n"
    << "|---|---|---|---|---|---|---|\n";
  for (const TableOneRow& r : R.table1)
    o << "| " << r.quantity << " (`" << r.scene << "`) | " << md(r.real_mm, 0) << " | " << md(r.seed_moire_mm, 0) << " | "
      << md(r.seed_proposed_mm, 0) << " | " << ours(r.moire) << " | **" << ours(r.fused) << "** | " << ours(r.stereo) << " |\n";
  o << "\n";
  for (const TableOneRow& r : R.table1)
    for (const auto* v : {&r.moire, &r.fused, &r.stereo})
      if (!v->found())
        o << "- not found, " << r.quantity << ", " << (v == &r.moire ? "plain moiré" : v == &r.fused ? "fused" : "eq. (4)") << ": "
          << v->reason << "\n";
  if (R.table1.size() == 3) {
    const TableOneRow &t1 = R.table1[0], &t2 = R.table1[1], &t3 = R.table1[2];
    double fused_err = 0;
    for (const TableOneRow& r : R.table1) fused_err = std::max(fused_err, r.fused.found() ? std::abs(r.fused.value_mm - r.real_mm) : INFINITY);
    o << "\nStereo-moiré with fused depth measures every dimension within " << num(fused_err, 2)
      << " mm of the real value (the seed's proposed method was off by 5, 4 and 2 mm).\n\n";
    o << "- **Thickness of object 1 (50).** Ours: " << ours(t1.moire) << " (moiré), " << ours(t1.fused) << " (fused), " << ours(t1.stereo)
      << " (eq. 4); the seed: 54 and 55. The face fit averages " << t1.stereo.points
      << " points, so even eq. (4)'s point noise (spread " << num(t1.stereo.spread_mm, 2) << " mm) leaves only "
      << num(t1.stereo.spread_mm / std::sqrt(std::max<double>(1, t1.stereo.points)), 2)
      << " mm of error: the seed's 4–5 mm are systematic errors of a real rig (calibration of T, f and the reference plane, "
         "lens distortion, the box's edges), which the virtual rig does not have. 50 mm is "
      << num(ordersOf(50, rig), 2) << " fringe orders, under half an order, so plain moiré reads it right too.\n";
    o << "- **Distance of object 2's front face to the reference plane (140).** Plain moiré reads " << ours(t2.moire)
      << " (the seed: 38): 140 mm is " << num(ordersOf(140, rig), 2)
      << " fringe orders on our rig and moiré keeps the fraction left over. The seed does not give its projector's position; "
         "ours is placed so that this wrap matches the seed's reading (see `docs/architecture.md`), so the agreement is by "
         "construction, the wrap itself is not. Stereo-moiré reads "
      << ours(t2.fused) << " (fused) and " << ours(t2.stereo)
      << " (eq. 4) against the seed's 144: the camera pair resolves the order, and the seed's remaining +4 mm is, as for "
         "object 1, a real rig's systematic error.\n";
    o << "- **Radius of object 3 (95).** Stereo-moiré fits r = " << ours(t3.fused) << " (fused) and " << ours(t3.stereo)
      << " (eq. 4) against the seed's 93, from " << t3.fused.points << " inliers on the " << num(t3.fused.arc_deg, 0)
      << "° of the cylinder that both cameras see and the projector lights; the 2 mm the seed lost is again systematic. "
         "Plain moiré reads every point higher than half an order ("
      << num(halfOrderHeightMm(rig), 0) << " mm) wrapped, behind the reference plane, so the cylinder it returns is not a "
         "cylinder: "
      << (t3.moire.found() ? "a cylinder fitted to its points off the plane has r = " + ours(t3.moire) +
                                 ", the seed fitted 25 to its own wrapped points; both are arbitrary numbers, which depend on "
                                 "which wrapped points the fit takes, and agree only in being wrong."
                           : "no cylinder with a determined radius fits what is left (" + t3.moire.reason +
                                 "); the seed fitted 25 to its wrapped points.")
      << "\n\n";
  }

  // ------------------------------------------------------------------------------ Table II
  o << "## Table II: fringe width and the width across X\n\n"
    << "![measured widths against the fringe width, the seed's and ours](" << asset("table2.png") << ")\n\n";
  o << "At the seed rig's stripe phase; each cell is *ours* (span of the stripe samples across X) / *span + s* (s = the "
       "sampling interval on the object) and, below, the seed's value.\n\n| dimension (mm) | real |";
  for (double w : R.fringe_widths_mm) o << " " << md(w, 0) << " mm fringes |";
  o << "\n|---|---|";
  for (std::size_t i = 0; i < R.fringe_widths_mm.size(); ++i) o << "---|";
  o << "\n";
  for (const SweepRow& row : R.table2) {
    o << "| " << row.quantity << ", " << row.how << (row.method == ExperimentMethod::Dense ? ", **dense**" : "") << " | "
      << md(row.real_mm, 0) << " |";
    for (std::size_t i = 0; i < row.cells.size(); ++i) {
      const SweepCell& c = row.cells[i];
      o << " " << ours(c.value, 1);
      if (row.how == "span across X") o << " / " << md(c.estimate_mm, 1);
      o << (std::isfinite(row.seed_mm[i]) ? "<br>seed " + md(row.seed_mm[i], 0) : std::string()) << " |";
    }
    o << "\n";
  }
  bool sweep = false;
  for (const SweepRow& row : R.table2)
    for (const SweepCell& c : row.cells) sweep = sweep || c.phases > 0;
  if (sweep) {
    o << "\nOver " << R.width_phases << " stripe phases (the pattern shifted by k/" << R.width_phases
      << " of a period): mean ± std of the span [min, max], the median sampling interval s, and mean span + s, "
         "which estimates the width without bias when the object is at least s wide.\n\n| dimension (mm) | real |";
    for (double w : R.fringe_widths_mm) o << " " << md(w, 0) << " mm |";
    o << "\n|---|---|";
    for (std::size_t i = 0; i < R.fringe_widths_mm.size(); ++i) o << "---|";
    o << "\n";
    for (const SweepRow& row : R.table2) {
      if (row.how != "span across X" || row.method == ExperimentMethod::Dense) continue;
      o << "| " << row.quantity << " | " << md(row.real_mm, 0) << " |";
      for (const SweepCell& c : row.cells)
        o << " " << md(c.phase_mean_mm) << " ± " << md(c.phase_std_mm) << " [" << md(c.phase_min_mm) << ", " << md(c.phase_max_mm)
          << "], s " << md(c.phase_interval_mm) << " → **" << md(c.phase_estimate_mm) << "** |";
      o << "\n";
    }
  }
  o << "\n";
  const SweepRow* w1 = findRow(R.table2, "paper-env1", "span across X");
  const SweepRow* w2 = findRow(R.table2, "paper-env2", "span across X");
  const SweepRow* w94 = findRow(R.table2, "paper-env2-94", "span across X");
  const SweepRow* wc = findRow(R.table2, "paper-cylinder", "span across X");
  const SweepRow* fc = findRow(R.table2, "paper-cylinder", "cylinder fit");
  const double arc_x = litVisibleExtentMm(0.5 * rig.baseline_mm, rig.reference_distance_mm - 95, 35, rig);
  auto intervals = [](const SweepRow& row) {
    std::string s;
    for (std::size_t i = 0; i < row.cells.size(); ++i) {
      const double v = std::isfinite(row.cells[i].phase_interval_mm) ? row.cells[i].phase_interval_mm : row.cells[i].interval_mm;
      s += (i ? "/" : "") + md(v, 1);
    }
    return s;
  };
  auto samples = [](const SweepRow& row) {
    std::string s;
    for (std::size_t i = 0; i < row.cells.size(); ++i) s += (i ? "/" : "") + md(row.cells[i].value.samples, 0);
    return s;
  };
  auto dropped = [](const SweepRow& row) {
    std::string s;
    for (std::size_t i = 0; i < row.cells.size(); ++i) s += (i ? "/" : "") + std::to_string(row.cells[i].dropped_curve_points);
    return s;
  };
  auto estimates = [](const SweepRow& row) {
    std::string s;
    for (std::size_t i = 0; i < row.cells.size(); ++i) s += (i ? "/" : "") + md(row.cells[i].phase_estimate_mm, 1);
    return s;
  };
  o << "**How stripe sampling limits the width.** The cloud holds a point only where a stripe edge falls, every s mm across "
       "the object, so an object of width W holds the samples a, a + s, …, and their span (n − 1)·s misses between 0 and "
       "2s of it: W lies in [span, span + 2s], span + s is right on average over where the stripes fall (error up to ±s), "
       "and an object narrower than 2s may hold a single stripe (span 0). Finer fringes sample more finely; the seed saw the "
       "same, its widths falling with the fringe width.\n\n";
  if (w1)
    o << "- **Width of object 1 (80).** Our stripes fall every s = " << intervals(*w1) << " mm on its face (fringes "
      << md(R.fringe_widths_mm.front(), 0) << "…" << md(R.fringe_widths_mm.back(), 0) << " mm), holding " << samples(*w1)
      << " stripes per row at the seed rig's phase: spans " << joinValues(*w1) << " mm against the seed's " << joinSeed(*w1)
      << (sweep ? "; over the stripe phases, mean span + s gives " + estimates(*w1) + " mm" : std::string())
      << ". The seed's numbers depend on where its stripes fell on its box and how its edges were located (its laser "
         "stripes have a width), neither of which it reports, so they differ from ours cell by cell while showing the same trend.\n";
  if (w94)
    o << "- **Width of object 2 (94).** The seed's Table I text gives object 2 as 222 mm wide, its Table II as 94: an "
         "inconsistency in the paper. Our `paper-env2` holds the 222 mm box; for this row we added a 94 mm wide variant of "
         "the same box (same depth and place, `paper-env2-94`, built in `src/evaluation/paper_experiments.cpp`, used only "
         "here). It reads "
      << joinValues(*w94) << " mm (seed " << joinSeed(*w94) << ")"
      << (sweep ? ", mean span + s " + estimates(*w94) + " mm" : std::string()) << "; the 222 mm box reads "
      << (w2 ? joinValues(*w2) : std::string("—")) << " mm"
      << (w2 && sweep ? " (mean span + s " + estimates(*w2) + " mm)" : std::string()) << ".\n";
  if (wc)
    o << "- **Diameter of the cylinder (70), span across X.** The projector, " << rig.projector_offset_mm
      << " mm to the right, lights only part of the front the cameras see: that part spans " << num(arc_x, 1)
      << " mm across X, so no sampling reaches 70. Spans " << joinValues(*wc) << " mm"
      << (sweep ? ", mean span + s " + estimates(*wc) +
                      " mm (the stripes' spacing across X varies over the curved surface, so span + s is only rough here)"
                : std::string())
      << ", against the seed's " << joinSeed(*wc)
      << ", which suggests the seed's cylinder was lit more fully (its projector position is not given).\n";
  if (fc) {
    std::vector<bool> found(fc->cells.size());
    for (std::size_t i = 0; i < fc->cells.size(); ++i) found[i] = fc->cells[i].value.found();
    std::vector<bool> missing(found.size());
    for (std::size_t i = 0; i < found.size(); ++i) missing[i] = !found[i];
    o << "- **Diameter of the cylinder, cylinder fit (2r).** A fit does not need the cylinder's edges: it reads "
      << joinValues(*fc, 2) << " mm at " << listSettings(R.fringe_widths_mm, found)
      << " mm fringes, where at least three stripes lie on the lit arc. At " << listSettings(R.fringe_widths_mm, missing)
      << " mm fewer do" << (wc ? " (" + samples(*wc) + " stripes per row)" : std::string())
      << ", two lines parallel to the axis fit every radius, and the measurement says \"not found\" instead of giving a "
         "number.\n";
  }
  const SweepRow* d1 = findRow(R.table2, "paper-env1", "span across X", ExperimentMethod::Dense);
  if (d1) {
    const SweepRow* d94 = findRow(R.table2, "paper-env2-94", "span across X", ExperimentMethod::Dense);
    const SweepRow* d222 = findRow(R.table2, "paper-env2", "span across X", ExperimentMethod::Dense);
    const SweepRow* dcyl = findRow(R.table2, "paper-cylinder", "span across X", ExperimentMethod::Dense);
    const SweepRow* dfit = findRow(R.table2, "paper-cylinder", "cylinder fit", ExperimentMethod::Dense);
    auto estimates = [](const SweepRow& row) {
      std::string t;
      for (std::size_t i = 0; i < row.cells.size(); ++i) t += (i ? "/" : "") + num(row.cells[i].estimate_mm, 1);
      return t;
    };
    double worst = 0, short_min = 1e9, short_max = 0;
    bool all = true;  // every box cell has an estimate
    for (const SweepRow* row : {d1, d94, d222})
      if (row)
        for (const SweepCell& c : row->cells) {
          all = all && std::isfinite(c.estimate_mm);
          if (std::isfinite(c.estimate_mm)) worst = std::max(worst, std::abs(c.estimate_mm - row->real_mm));
          if (c.value.found()) {
            short_min = std::min(short_min, row->real_mm - c.value.value_mm);
            short_max = std::max(short_max, row->real_mm - c.value.value_mm);
          }
        }
    o << "- **Dense mode (rows marked dense).** The same scenes with a 4-step sinusoid of the same period instead of "
         "the stripes, every pixel's fringe order decided by stereo (docs/dense.md): a point per pixel, so the width no "
         "longer depends on the fringe width. Each cell is the span / the estimate of `WidthMeasurement`'s dense mode: "
         "s is the pixel's footprint, and each end of a row lies half way across the gap to the row's next point (the "
         "pixels a depth edge costs the reconstruction: the one mixing the two surfaces and those its blur reaches in "
         "either view), or half a pixel beyond the last point where a shadow follows. Object 1 reads "
      << estimates(*d1) << " mm" << (d94 ? ", the 94 mm box " + estimates(*d94) + " mm" : std::string())
      << (d222 ? ", the 222 mm box " + estimates(*d222) + " mm" : std::string())
      << "; the boxes' estimates are at most " << md(worst, 1) << " mm off"
      << (all && worst <= 2 ? " (issue 11's target: within 2 mm)" : " (issue 11's target, 2 mm, is not met)")
      << (short_max > 0 ? ", their spans " + md(short_min, 1) + "-" + md(short_max, 1) + " mm short" : std::string())
      << ". The cylinder's span (" << (dcyl ? joinValues(*dcyl) : std::string("—"))
      << " mm) falls short even of the part the projector lights (the lit part in the figure): its diameter is the fit"
      << (dfit ? ", " + joinValues(*dfit, 2) + " mm" : std::string()) << ".\n";
  }
  o << "\n";

  // ------------------------------------------------------------------------------ Table III
  o << "## Table III: distance between the cameras\n\n"
    << "![measured dimensions against the camera distance, the seed's and ours](" << asset("table3.png") << ")\n\n"
    << "Each cell: fused / eq. (4), and below, the seed's value (70 mm fringes).\n\n| dimension (mm) | real |";
  for (double b : R.baselines_mm) o << " " << md(b, 0) << " mm |";
  o << "\n|---|---|";
  for (std::size_t i = 0; i < R.baselines_mm.size(); ++i) o << "---|";
  o << "\n";
  for (const SweepRow& row : R.table3) {
    if (row.method != ExperimentMethod::Fused) continue;
    const SweepRow* st = findRow(R.table3, row.scene, row.how, ExperimentMethod::Stereo);
    o << "| " << row.quantity << ", " << row.how << " | " << md(row.real_mm, 0) << " |";
    for (std::size_t i = 0; i < row.cells.size(); ++i)
      o << " " << ours(row.cells[i].value) << " / " << (st ? ours(st->cells[i].value) : std::string("—")) << "<br>seed "
        << md(row.seed_mm[i], 0) << " |";
    o << "\n";
  }
  {
    const SweepRow* th = findRow(R.table3, "paper-env1", "parallel planes");
    const SweepRow* ths = findRow(R.table3, "paper-env1", "parallel planes", ExperimentMethod::Stereo);
    const SweepRow* di = findRow(R.table3, "paper-env2", "parallel planes");
    const SweepRow* dis = findRow(R.table3, "paper-env2", "parallel planes", ExperimentMethod::Stereo);
    const SweepRow* cf = findRow(R.table3, "paper-cylinder", "cylinder fit");
    const SweepRow* cfs = findRow(R.table3, "paper-cylinder", "cylinder fit", ExperimentMethod::Stereo);
    const SweepRow* cs = findRow(R.table3, "paper-cylinder", "span across X");
    const SweepRow* ra = findRow(R.table3, "paper-env3", "cylinder fit");
    const SweepRow* ras = findRow(R.table3, "paper-env3", "cylinder fit", ExperimentMethod::Stereo);
    o << "\n";
    if (th && ths && di && dis)
      o << "- **Thickness (50) and distance (140).** Fused depth stays within " << num(std::max(maxAbsError(*th), maxAbsError(*di)), 2)
        << " mm at every camera distance, eq. (4) within " << num(std::max(maxAbsError(*ths), maxAbsError(*dis)), 2)
        << " mm: its point noise grows as 1/T (face spread " << md(ths->cells.front().value.spread_mm, 2) << " mm at "
        << md(R.baselines_mm.front(), 0) << " mm, " << md(ths->cells.back().value.spread_mm, 2) << " mm at "
        << md(R.baselines_mm.back(), 0)
        << " mm), but a plane fit averages it away. The seed's readings move by up to 5 and 10 mm (" << joinSeed(*th) << "; "
        << joinSeed(*di)
        << "); noise would average out the same way, so these are a real rig's correspondence and calibration errors, which "
           "the seed attributes to too little difference between the images at 7 mm and to corresponding points too far "
           "apart at 25 mm.\n";
    if (cf && cfs && cs) {
      std::vector<bool> found(cf->cells.size()), missing(cf->cells.size());
      for (std::size_t i = 0; i < found.size(); ++i) found[i] = cf->cells[i].value.found(), missing[i] = !found[i];
      const bool all_found = std::find(missing.begin(), missing.end(), true) == missing.end();
      o << "- **Diameter of the cylinder (70).** The fit reads " << joinValues(*cf, 2) << " mm fused and " << joinValues(*cfs, 2)
        << " mm eq. (4) (seed " << joinSeed(*cf) << "). ";
      if (all_found)
        o << "It is found at every camera distance, with " << samples(*cs)
          << " stripes per row on the cylinder (the curve-bias test of `docs/architecture.md` removed " << dropped(*cf)
          << " points of the fused clouds); with two stripes a fit would take any radius.";
      else
        o << "It is found at " << listSettings(R.baselines_mm, found) << " mm, where three stripes lie on the cylinder; at "
          << listSettings(R.baselines_mm, missing) << " mm the reconstruction keeps only two (" << samples(*cs)
          << " stripes per row; the curve-bias test of `docs/architecture.md` removed " << dropped(*cf)
          << " points of the fused clouds, a true stripe near the cylinder's silhouette where it removes any), and two "
             "stripes fit every radius.";
      o << " The span across X (" << joinValues(*cs)
        << " mm) is limited by the lit arc and the stripe sampling as in Table II; at 13 mm it equals Table II's 70 mm "
           "column, as the seed's 72 does in both tables, which suggests that the seed's diameter is such a span.\n";
    }
    if (ra && ras)
      o << "- **Radius of object 3 (95).** Fused: " << joinValues(*ra, 2) << " mm, within " << num(maxAbsError(*ra), 2)
        << " mm; eq. (4): " << joinValues(*ras, 2) << " mm, within " << num(maxAbsError(*ras), 2)
        << " mm, worst at the shortest camera distance where its noise is largest. The seed's " << joinSeed(*ra)
        << " are off by up to 14 mm, most at 7 and 25 mm, the same pattern as its other rows.\n";
  }
  o << "\n## Reproducing\n\n"
    << "    cmake --build build && ./build/bin/moire_experiments            # full run, writes this page\n"
    << "    ./build/bin/moire_experiments --quick --out /tmp/exp.md         # CI subset (tests/test_moire_experiments.cpp)\n\n"
    << "Measure a cloud of your own the same way:\n\n"
    << "    ./build/bin/moire_scan --simulate paper-env2 --out env2.pcd\n"
    << "    ./build/bin/moire_measure env2.pcd --thickness --width --reference-plane 0,0,-1,550\n";
  return o.str();
}

// ---------------------------------------------------------------------------------- CSV
std::string fig8Csv(const PaperExperimentResults& R) {
  std::ostringstream o;
  o << "distance_mm,method,points,mean_error_mm,std_mm,plane_error_mm,saturated_fraction\n";
  for (const Fig8Point& p : R.fig8)
    o << num(p.distance_mm, 1) << "," << toString(p.method) << "," << p.points << "," << num(p.mean_error_mm, 4) << ","
      << num(p.std_mm, 4) << "," << num(p.plane_error_mm, 4) << "," << num(p.saturated, 4) << "\n";
  return o.str();
}

std::string table1Csv(const PaperExperimentResults& R) {
  std::ostringstream o;
  o << "quantity,scene,real_mm,seed_moire_mm,seed_proposed_mm,method,value_mm,points,spread_mm,reason\n";
  for (const TableOneRow& r : R.table1)
    for (auto [m, v] : {std::pair{ExperimentMethod::PlainMoire, &r.moire}, std::pair{ExperimentMethod::Fused, &r.fused},
                        std::pair{ExperimentMethod::Stereo, &r.stereo}})
      o << csvText(r.quantity) << "," << r.scene << "," << num(r.real_mm, 1) << "," << num(r.seed_moire_mm, 1) << ","
        << num(r.seed_proposed_mm, 1) << "," << toString(m) << "," << num(v->value_mm, 4) << "," << v->points << ","
        << num(v->spread_mm, 4) << "," << csvText(v->reason) << "\n";
  return o.str();
}

std::string sweepCsv(const std::vector<SweepRow>& rows, const std::vector<double>& settings, const std::string& setting) {
  std::ostringstream o;
  o << "quantity,scene,how,method," << setting << ",real_mm,seed_mm,value_mm,interval_mm,estimate_mm,samples,points,phases,"
    << "phase_mean_mm,phase_std_mm,phase_min_mm,phase_max_mm,phase_interval_mm,phase_estimate_mm,reason\n";
  for (const SweepRow& r : rows)
    for (std::size_t i = 0; i < r.cells.size() && i < settings.size(); ++i) {
      const SweepCell& c = r.cells[i];
      o << csvText(r.quantity) << "," << r.scene << "," << csvText(r.how) << "," << toString(r.method) << "," << num(settings[i], 1)
        << "," << num(r.real_mm, 1) << "," << num(r.seed_mm[i], 1) << "," << num(c.value.value_mm, 4) << "," << num(c.interval_mm, 4)
        << "," << num(c.estimate_mm, 4) << "," << num(c.value.samples, 1) << "," << c.value.points << "," << c.phases << ","
        << num(c.phase_mean_mm, 4) << "," << num(c.phase_std_mm, 4) << "," << num(c.phase_min_mm, 4) << ","
        << num(c.phase_max_mm, 4) << "," << num(c.phase_interval_mm, 4) << "," << num(c.phase_estimate_mm, 4) << ","
        << csvText(c.value.reason) << "\n";
    }
  return o.str();
}

// ---------------------------------------------------------------------------------- plots
cv::Mat fig8Plot(const PaperExperimentResults& R) {
  Panel a, b;
  a.title = "Fig. 8: mean depth error +- 1 std (plane)";
  a.xlabel = "distance of the plane (mm)";
  a.ylabel = "error (mm)";
  b.title = "standard deviation of the depth error";
  b.xlabel = a.xlabel;
  b.ylabel = "std (mm), log scale";
  b.log_y = true;
  for (ExperimentMethod m : {ExperimentMethod::Stereo, ExperimentMethod::Fused}) {
    Series s, t;
    s.label = t.label = m == ExperimentMethod::Stereo ? "eq. (4) stereo" : "fused";
    s.color = t.color = m == ExperimentMethod::Stereo ? kStereo : kFused;
    for (const Fig8Point& p : R.fig8)
      if (p.method == m) {
        s.x.push_back(p.distance_mm);
        s.y.push_back(p.mean_error_mm);
        s.err.push_back(p.std_mm);
        t.x.push_back(p.distance_mm);
        t.y.push_back(p.std_mm);
      }
    a.series.push_back(s);
    b.series.push_back(t);
  }
  return drawGrid({a, b}, 2, cv::Size(560, 400));
}

Series rowSeries(const SweepRow& row, const std::vector<double>& xs, const std::string& label, const cv::Scalar& color,
                 bool estimate = false) {
  Series s;
  s.label = label;
  s.color = color;
  s.x = xs;
  for (const SweepCell& c : row.cells) s.y.push_back(estimate ? c.estimate_mm : c.value.value_mm);
  return s;
}

Series constSeries(const std::vector<double>& xs, double v, const std::string& label) {
  Series s;
  s.label = label;
  s.color = kBlack;
  s.x = xs;
  s.y.assign(xs.size(), v);
  s.dashed = true;
  s.markers = false;
  return s;
}

Series seedSeries(const SweepRow& row, const std::vector<double>& xs) {
  Series s;
  s.label = "seed";
  s.color = kSeed;
  s.x = xs;
  s.y = row.seed_mm;
  return s;
}

cv::Mat table2Plot(const PaperExperimentResults& R) {
  std::vector<Panel> panels;
  const std::vector<double>& xs = R.fringe_widths_mm;
  auto widthPanel = [&](const SweepRow* row, const std::string& title, const SweepRow* seed_row) {
    Panel p;
    p.title = title;
    p.xlabel = "fringe width (mm)";
    p.ylabel = "mm";
    p.xticks = xs;
    if (!row) return p;
    p.series.push_back(constSeries(xs, row->real_mm, "real"));
    p.series.push_back(seedSeries(seed_row ? *seed_row : *row, xs));
    p.series.push_back(rowSeries(*row, xs, "ours: span", kFused));
    Series e = rowSeries(*row, xs, "ours: span + s", kFused, true);
    e.dashed = true;
    p.series.push_back(e);
    Series ph;
    ph.label = "mean span + s, all phases";
    ph.color = kPhase;
    ph.x = xs;
    bool any = false;
    for (const SweepCell& c : row->cells) {
      ph.y.push_back(c.phase_estimate_mm);
      ph.err.push_back(c.phase_std_mm);
      any = any || std::isfinite(c.phase_estimate_mm);
    }
    if (any) p.series.push_back(ph);
    if (const SweepRow* dense = findRow(R.table2, row->scene, row->how, ExperimentMethod::Dense)) {
      p.series.push_back(rowSeries(*dense, xs, "dense: span", kStereo));
      if (row->scene != "paper-cylinder") {
        Series e = rowSeries(*dense, xs, "dense: estimate", kStereo, true);
        e.dashed = true;
        p.series.push_back(e);
      }
    }
    return p;
  };
  panels.push_back(widthPanel(findRow(R.table2, "paper-env1", "span across X"), "width of object 1 (80 mm)", nullptr));
  panels.push_back(widthPanel(findRow(R.table2, "paper-env2-94", "span across X"), "width of object 2, 94 mm variant", nullptr));
  Panel c = widthPanel(findRow(R.table2, "paper-cylinder", "span across X"), "diameter of the cylinder (70 mm)", nullptr);
  {
    const SeedRigParams rig;
    Series lit = constSeries(xs, litVisibleExtentMm(0.5 * rig.baseline_mm, rig.reference_distance_mm - 95, 35, rig), "lit part");
    lit.color = kMoire;
    c.series.insert(c.series.begin() + 1, lit);
  }
  if (const SweepRow* fit = findRow(R.table2, "paper-cylinder", "cylinder fit")) c.series.push_back(rowSeries(*fit, xs, "ours: 2r fit", kFit));
  panels.push_back(c);
  return drawGrid(panels, 3, cv::Size(470, 410));
}

cv::Mat table3Plot(const PaperExperimentResults& R) {
  std::vector<Panel> panels;
  const std::vector<double>& xs = R.baselines_mm;
  auto panel = [&](const std::string& scene, const std::string& how, const std::string& title) {
    Panel p;
    p.title = title;
    p.xlabel = "distance between the cameras (mm)";
    p.ylabel = "mm";
    p.xticks = xs;
    const SweepRow* f = findRow(R.table3, scene, how);
    const SweepRow* s = findRow(R.table3, scene, how, ExperimentMethod::Stereo);
    if (!f) return p;
    p.series.push_back(constSeries(xs, f->real_mm, "real"));
    p.series.push_back(seedSeries(*f, xs));
    p.series.push_back(rowSeries(*f, xs, "ours: fused", kFused));
    if (s) p.series.push_back(rowSeries(*s, xs, "ours: eq. (4)", kStereo));
    return p;
  };
  panels.push_back(panel("paper-env1", "parallel planes", "thickness of object 1 (50 mm)"));
  panels.push_back(panel("paper-env2", "parallel planes", "distance of object 2 (140 mm)"));
  panels.push_back(panel("paper-cylinder", "cylinder fit", "diameter of the cylinder, 2r fit (70 mm)"));
  panels.push_back(panel("paper-env3", "cylinder fit", "radius of object 3 (95 mm)"));
  return drawGrid(panels, 2, cv::Size(520, 370));
}

}  // namespace

std::vector<std::string> writeExperimentReport(const PaperExperimentResults& R, const std::string& markdown_path,
                                               const std::string& assets_dir) {
  if (R.fig8.empty() || R.table1.empty() || R.table2.empty() || R.table3.empty())
    throw ParameterError("experiment report: the results are incomplete (run runPaperExperiments first)");
  Writer w;
  try {
    std::error_code ec;
    fs::create_directories(assets_dir, ec);
    if (ec) throw IoError("cannot create directory '" + assets_dir + "': " + ec.message());
    const fs::path md_dir = fs::path(markdown_path).parent_path().empty() ? fs::path(".") : fs::path(markdown_path).parent_path();
    if (!md_dir.empty()) fs::create_directories(md_dir, ec);
    const std::string rel = fs::proximate(fs::path(assets_dir), md_dir).generic_string();
    auto in = [&](const std::string& f) { return (fs::path(assets_dir) / f).string(); };
    w.text(in("fig8.csv"), fig8Csv(R));
    w.text(in("table1.csv"), table1Csv(R));
    w.text(in("table2.csv"), sweepCsv(R.table2, R.fringe_widths_mm, "fringe_width_mm"));
    w.text(in("table3.csv"), sweepCsv(R.table3, R.baselines_mm, "baseline_mm"));
    w.image(in("fig8.png"), fig8Plot(R));
    w.image(in("table2.png"), table2Plot(R));
    w.image(in("table3.png"), table3Plot(R));
    w.text(markdown_path, markdown(R, rel == "." ? std::string() : rel));
  } catch (const Error&) {
    w.rollback();
    throw;
  } catch (const std::exception& e) {
    w.rollback();
    throw IoError(std::string("experiment report: ") + e.what());
  }
  return w.files();
}

}  // namespace moire_pcl
