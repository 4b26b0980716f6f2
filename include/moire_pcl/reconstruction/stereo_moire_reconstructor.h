#pragma once
/// \file The seed paper's stereo-moire reconstruction (Section III.C), deciding the fringe order
/// per stripe edge curve rather than per edge.
///
/// 1. Candidates (per right edge, row v, sub-pixel x_R, rising/falling): the camera ray meets
///    every projector light plane of the same edge type (the paper's A, B, C, ...); each
///    candidate inside the working range (C1) is projected into the left image, and the nearest
///    left edge of the same type and brightness is its evidence (residual = observed minus
///    predicted left position, with the pair's measured position uncertainty).
/// 2. Curves: right edges are linked into curves across rows (the same stripe edge in
///    consecutive rows, mutual nearest neighbours).
/// 3. Order assignment: every light plane any edge of a curve proposes is scored over the whole
///    curve with a truncated Gaussian likelihood whose variance is the edges' noise plus a
///    model-error term measured on the frame itself (calibration, blur, slant). The curve takes
///    the plane that beats the runner-up (another plane, or "no plane") by a clear margin;
///    curves no plane explains, or whose mean residual is off the plane beyond the frame's
///    measured spread of curve biases (shadow and silhouette edges), are left out, never guessed.
///    Edges of a decided curve that its plane does not explain are split off and decided again.
///    Where the window reaches past the left image's border, the stripes are continued there as
///    virtual edges (evidence for a hidden partner, never matched).
/// 4. Region vote: what the curves leave ambiguous (orders that alias a stripe period apart in
///    the left image) is decided per region of linked edges, whose candidates vote for the
///    region's order; then order propagation along rows from the decided edges.
/// 5. Rejectors per row: uniqueness, one plane not twice in a row, ordering (C2); an edge seen by
///    one camera only finds no evidence (C3, occlusion).
///
/// On a row-aligned rig both the predicted left position and the inverse depth are affine in
/// (x_R, v) for each plane, so a candidate costs two multiply-adds; nothing per frame is
/// allocated once the workspace has seen one frame of the size.
///
/// Depth, per match (DepthMode, computed by triangulation.h):
///   - Stereo:    eq. (4), z = T f / (x_L - x_R): the paper's own, limited by the 13 mm baseline;
///   - Projector: right-camera ray intersected with the light plane (the paper's candidate point);
///   - Fused:     the point on the light plane that best explains both camera observations,
///                weighted by their uncertainties (least squares over the three rays; default).
///
/// One of the methods behind StereoReconstructor (stereo_reconstructor.h): use create() to have
/// the rig pick it; construct it directly only to force it.
#include "moire_pcl/reconstruction/edge_curves.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace moire_pcl {

class StereoMoireReconstructor : public StereoReconstructor {
 public:
  /// The common params and stereo-moire's own (reconstruction_params.h).
  struct Params : ReconstructionParams, StereoMoireParams {
    Params() = default;
    Params(const ReconstructionParams& common, const StereoMoireParams& own)
        : ReconstructionParams(common), StereoMoireParams(own) {}
    /// Both parts' checks (ParameterError).
    void validate() const {
      ReconstructionParams::validate();
      StereoMoireParams::validate();
    }
  };

  /// What happened to the edges of one frame.
  struct Stats : ReconstructionStats {
    std::size_t unconfirmed = 0;      ///< candidates in range, but no plane explains the edge or its curve
    std::size_t out_of_range = 0;     ///< no candidate inside the working range and the left image
    std::size_t order_conflicts = 0;  ///< matches dropped by the ordering constraint (C2)
    std::size_t shared_conflicts = 0; ///< dropped: two right edges claimed one left edge or one plane
    std::size_t biased_curves = 0;    ///< edges left out because their curve's mean residual is off its plane
    std::size_t weak_ends = 0;        ///< left out as weak run ends (EdgeCurveParams::min_end_slope_ratio)
    std::size_t curves = 0;           ///< right-image edge curves of two or more edges
    std::size_t decided_curves = 0;   ///< of those (and of their split-off parts), given a plane
    std::size_t region_edges = 0;     ///< edges given their plane by the region vote
    float noise_left_gl = 0, noise_right_gl = 0;  ///< measured image noise
    float model_sigma_px = 0;    ///< measured model error of a left-edge prediction (beyond noise)
    float curve_bias_sigma_px = 0;  ///< measured spread of curve mean residuals on decided curves
    float residual_offset_px = 0;   ///< common residual offset removed (calibration error), px;
                                    ///< 0 when none was (StereoMoireParams::remove_residual_offset)
  };

  /// Buffers of one reconstruction stream. Keep one per thread and pass it to every call; its
  /// contents after a call are that frame's edges, matches and statistics.
  class Workspace : public StereoReconstructor::Workspace {
   public:
    const Stats& stats() const override { return stats_; }

   private:
    friend class StereoMoireReconstructor;
    /// One light plane's evidence for one right edge.
    struct Candidate {
      float residual;  // observed minus predicted left x, px
      float sigma2;    // variance of the residual from the two edges' noise, px^2
      float spacing;   // distance to the next fringe order's prediction, px
      int plane;       // index into the reconstructor's planes of this edge type
      int left;        // left edge index in the row
    };
   public:
    static constexpr int kMaxCandidates = 6;  ///< candidates kept per right edge (smallest residuals)

   private:
    // Per right edge (row * capacity + index):
    std::vector<Candidate> cands_;  // x kMaxCandidates
    std::vector<unsigned char> ncand_;
    EdgeCurves curves_;             // right-image edge curves
    std::vector<signed char> label_;  // chosen candidate slot, -1 none
    std::vector<unsigned char> fate_; // why an edge has no label (statistics)
    std::vector<int> chain_;        // scratch: one curve's edges
    std::vector<char> excl_;        // scratch: edges of chain_ a better plane outvotes (markOutvoted)
    std::vector<int> others_;       // scratch: the other planes with evidence on a curve
    struct LabelScore {
      int plane, n;
      double gain, sw, swr, spacing;
    };
    std::vector<LabelScore> scores_;
    std::vector<float> est_r2_, est_s2_, est_bias_, est_se2_;  // model-error estimation
    std::vector<float> est_r_;  // the same edges' signed residuals (common offset)
    std::vector<float> offset_scratch_, offset_scratch2_, median_scratch_;
    std::vector<std::array<double, 3>> offset_weights_;  // residual, its weight, its root / Tukey's c
    std::vector<signed char> proposal_;  // propagation: proposed candidate slot, -1 none
    struct Vote {
      int plane, n;
    };
    std::vector<Vote> votes_;
    // Region vote (voteRegions): per right edge, union-find parent (-1: not in a region) and
    // order offset to it; per root, its order (or none), undecided edges, links; the undecided
    // parts of decided regions and whether their own evidence outvotes the region.
    std::vector<int> region_parent_, region_offset_, region_order_, region_undecided_;
    std::vector<unsigned char> region_links_;  // 1: linked to the next edge of the row, 2: of the curve
    std::vector<int> region_part_, region_part_offset_;
    std::vector<char> region_outvoted_;
    struct RegionVote {
      int root, order, edge;
      float evidence, w, wr;  // gate's cost less its own; 1 / variance and residual / variance (real ones)
    };
    std::vector<RegionVote> region_votes_;
    std::vector<std::pair<int, double>> region_order_evidence_;  // one group's (order, evidence)
    struct RegionStep {
      int a, b, step, n;  // regions a < b, order(b) - order(a), row links that say so
    };
    std::vector<RegionStep> region_steps_;
    std::vector<int> region_step_above_, region_step_here_;  // row links' entries, per edge slot
    std::vector<EdgeMatch> row_matches_;  // rows x capacity
    std::vector<int> row_count_;
    Stats stats_;
    std::vector<char> drop_;  // row constraints
    std::vector<int> kept_;
    double model2_ = 0;  // the frame's measured model-error variance
  };

  /// Precomputes everything the rig fixes (rectification, per-plane coefficients).
  /// Throws RigError when the rig has no light planes (cameras only, or a sinusoid pattern) or a
  /// plane is unusable, ParameterError for bad parameters.
  explicit StereoMoireReconstructor(const StereoMoireRig& rig);
  StereoMoireReconstructor(const StereoMoireRig& rig, const Params& params);

  const Params& params() const { return params_; }
  const ReconstructionParams& reconstructionParams() const override { return params_; }
  std::unique_ptr<StereoReconstructor::Workspace> createWorkspace() const override {
    return std::make_unique<Workspace>();
  }
  /// "stereo-moire (fused depth)" and the like.
  std::string methodName() const override;
  std::string summary(const StereoReconstructor::Workspace& ws) const override;
  /// How many light planes the search uses: those that cross the left camera's view within the
  /// working range (the others cannot light a point both cameras see).
  std::string searchSummary() const override;

  /// Edges, correspondences and 3D points of one image pair, into `ws` (const and re-entrant:
  /// use one workspace per thread). Images: CV_8UC1 or CV_16UC1 of the rig's size (see
  /// io/image_io.h for loading and conversion). Throws ImageError on a mismatch.
  void match(const cv::Mat& left, const cv::Mat& right, Workspace& ws) const;

  /// One light plane a right edge could lie on, as the order assignment weighed it (diagnostics:
  /// docs/architecture.md draws a row with these).
  struct CandidateInfo {
    int plane = -1;           ///< index into StereoMoireRig::lightPlanes()
    float x_left = 0;         ///< its left edge's column; NaN for a virtual edge past the border
    float residual_px = 0;    ///< observed minus predicted left position
    float tolerance_px = 0;   ///< the gate: gate_sigmas times the residual's sigma (noise and model)
    bool assigned = false;    ///< the plane the edge was given (its match may still be dropped as
                              ///< a weak run end or by a row rejector: see Workspace::matches())
  };
  /// The candidates of right edge `j` of row `v` of the frame `ws` last held (at most
  /// Workspace::kMaxCandidates, those with the smallest residuals); empty when it had none.
  std::vector<CandidateInfo> candidates(const Workspace& ws, int v, int j) const;

  /// Conflicts removed by enforceRowConstraints().
  struct RowConflicts {
    int shared = 0;  ///< a left edge claimed twice, or one plane on consecutive edges
    int order = 0;   ///< broke the ordering constraint C2
  };
  /// The per-row constraints match() applies to one row's matches `m[0..n)` (sorted by x_right):
  /// a left edge claimed by two right edges is trusted for neither; of two consecutive kept
  /// matches on the same light plane the one further from its prediction goes; and, with
  /// `ordering`, kept matches must increase in x_left as well (C2), else both of a crossing pair
  /// go. Survivors are moved to the front in order; returns their count. Public so that hand-made
  /// rows can test it; `drop` and `kept` are scratch buffers.
  static int enforceRowConstraints(EdgeMatch* m, int n, bool ordering, RowConflicts& counts, std::vector<char>& drop,
                                   std::vector<int>& kept);

 protected:
  /// One image per camera (ImageError otherwise), then match().
  void computeFrame(const StereoFrame& frame, StereoReconstructor::Workspace& ws) const override;

 private:
  using PlaneCoeffs = RectifiedLightPlane;
  struct Noise {
    double model2, bias2;  // model-error variance of a residual, spread of curve biases (px^2)
    double bias_center;    // median curve bias (a common calibration offset), px
    bool bias_test;
  };
  void candidatesOfRow(int v, Workspace& ws) const;
  /// Measures the common offset of the first pass's residuals (weighted with the provisional
  /// model variance `model2`) and removes it from every candidate, from the samples and from the
  /// curve biases when it passes StereoMoireParams' tests; returns it (px, 0 when not removed).
  double removeResidualOffset(Workspace& ws, double model2) const;
  /// Decides every curve (and split-off part) with the given noise model; returns the number
  /// of decided parts. With `estimate`, collects residuals and curve biases for the next pass.
  size_t assignOrders(Workspace& ws, const Noise& noise, bool estimate) const;
  void decideRun(Workspace& ws, const int* edges, int n, const Noise& noise, bool estimate, size_t& decided) const;
  /// Marks in ws.excl_ the parts of edges[0..n) that prefer another plane than `plane` by the
  /// margin (see the .cpp); they are not labelled with `plane`.
  /// With `real_only`, virtual candidates (past the left image's border) are no evidence.
  void markOutvoted(Workspace& ws, const int* edges, int n, int plane, const Noise& noise, bool real_only = false) const;
  /// Order propagation (Params::propagation_passes): proposals of one row, then their
  /// acceptance per curve; returns the number of curves decided.
  void proposeRow(int v, Workspace& ws, const Noise& noise) const;
  size_t acceptProposals(Workspace& ws, const Noise& noise) const;
  /// The region vote (StereoMoireParams::region_margin_fraction); returns the edges decided.
  size_t voteRegions(Workspace& ws, const Noise& noise) const;
  void pointsOfRow(int v, Workspace& ws) const;

  Params params_;
  StripeEdgeDetector detector_;
  std::vector<PlaneCoeffs> planes_[2];  // by image edge type: [0] falling, [1] rising
  int planes_outside_view_ = 0;         // the rig's planes left out (see the constructor)
  // Position of each plane in the merged sequence of both types, in the order a row crosses
  // them (rank_), and the plane at each position (by_rank_: type * 2^16 + index).
  std::vector<int> rank_[2];
  std::vector<int> by_rank_;
  double w_min_ = 0, w_max_ = 0;        // inverse depth range
  double w_max_above_ = 0;              // the next double above w_max_ (inclusive upper bound)
  double dcx_ = 0;                      // cx_R - cx_L
};

}  // namespace moire_pcl
