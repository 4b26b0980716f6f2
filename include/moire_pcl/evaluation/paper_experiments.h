#pragma once
/// \file The seed paper's experiments (Fig. 8, Tables I-III) on the virtual rig, measured with
/// the measurement module exactly as a user would measure a cloud, and the report that puts our
/// numbers beside the seed's (docs/experiments.md, with CSV and PNG plots).
///
/// Every scan renders a built-in scene (simulation/paper_scenes.h) with read noise sigma = 2 grey
/// levels, reconstructs it (plain moire, or stereo-moire with fused or eq. 4 depth) and measures
/// the cloud with ShapeMeasurement against the rig's reference plane (refined on the cloud).
/// Inlier thresholds follow each cloud's own noise: 3 x the robust sigma of the points near the
/// reference plane, at least 1 mm (planes) and 2 mm (cylinders). For plain moire the object also
/// includes the points behind the reference plane (where its wrapped readings fall).
#include "moire_pcl/measurement/measurement_common.h"

#include <functional>
#include <string>
#include <vector>

namespace moire_pcl {

/// How a cloud was made.
enum class ExperimentMethod {
  PlainMoire,  ///< one camera against a reference-plane image (the seed's baseline, N = 0)
  Fused,       ///< stereo-moire, fused depth (ours, the default)
  Stereo,      ///< stereo-moire, eq. (4) depth z = T f / d (the seed's own)
  /// Dense mode: a 4-step sinusoid of the same period instead of the stripes, every pixel's
  /// fringe order by stereo, fused depth (reconstruction/phase_stereo_reconstructor.h).
  Dense,
};
std::string toString(ExperimentMethod m);  ///< "moire" | "fused" | "stereo" | "dense"

struct ExperimentParams {
  bool quick = false;        ///< a CI-sized subset (a few Fig. 8 distances, one stripe phase)
  double noise_gl = 2.0;     ///< camera read noise sigma, grey levels
  /// Table II, full run: widths are also measured at this many stripe phases (offsets of the
  /// pattern by k / n of a period) to show the sampling spread; 1 = only the seed rig's phase.
  int width_phases = 8;
  /// Table II also in dense mode (a point per pixel): every row in the full run, object 1's in the
  /// quick one.
  bool dense = true;
  std::function<void(const std::string&)> progress;  ///< called with one line per step (optional)
};

/// One measured number; NaN with a reason when the measurement found nothing.
struct MeasuredValue {
  double value_mm = kNaN;
  std::string reason;
  std::size_t points = 0;     ///< inliers (planes, cylinders) or object points (widths)
  double spread_mm = kNaN;    ///< planes: spread of the face's distances; cylinders: RMS residual
  double arc_deg = kNaN;      ///< cylinders: arc of the cross-section the inliers cover
  double samples = kNaN;      ///< widths: median stripes (samples) per row
  bool found() const { return std::isfinite(value_mm); }
};

/// Fig. 8: depth error of a flat plane.
struct Fig8Point {
  double distance_mm = 0;
  ExperimentMethod method = ExperimentMethod::Fused;
  std::size_t points = 0;
  double mean_error_mm = kNaN;   ///< mean of (measured z - true z) along the pixel rays
  double std_mm = kNaN;          ///< its standard deviation
  double plane_error_mm = kNaN;  ///< fitted plane distance minus the true distance
  double saturated = 0;          ///< fraction of the left image's pixels at the top grey level
};

/// Table I: one dimension, three methods.
struct TableOneRow {
  std::string quantity, scene;
  double real_mm = 0, seed_moire_mm = 0, seed_proposed_mm = 0;
  MeasuredValue moire, fused, stereo;
};

/// A value at one setting of a sweep (fringe width or camera distance).
struct SweepCell {
  MeasuredValue value;
  double interval_mm = kNaN;   ///< widths: the stripe sampling interval on the object
  double estimate_mm = kNaN;   ///< widths: value + interval (unbiased for a random stripe phase)
  /// Stereo-moire scans: points the reconstruction's curve-bias test removed (edge curves off
  /// their light plane; on a cylinder this can be a true stripe near the silhouette).
  std::size_t dropped_curve_points = 0;
  /// Widths, full run: the value over `phases` stripe phases (pattern offsets k/n of a period).
  /// The expected span of an object of width W >= s is W - s, so mean + interval estimates W.
  int phases = 0;
  double phase_mean_mm = kNaN, phase_std_mm = kNaN;  ///< of the value over the phases
  double phase_min_mm = kNaN, phase_max_mm = kNaN;
  double phase_interval_mm = kNaN;  ///< median sampling interval over the phases with two samples
  double phase_estimate_mm = kNaN;  ///< phase_mean_mm + phase_interval_mm
};

/// Tables II and III: one quantity over the settings.
struct SweepRow {
  std::string quantity, scene, how;  ///< how: "span across X" | "cylinder fit" | "parallel planes"
  ExperimentMethod method = ExperimentMethod::Fused;
  double real_mm = 0;
  std::vector<double> seed_mm;  ///< per setting; NaN where the seed has no value
  std::vector<SweepCell> cells;
};

struct PaperExperimentResults {
  bool quick = false;
  double noise_gl = 2.0;
  int width_phases = 1;
  std::vector<double> fig8_distances_mm;
  std::vector<Fig8Point> fig8;
  std::vector<TableOneRow> table1;
  std::vector<double> fringe_widths_mm;  ///< Table II settings
  std::vector<SweepRow> table2;
  std::vector<double> baselines_mm;      ///< Table III settings
  std::vector<SweepRow> table3;
  std::size_t scans = 0;                 ///< frames rendered and reconstructed
  /// Stripe sampling interval on object 1 at each Table II fringe width (mm), for the text.
  std::vector<double> obj1_interval_mm;
};

/// Runs every experiment (or the quick subset). Throws moire_pcl::Error subclasses on failures
/// of the pipeline itself; measurements that find nothing are reported, not thrown.
PaperExperimentResults runPaperExperiments(const ExperimentParams& params);

/// Writes `markdown_path` and, in the directory `assets_dir` (created; relative links from the
/// markdown), fig8.png, fig8.csv, table1.csv, table2.csv, table2.png, table3.csv, table3.png.
/// Every file goes through a temporary file and a rename; if any write fails, the files this call
/// wrote are removed again and IoError is thrown. Returns the paths written.
std::vector<std::string> writeExperimentReport(const PaperExperimentResults& results, const std::string& markdown_path,
                                               const std::string& assets_dir);

}  // namespace moire_pcl
