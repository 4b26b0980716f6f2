#pragma once
/// \file One Params and stats vocabulary for every stereo reconstruction method: what every
/// method takes (working range, cloud layout, edge detector, rectification, curve linking, the
/// intensity check) is `ReconstructionParams`; what only one method uses lives in its own struct
/// (`StereoMoireParams`, `StripeStereoParams`). A method's full Params is the common part plus
/// its own (StereoMoireReconstructor::Params, StripeStereoReconstructor::Params), and
/// StereoReconstructor::Params carries the common part once plus every method's own part, so
/// create() can pick the method from the rig.
#include "moire_pcl/fringe/phase_shift_decoder.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/reconstruction/edge_curves.h"

#include <cstddef>
#include <string>

namespace moire_pcl {

/// What every method takes.
struct ReconstructionParams {
  double min_depth_mm = 150.0;    ///< working range (z in the left frame)
  double max_depth_mm = 3000.0;
  /// Corresponding edges must agree in bright level and contrast within this ratio (the
  /// paper's intensity comparison; loosen it for cameras with unequal gains).
  double max_level_ratio = 1.5;
  EdgeCurveParams curves;         ///< linking of edges into curves across rows
  bool organized = true;          ///< organized W x H cloud (NaN holes) or only valid points
  std::string frame_id = "moire_left";
  StripeEdgeDetector::Params edges;
  StereoRectification::Params rectification;
  /// Throws ParameterError unless 0 < min_depth_mm < max_depth_mm, max_level_ratio >= 1 and the
  /// curve parameters are valid.
  void validate() const;
};

/// How stereo-moire turns a decided match into depth (see triangulation.h).
enum class DepthMode {
  Fused,      ///< the point on the light plane that best explains both cameras (default)
  Projector,  ///< right-camera ray intersected with the light plane
  Stereo,     ///< eq. (4), z = T f / d: the paper's own
};
std::string toString(DepthMode mode);
/// "fused" | "projector" | "stereo"; throws ParameterError otherwise.
DepthMode depthModeFromString(const std::string& s);

/// Stereo-moire (calibrated light planes) only.
struct StereoMoireParams {
  DepthMode depth = DepthMode::Fused;
  /// An edge supports a plane when its residual is within gate_sigmas of its uncertainty
  /// (noise and model error); beyond, it counts as much as no evidence (truncated Gaussian).
  double gate_sigmas = 4.0;
  /// Model error of a prediction, px: the frame's value is measured on its decided curves
  /// (residual spread beyond the edges' noise), at least `min_model_sigma_px` and at most
  /// `max_model_sigma_px` (a frame that seems to need more is not trusted with more).
  double min_model_sigma_px = 0.02;
  double max_model_sigma_px = 0.35;
  /// Calibration error of a real rig (the projector's pose or focal length a little off, the
  /// cameras' rectification) moves every prediction by about the same amount. With this on, that
  /// common offset is measured on the first pass's decided curves and removed from every residual
  /// before the orders are decided, when it is at least `min_residual_offset_px` and brings the
  /// frame's edges closer to their nearest light plane (Stats::residual_offset_px). Family seeds
  /// 41-100, the projector's rig-file pose yawed 0.1 deg from the one that rendered the images:
  /// median coverage 84.7 -> 89.9 %, 9.3 -> 4.8 % of the points wrong (docs/architecture.md,
  /// "Calibration error"). Smaller offsets are left alone: in none of the 300 quick family
  /// scenes, rendered and reconstructed with the same rig, does the offset reach 0.05 px.
  bool remove_residual_offset = true;
  double min_residual_offset_px = 0.05;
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
  /// A contiguous part of a curve that prefers another plane than the curve's by
  /// `min_margin_edges` and this fraction of its edges (in edges' worth of evidence) is not
  /// given the curve's plane but decided on its own (the part beyond a depth edge that an alias
  /// of its own plane makes fit the curve's); 0 disables. Applies to order propagation too.
  double segment_margin_fraction = 0.03;
  int min_curve_edges = 2;        ///< fewer supporting edges: left out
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
  /// Region vote, after the curve decisions and their propagation, for what stays ambiguous.
  /// Edges link into regions across the row (the next edge on the next light plane) and along
  /// their curves (one plane) where every candidate order of the one continues on the other,
  /// which fixes each edge's order relative to its region's; a link that contradicts the
  /// region's decided edges is dropped. Every candidate then votes for the region order it
  /// implies, with its evidence (the gate's cost less its residual cost). Where orders alias a
  /// period apart in the left image (short baselines, fine stripes) a curve cannot tell them
  /// apart, but over a region the alias's offset from its edges varies while the true order's
  /// stays within the noise. A region takes the best order when it beats the runner-up by
  /// `region_min_margin_edges` and `region_margin_fraction` of its undecided edges (in edges'
  /// worth) and agrees with its decided edges; an undecided part whose own evidence prefers
  /// another order (as markOutvoted measures it) is left out. 0 disables the vote.
  double region_min_margin_edges = 25;
  double region_margin_fraction = 0.03;
  /// Where the aliases lie a fraction of a sigma from the truth, a large region's evidence is a
  /// small share of its edges, but each alias then keeps its vernier as a constant mean residual:
  /// the `region_margin_fraction` share is waived when every order within it fails the
  /// curve-bias test (`curve_bias_sigmas`) and the best passes it.
  bool region_alias_bias_test = true;
  /// Where a right edge's window reaches past the left image's border, its true partner may lie
  /// there and an alias a period inside then fit alone: the left row's stripes are continued past
  /// the border by their last period, up to this many periods, as virtual edges that compete for
  /// the order like real ones and are never matched (only where the stripes run up to the
  /// border). 0 disables.
  int border_periods = 4;
  /// Throws ParameterError for values outside the documented domains.
  void validate() const;
};

/// Cameras-only stripe stereo only.
struct StripeStereoParams {
  /// More candidates than this left by the intensity and neighbourhood checks: ambiguous at once.
  int max_candidates = 8;
  /// Neighbourhood check: the `neighbourhood_edges` next edges of the row on either side of an
  /// edge should have same-type partners at the same distances from a candidate in the other
  /// image (within max(1 px, `neighbourhood_tolerance` x the distance)), and the candidate's own
  /// neighbours partners at the same distances from the edge (where those fall inside the image).
  /// A candidate scores the first count less the misses of the second; those scoring
  /// `neighbourhood_margin` or more below the best are dropped, once the best scores at least
  /// `neighbourhood_edges`. Random stripe widths and texture make the neighbourhood a code;
  /// periodic stripes score their aliases alike except where the pattern or a surface ends. On
  /// the random family (periodic stripes, 640x480 seeds 1-60) median coverage went from 36.9 % to
  /// 71.4 %, wrong median 1.80 -> 1.44 %, pooled 3.35 -> 3.34 %; seeds 61-120: 34.4 -> 56.8 %,
  /// 1.97 -> 1.33 %, 10.4 -> 8.9 %. 0 disables it.
  int neighbourhood_edges = 3;
  double neighbourhood_tolerance = 0.15;
  int neighbourhood_margin = 2;
  /// Lone candidates: where an edge's window holds one candidate and this image's row has no
  /// other edge of its type within the window's width either side (the window cannot hold an
  /// alias of this stripe), the pair is taken when the curve stages leave the edge open and the
  /// zero-mean normalised cross-correlation of the rectified images around the two edges reaches
  /// `appearance_lone_ncc` over each half of the window (the columns up to
  /// `appearance_half_width` to the left, and to the right, of the edges; rows within
  /// `appearance_half_height`), both ways. A hidden partner (occlusion) leaves an unrelated
  /// edge alone in the window: the two images then differ on one side at least. The edge's
  /// contrast must be `appearance_lone_contrast` times the detector's `min_contrast_gl`: an
  /// alias is as strong as the edge, and near the floor it goes undetected, so the row only
  /// looks free of repeats (300 quick family scenes: 280 of 775 lone pairs wrong without it, 56
  /// of 297 with it, 34 of those one bright box's silhouette matched in both views). Such pairs
  /// are decided per edge, feed no curve decision and pass neither the weak-end rule nor the
  /// region test (rules about curves and regions). 0 half width disables it; the window is at
  /// most 129 x 33 px (half width 64, half height 16).
  int appearance_half_width = 20;
  int appearance_half_height = 5;
  double appearance_lone_ncc = 0.8;
  double appearance_lone_contrast = 2.0;
  /// A right curve takes a left curve when it beats the runner-up (another left curve, or
  /// none) by this many rows and by `margin_fraction` of its supporting rows. Periodic stripes
  /// make near-ties common; on the random family (seeds 1-30) 0.15 gave 51.6 % coverage with
  /// 9.2 % of the points wrong, 0.5 gives 35.5 % with 3.5 % wrong.
  double min_margin_edges = 2.0;
  double margin_fraction = 0.5;
  /// Propagation along rows: a curve takes the left curve its rows were paired with when at
  /// least this many rows and this share of its votes agree.
  int min_votes = 3;
  double min_vote_share = 0.8;
  int propagation_passes = 4;
  /// Region test, after the curve decisions and their propagation: pairs form regions where the
  /// disparity is continuous (it changes by less than `region_link_fraction` of the local left
  /// stripe period from one pair to the next, along the curve or across the row). The region
  /// shifted by one or two stripe periods in the left image (the same edge type one or two
  /// stripes over) keeps the pairs that stay candidates and meet no pair of another region.
  /// Periodic stripes repeat, so only where a surface ends does the truth explain more than its
  /// aliases: about one edge per row at each end. A region whose best shifted copy keeps all but
  /// fewer than `min_margin_edges` and `region_margin_per_row` pairs per row it spans is left out
  /// (0 disables the test). On the random family (640x480, seeds 1-60) it took the pooled share
  /// of wrong points from 7.3 % to 3.4 % and the median scene's from 2.35 % to 1.80 %, for 7 % of
  /// the points (seeds 61-120: 14.2 % to 10.4 % pooled).
  double region_link_fraction = 0.25;
  double region_margin_per_row = 0.25;
  /// Region links also need the two right edges alike: bright level and contrast within this
  /// ratio or, when the frame's links spread wider (textured surfaces, real projectors), within
  /// the `region_link_level_quantile` of that ratio over the frame's links. An alias can continue
  /// a surface's disparity across a depth edge, and the region test then weighs the joined
  /// surfaces as one (family seed 117: a background wall two periods off, joined to a plane, its
  /// whole height wrong). 0 disables the condition (otherwise >= 1).
  double region_link_level_ratio = 1.25;
  /// In [0, 1]: the share of the frame's links whose ratio the limit must admit; at most the
  /// remaining share is cut (with 0.99, nothing in a frame of fewer than 100 links). 0 leaves
  /// `region_link_level_ratio` alone, 1 admits every link.
  double region_link_level_quantile = 0.99;
  /// Throws ParameterError for values outside the documented domains (max_candidates up to
  /// `max_candidates_limit`).
  void validate(int max_candidates_limit) const;
};

/// N-step phase shifting with the fringe order resolved by stereo (PhaseStereoReconstructor).
struct PhaseStereoParams {
  DepthMode depth = DepthMode::Fused;
  PhaseShiftDecoder::Params decoder;
  /// A candidate order supports a pixel when the other image's phase at its prediction is
  /// within gate_sigmas of the pair's phase uncertainty (noise of both pixels and a model
  /// error of `model_sigma_rad`: calibration, blur across the fringe, sampling); beyond, it
  /// counts as much as no evidence (truncated Gaussian).
  double gate_sigmas = 4.0;
  double model_sigma_rad = 0.03;
  /// Phase regions (the same fringe order up to the unwrapped count): neighbours join when their
  /// phase step is below `max_phase_step_rad` and differs from the step before it by less than
  /// `max_phase_curvature_rad` (a surface is smooth where its phase is locally linear; a depth
  /// or shadow edge breaks the line).
  double max_phase_step_rad = 1.2;
  double max_phase_curvature_rad = 0.35;
  int min_region_px = 40;        ///< smaller regions are left out
  /// The pixels a decided region's order explains must form linked pieces of at least this many
  /// pixels; smaller pieces are decided again. An order fits a pixel of another surface by chance
  /// (a few percent of them pass the gate), scattered; a surface it truly explains is connected.
  int min_piece_px = 40;
  /// Each linked piece must also prefer the region's order by the margin below, on its own
  /// evidence; a piece that does not is decided again.
  bool piece_margin = true;
  /// A region takes its best order when the runner-up's residuals are larger by at least
  /// `margin_chi2_per_px` (chi-square, per scored pixel on average) and `min_margin_chi2` in
  /// all, and the best explains at least `min_support_fraction` of the scored pixels (an order
  /// no one explains is none).
  double margin_chi2_per_px = 0.5;
  double min_margin_chi2 = 25.0;
  double min_support_fraction = 0.3;
  /// At most this many pixels of a region are scored (evenly spread); the decided order is then
  /// checked at every pixel.
  int max_scored_px = 3000;
  /// A pixel of a decided region keeps its order only when its own check could reject the next
  /// order: the right phase moves between the two orders' predictions by at least this many
  /// gates (gate_sigmas of its sigma).
  double order_separation_gates = 0.5;
  /// Pixels a decided region does not explain form new regions, decided again, this often.
  int passes = 3;
  bool enforce_ordering = true;  ///< C2/C3 along rows: a pixel that maps behind a nearer one is occluded
  /// Leave out pixels beside a phase discontinuity (they mix two surfaces; see the .cpp).
  /// A pixel whose fringe contrast B / A is below this fraction of its neighbours' (two pixels
  /// away) sees two surfaces and is left out (0 disables).
  double mixed_contrast_ratio = 0.8;
  bool drop_boundary_px = true;
  /// Throws ParameterError for values outside the documented domains.
  void validate() const;
};

/// What happened to the edges of one frame, in every method; each method's Stats adds its own
/// reasons for leaving edges out.
struct ReconstructionStats {
  std::size_t left_edges = 0, right_edges = 0;
  std::size_t matched = 0;     ///< points produced
  std::size_t ambiguous = 0;   ///< candidates, but the evidence does not decide among them
};

}  // namespace moire_pcl
