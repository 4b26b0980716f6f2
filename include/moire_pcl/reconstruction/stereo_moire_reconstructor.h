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
/// 4. Rejectors per row: uniqueness, one plane not twice in a row, ordering (C2); an edge seen by
///    one camera only finds no evidence (C3, occlusion).
///
/// On a row-aligned rig both the predicted left position and the inverse depth are affine in
/// (x_R, v) for each plane, so a candidate costs two multiply-adds; nothing per frame is
/// allocated once the workspace has seen one frame of the size.
///
/// Depth, per match (DepthMode):
///   - Stereo:    eq. (4), z = T f / (x_L - x_R): the paper's own, limited by the 13 mm baseline;
///   - Projector: right-camera ray intersected with the light plane (the paper's candidate point);
///   - Fused:     the point on the light plane that best explains both camera observations,
///                weighted by their uncertainties (least squares over the three rays; default).
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/reconstruction/edge_curves.h"
#include "moire_pcl/reconstruction/edge_match.h"

#include <pcl/point_cloud.h>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace moire_pcl {

enum class DepthMode { Fused, Projector, Stereo };
std::string toString(DepthMode mode);
/// "fused" | "projector" | "stereo"; throws ParameterError otherwise.
DepthMode depthModeFromString(const std::string& s);

/// What happened to the edges of one frame.
struct ReconstructionStats {
  size_t left_edges = 0, right_edges = 0;
  size_t matched = 0;          ///< points produced
  size_t ambiguous = 0;        ///< on a curve whose best plane does not win by the margin
  size_t unconfirmed = 0;      ///< candidates in range, but no plane explains the edge or its curve
  size_t out_of_range = 0;     ///< no candidate inside the working range and the left image
  size_t order_conflicts = 0;  ///< matches dropped by the ordering constraint (C2)
  size_t shared_conflicts = 0; ///< dropped: two right edges claimed one left edge or one plane
  size_t biased_curves = 0;    ///< edges left out because their curve's mean residual is off its plane
  size_t curves = 0;           ///< right-image edge curves of two or more edges
  size_t decided_curves = 0;   ///< of those (and of their split-off parts), given a plane
  float noise_left_gl = 0, noise_right_gl = 0;  ///< measured image noise
  float model_sigma_px = 0;    ///< measured model error of a left-edge prediction (beyond noise)
  float curve_bias_sigma_px = 0;  ///< measured spread of curve mean residuals on decided curves
};

class StereoMoireReconstructor {
 public:
  struct Params {
    DepthMode depth = DepthMode::Fused;
    double min_depth_mm = 150.0;    ///< working range (z in the left frame)
    double max_depth_mm = 3000.0;
    /// An edge supports a plane when its residual is within gate_sigmas of its uncertainty
    /// (noise and model error); beyond, it counts as much as no evidence (truncated Gaussian).
    double gate_sigmas = 4.0;
    /// Model error of a prediction, px: the frame's value is measured on its decided curves
    /// (residual spread beyond the edges' noise), at least `min_model_sigma_px` and at most
    /// `max_model_sigma_px` (a frame that seems to need more is not trusted with more).
    double min_model_sigma_px = 0.02;
    double max_model_sigma_px = 0.35;
    /// Candidate evidence: the nearest left edge within this many px of the prediction.
    double max_residual_px = 1.5;
    /// A curve takes its best plane only when it beats the runner-up by at least this many
    /// edges' worth of evidence, and by `margin_fraction` of the edges supporting it.
    double min_margin_edges = 2.0;
    double margin_fraction = 0.15;
    /// When the runner-up has evidence on at least this fraction of the winner's edges, the
    /// winner must beat it by the same margin on those common edges alone (an alias pair that
    /// fits alike wherever both are seen is ambiguous); above 1 disables the test.
    double paired_support_fraction = 0.5;
    int min_curve_edges = 2;        ///< fewer supporting edges: left out
    EdgeCurveParams curves;         ///< linking of right edges into curves across rows
    /// Corresponding edges must agree in bright level and contrast within this ratio (the
    /// paper's intensity comparison; loosen it for cameras with unequal gains).
    double max_level_ratio = 1.5;
    bool enforce_ordering = true;   ///< constraint C2
    /// A curve is not a light-plane edge (a shadow or silhouette edge near a plane) when its
    /// mean residual is `curve_bias_sigmas` beyond the frame's measured spread of curve biases
    /// (and its own standard error) and exceeds `max_curve_bias_fraction` of the distance to the
    /// next fringe order (a smaller offset changes the depth by less than that fraction of an
    /// order); 0 disables the test.
    double curve_bias_sigmas = 4.0;
    double max_curve_bias_fraction = 0.02;
    /// Highest accepted chance that an edge which is not a light-plane edge passes the bias test
    /// (2 curve_bias_sigmas sigma_c / order spacing); where fringe orders lie closer than that
    /// in the left image (short baselines), curves are ambiguous.
    double max_false_plane_rate = 0.25;
    /// Order propagation along rows: between two decided edges of a row whose light planes are
    /// as many stripe edges apart as the row has edges between them (one continuous surface),
    /// each undecided edge is proposed the plane its position in that sequence names, if the
    /// plane explains it. A curve takes the plane that at least `min_votes` of its edges and
    /// `min_vote_share` of its proposals agree on; newly decided curves are anchors for the
    /// next of `propagation_passes` passes (0 disables).
    int min_votes = 3;
    double min_vote_share = 0.8;
    int propagation_passes = 4;
    bool organized = true;          ///< organized W x H cloud (NaN holes) or only valid points
    std::string frame_id = "moire_left";
    StripeEdgeDetector::Params edges;
    StereoRectification::Params rectification;
  };

  /// Buffers of one reconstruction stream. Keep one per thread and pass it to every call; its
  /// contents after a call are that frame's edges, matches and statistics.
  class Workspace {
   public:
    const StripeEdges& leftEdges() const { return left_edges_; }
    const StripeEdges& rightEdges() const { return right_edges_; }
    const std::vector<EdgeMatch>& matches() const { return matches_; }
    const ReconstructionStats& stats() const { return stats_; }
    /// Rectified images of the last frame (the inputs themselves on a row-aligned rig).
    const cv::Mat& rectifiedLeft() const { return left_; }
    const cv::Mat& rectifiedRight() const { return right_; }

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
    static constexpr int kMaxCandidates = 6;
    cv::Mat left_, right_;
    StripeEdges left_edges_, right_edges_;
    // Per right edge (row * capacity + index):
    std::vector<Candidate> cands_;  // x kMaxCandidates
    std::vector<unsigned char> ncand_;
    EdgeCurves curves_;             // right-image edge curves
    std::vector<signed char> label_;  // chosen candidate slot, -1 none
    std::vector<unsigned char> fate_; // why an edge has no label (statistics)
    std::vector<int> chain_;        // scratch: one curve's edges
    struct LabelScore {
      int plane, n;
      double gain, sw, swr, spacing;
    };
    std::vector<LabelScore> scores_;
    std::vector<float> est_r2_, est_s2_, est_bias_, est_se2_;  // model-error estimation
    std::vector<signed char> proposal_;  // propagation: proposed candidate slot, -1 none
    struct Vote {
      int plane, n;
    };
    std::vector<Vote> votes_;
    std::vector<EdgeMatch> row_matches_;  // rows x capacity
    std::vector<int> row_count_;
    std::vector<EdgeMatch> matches_;
    ReconstructionStats stats_;
    std::vector<char> drop_;  // row constraints
    std::vector<int> kept_;
    double model2_ = 0;  // the frame's measured model-error variance
  };

  /// Precomputes everything the rig fixes (rectification, per-plane coefficients).
  /// Throws RigError when the rig has no light planes (cameras only, or a sinusoid pattern) or a
  /// plane is unusable, ParameterError for bad parameters.
  explicit StereoMoireReconstructor(const StereoMoireRig& rig);
  StereoMoireReconstructor(const StereoMoireRig& rig, const Params& params);

  const StereoMoireRig& rig() const { return rig_; }
  const Params& params() const { return params_; }
  const StereoRectification& rectification() const { return rect_; }
  /// Size of the organized output (the rectified left image).
  cv::Size outputSize() const { return rect_.imageSize(); }

  /// Edges, correspondences and 3D points of one frame, into `ws` (const and re-entrant: use one
  /// workspace per thread). Images: CV_8UC1 or CV_16UC1 of the rig's size (see io/image_io.h
  /// for loading and conversion). Throws ImageError on a mismatch.
  void match(const cv::Mat& left, const cv::Mat& right, Workspace& ws) const;

  /// Full reconstruction into a PCL cloud (metres; organized on the rectified left image grid,
  /// NaN where there is no point, is_dense = false; header stamp/seq/frame_id and sensor pose
  /// from the frame). The frame holds one image per camera (ImageError otherwise). Instantiated for pcl::PointXYZ and pcl::PointXYZI (intensity = the left
  /// edge's bright level).
  template <typename PointT>
  void reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const;
  /// Convenience form that allocates its own workspace (not for the hot path).
  template <typename PointT>
  typename pcl::PointCloud<PointT>::Ptr reconstruct(const StereoFrame& frame, ReconstructionStats* stats = nullptr) const;

  /// Writes the workspace's matches into a cloud (the second half of reconstruct()).
  template <typename PointT>
  void toCloud(const Workspace& ws, pcl::PointCloud<PointT>& cloud) const;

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

 private:
  struct PlaneCoeffs {
    double a, b;        // p_R(v) = a + b v : right-image column of the plane at w = 0
    double qL, qR;      // x_L = p_L + qL w, x_R = p_R + qR w (w = 1/z), p_L = p_R - dcx
    double inv_qR;
    double nx, ny, nz, d;  // rectified plane
    int index;
  };
  struct Noise {
    double model2, bias2;  // model-error variance of a residual, spread of curve biases (px^2)
    double bias_center;    // median curve bias (a common calibration offset), px
    bool bias_test;
  };
  void candidatesOfRow(int v, Workspace& ws) const;
  /// Decides every curve (and split-off part) with the given noise model; returns the number
  /// of decided parts. With `estimate`, collects residuals and curve biases for the next pass.
  size_t assignOrders(Workspace& ws, const Noise& noise, bool estimate) const;
  void decideRun(Workspace& ws, const int* edges, int n, const Noise& noise, bool estimate, size_t& decided) const;
  /// Order propagation (Params::propagation_passes): proposals of one row, then their
  /// acceptance per curve; returns the number of curves decided.
  void proposeRow(int v, Workspace& ws, const Noise& noise) const;
  size_t acceptProposals(Workspace& ws, const Noise& noise) const;
  void pointsOfRow(int v, Workspace& ws) const;

  StereoMoireRig rig_;
  Params params_;
  StripeEdgeDetector detector_;
  StereoRectification rect_;
  std::vector<PlaneCoeffs> planes_[2];  // by image edge type: [0] falling, [1] rising
  // Position of each plane in the merged sequence of both types, in the order a row crosses
  // them (rank_), and the plane at each position (by_rank_: type * 2^16 + index).
  std::vector<int> rank_[2];
  std::vector<int> by_rank_;
  double w_min_ = 0, w_max_ = 0;        // inverse depth range
  double w_max_above_ = 0;              // the next double above w_max_ (inclusive upper bound)
  double dcx_ = 0;                      // cx_R - cx_L
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/reconstruction/impl/stereo_moire_reconstructor.hpp"
#endif
