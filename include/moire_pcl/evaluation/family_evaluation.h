#pragma once
/// \file Scores a reconstruction on the random scene family (simulation/random_scenes.h): per
/// scene, one rendered frame, the caller's reconstruction, and the ground truth; then the
/// distribution over the family (median and 5th percentile coverage, wrong-match ratios, RMS,
/// the worst scenes by seed, a coverage histogram) and a Markdown/CSV/PNG report of it.
///
/// The reconstruction is a callback, so the instrument does not depend on how a method works:
/// rigMethod() wraps StereoReconstructor::create on the scene's full rig (stereo-moire) or on the
/// rig without its projector (cameras-only stripe stereo), each with the scene's suggested
/// working range.
/// Correctness is judged method-independently (GroundTruthEvaluator::correspondenceOf), plus the
/// fringe order for methods that name a light plane, so the methods' wrong ratios compare directly.
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"
#include "moire_pcl/simulation/random_scenes.h"

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace moire_pcl {

/// What a reconstruction hands back to be scored.
struct FamilyReconstructionResult {
  std::vector<EdgeMatch> matches;
  StereoRectification rectification;  ///< the one the matches' coordinates are in
  std::string summary;                ///< one line about the frame (optional)
};

/// A reconstruction under test. It gets the scene (the rig includes the projector: a
/// cameras-only method must use camerasOnly(setup.rig)), the scene's suggested working ranges
/// and the rendered frame.
using FamilyReconstruction =
    std::function<FamilyReconstructionResult(const SimulatedSetup&, const RandomSceneInfo&, const StereoFrame&)>;

struct FamilyMethod {
  std::string name;            ///< e.g. "stereo-moire", "stripe-stereo"
  /// Coverage rule: true = a truth edge counts as found when a match on the same light plane lies
  /// within 1 px (GroundTruthEvaluator::evaluate); false (matches carry no plane) = any match
  /// within 1 px in the row.
  bool uses_light_planes = true;
  FamilyReconstruction run;
};

/// Which rig of a scene a family method reconstructs on; StereoReconstructor::create then picks
/// the method from that rig, as it does for a user's rig file.
enum class FamilyRig {
  Calibrated,   ///< the full rig (light planes): stereo-moire, the `stereo_moire` working range
  CamerasOnly,  ///< camerasOnly(rig): cameras-only stripe stereo, the `cameras_only` range
};
/// StereoReconstructor::create as a family method on that rig, with the scene's working range
/// in `base` (the rest of `base` is kept). Named "stereo-moire" / "stripe-stereo".
FamilyMethod rigMethod(FamilyRig rig, const StereoReconstructor::Params& base = {});

/// `base` with a scene's working range (what rigMethod gives each reconstruction).
StereoReconstructor::Params withWorkingRange(const WorkingRange& range, StereoReconstructor::Params base = {});

/// One scene rendered once (rendering dominates; every method is scored on the same frame).
struct RenderedRandomScene {
  SimulatedSetup setup;
  RandomSceneInfo info;
  StereoFrame frame;
  double render_s = 0;  ///< wall time of VirtualRig::render
};
RenderedRandomScene renderRandomScene(std::uint64_t seed, const RandomFamilyParams& params = {});

/// One method on one scene.
struct SceneScore {
  std::uint64_t seed = 0;
  std::string method, description;
  RandomSceneInfo info;
  std::size_t points = 0;          ///< matches produced
  std::size_t truth_edges = 0;     ///< true light-plane edges both cameras see lit
  std::size_t truth_found = 0;     ///< of those, found (by the method's coverage rule)
  double coverage = 0;             ///< truth_found / truth_edges
  double coverage_any = 0;         ///< any match within 1 px in the row, for every method
  /// Wrong points: the correspondence is wrong (GroundTruthEvaluator::correspondenceOf, the same
  /// judge for every method), or, for light-plane methods, the plane is the wrong fringe order
  /// (a right pair of edges on the wrong plane still gives a wrong point).
  std::size_t wrong = 0;
  double wrong_ratio = 0;               ///< wrong / points (0 without points)
  std::size_t wrong_correspondence = 0; ///< of the points, wrong by correspondenceOf alone
  std::size_t wrong_order = 0;          ///< light-plane methods: projector column off by > period / 4
  double rms_mm = kNaN;            ///< point-to-surface RMS over all points (NaN without points)
  double median_mm = kNaN;
  double rms_correct_mm = kNaN;    ///< RMS over the points judged correct
  double render_s = 0, reconstruct_s = 0, evaluate_s = 0;
  std::string summary;

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

/// Scores each method on one rendered scene (one SceneScore per method, in order).
std::vector<SceneScore> scoreScene(const RenderedRandomScene& scene, const std::vector<FamilyMethod>& methods);

/// The distribution over a family.
struct FamilyDistribution {
  std::size_t scenes = 0;
  /// Percentiles interpolate linearly between order statistics.
  double median_coverage = 0, p5_coverage = 0;
  double median_wrong_ratio = 0, max_wrong_ratio = 0;
  /// All wrong points over all points of the family: not swayed by scenes with a handful of points.
  double pooled_wrong_ratio = 0;
  double median_rms_mm = SceneScore::kNaN;          ///< over scenes with points
  double median_rms_correct_mm = SceneScore::kNaN;
  double median_render_s = 0, median_reconstruct_s = 0, median_evaluate_s = 0;
  /// Scenes per coverage bin [k/10, (k+1)/10), the last bin including 1.
  std::array<std::size_t, 10> coverage_histogram{};
  /// Indices into the scores, worst first (lowest coverage; highest wrong ratio; ties by seed).
  std::vector<std::size_t> worst_by_coverage, worst_by_wrong;

  /// The scenes by how far apart adjacent fringe orders land in the left image
  /// (RandomSceneInfo::order_spacing_px): the rig geometry that decides whether the cameras can
  /// tell the orders apart at all.
  struct SpacingBin {
    double lo_px = 0, hi_px = 0;  ///< [lo, hi); hi is infinite for the last bin
    std::size_t scenes = 0;
    double median_coverage = SceneScore::kNaN;
    std::size_t scenes_over_half_percent_wrong = 0;  ///< scenes whose wrong ratio exceeds 0.5 %
    std::size_t points = 0, wrong = 0;
  };
  /// Bins [0, 1), [1, 2), [2, 4), [4, 8), [8, inf) px; scenes without a spacing (NaN) in none.
  std::vector<SpacingBin> by_order_spacing;
};
FamilyDistribution summarize(const std::vector<SceneScore>& scores, std::size_t worst_count = 5);

struct FamilyReport {
  std::string method;
  RandomFamilyParams family;  ///< the family the scenes were drawn from
  std::uint64_t first_seed = 0;
  std::vector<SceneScore> scenes;
  FamilyDistribution distribution;
  double seconds = 0;  ///< rendering and scoring, all methods of the run together
};

struct FamilyEvaluationParams {
  RandomFamilyParams family;
  std::size_t worst_count = 5;
  /// Called after each scene with its scores (one per method), e.g. to print a line.
  std::function<void(const std::vector<SceneScore>&)> progress;
};

/// Scenes first_seed .. first_seed + count - 1, one at a time (the renderer and the methods run
/// in parallel inside), each rendered once and scored by every method. One report per method.
/// Throws ParameterError for count 0 or no methods; errors of a method propagate.
std::vector<FamilyReport> evaluateFamily(std::uint64_t first_seed, std::size_t count,
                                         const std::vector<FamilyMethod>& methods,
                                         const FamilyEvaluationParams& params = {});
FamilyReport evaluateFamily(std::uint64_t first_seed, std::size_t count, const FamilyMethod& method,
                            const FamilyEvaluationParams& params = {});

// ------------------------------------------------------------------------------------ report
/// Markdown: the distribution per method, the worst scenes with the command that reruns each
/// (`rerun_command` + " --method M --scene-seed K"), and the histogram picture `histogram_png`
/// (a path relative to the report; empty = none). `generated_by`: the command that made it.
std::string familyMarkdown(const std::vector<FamilyReport>& reports, const std::string& generated_by,
                           const std::string& rerun_command, const std::string& histogram_png);
/// One row per scene and method.
std::string familyCsv(const std::vector<FamilyReport>& reports);
/// Coverage histogram, one bar colour per method (8-bit BGR).
cv::Mat drawCoverageHistogram(const std::vector<FamilyReport>& reports, cv::Size size = cv::Size(720, 360));

}  // namespace moire_pcl
