#pragma once
/// \file Cameras-only stripe stereo: a rig whose projector is not calibrated (or a projector that
/// cannot be modelled). Correspondence uses what the two images alone give, decided per stripe:
///   1. candidates: for each right edge, the left edges of the same type and brightness inside
///      the disparity window of the working range (stripes repeat, so a window wider than one
///      period holds several), thinned by the neighbourhood check (the row's next edges at the
///      same distances);
///   2. curves: both images' edges are linked across rows (one linker, edge_curves.h), so a
///      candidate names a left *curve*;
///   3. curve to curve: a right curve takes the left curve that explains most of its rows, less
///      the rows the left curve has on its own (the true partner starts and ends where it does,
///      at object and shadow boundaries; a row where the right image has the stripe, broken into
///      another piece, is not its own), when it wins by a clear margin; parts it does not
///      explain are split off and decided again;
///   4. propagation along rows: between two decided pairs of a row, undecided edges whose type
///      sequence is the same in both images are paired in order (C2, no occlusion between
///      them); a curve whose rows agree on one left curve takes it. Repeated while it decides
///      more;
///   5. lone candidates: an edge still open whose window holds one candidate and cannot hold an
///      alias (no same-type edge of its row within the window's width), takes it when the images
///      around the two edges agree on both sides and the candidate's own check chooses it back
///      (per edge, after the curve stages, which they do not feed);
///   6. rejectors: a left edge claimed twice is trusted for neither, and order is kept (C2).
/// What stays ambiguous is left out and counted, never guessed. Depth is eq. (4), z = T f / d
/// (triangulation.h).
///
/// One of the methods behind StereoReconstructor (stereo_reconstructor.h): create() picks it for
/// a rig without light planes; construct it directly to force it on any rig (the projector
/// model is then ignored).
#include "moire_pcl/reconstruction/edge_curves.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include <memory>
#include <string>
#include <vector>

namespace moire_pcl {

class StripeStereoReconstructor : public StereoReconstructor {
 public:
  /// The common params and stripe stereo's own (reconstruction_params.h).
  struct Params : ReconstructionParams, StripeStereoParams {
    Params() = default;
    Params(const ReconstructionParams& common, const StripeStereoParams& own)
        : ReconstructionParams(common), StripeStereoParams(own) {}
    /// Both parts' checks (ParameterError).
    void validate() const;
  };

  struct Stats : ReconstructionStats {
    size_t no_candidate = 0;   ///< nothing of the same type in the window
    size_t conflicts = 0;      ///< dropped by uniqueness or ordering
    size_t weak_ends = 0;      ///< left out as weak run ends (EdgeCurveParams::min_end_slope_ratio)
  };

  /// One direction of the matching (edges of one image looking for partners in the other).
  struct Side {
    const StripeEdges* from = nullptr;
    const StripeEdges* to = nullptr;
    const EdgeCurves* from_curves = nullptr;
    const EdgeCurves* to_curves = nullptr;
    double lo = 0, hi = 0;            // partner window: x_to - x_from in [lo, hi]
    std::vector<int> cands;           // per edge x Workspace::kMax partner indices
    std::vector<int> ncand;           // -1: more than max_candidates
    std::vector<int> partner;         // partner index, -1 none
    std::vector<int> proposal;        // propagation: proposed partner, -1 none
    std::vector<int> lone;            // the lone candidate, where the window holds no alias; -1 none
    std::vector<unsigned char> fate;
    std::vector<int> from_first_row, from_last_row;  // per curve of this image: its row span
    std::vector<int> to_len;                         // edges per curve of the other image
    void setup(const StripeEdges& from, const StripeEdges& to, const EdgeCurves& from_curves,
               const EdgeCurves& to_curves, double lo_px, double hi_px);
  };

  class Workspace : public StereoReconstructor::Workspace {
   public:
    const Stats& stats() const override { return stats_; }

   private:
    friend class StripeStereoReconstructor;
    static constexpr int kMax = 16;
    EdgeCurves left_curves_, right_curves_;
    Side side_[2];  // [0] right edges looking for left partners, [1] the reverse
    std::vector<int> chain_;
    struct Vote {
      int curve, n;
      int anchor = -1;  // one edge of the curve (flat index)
      int own = 0;      // rows the curve has on its own (ownRows)
      int pairs_begin = 0;  // its pairs in run_pairs_ (n of them)
    };
    std::vector<Vote> votes_;
    struct RunPair {
      int curve, row, to;  // the other image's curve and edge (flat index) a run's edge pairs with
      float d;             // x_to - x_from
    };
    std::vector<RunPair> run_pairs_;  // decideRun: the run's candidate pairs
    struct Track {
      int n, last_row;
      float last_d;
    };
    std::vector<Track> tracks_;
    std::vector<int> track_of_;
    std::vector<EdgeMatch> row_matches_;
    std::vector<int> region_, region_slot_, region_score_, claim_;  // checkRegions
    struct RegionLink {
      int a, b;     // two paired right edges with continuous disparity
      float ratio;  // their bright levels' or contrasts' ratio, the larger
    };
    std::vector<RegionLink> region_links_;
    std::vector<float> region_level_ratios_;
    struct Paired {
      int e, row;
    };
    std::vector<Paired> paired_;
    std::vector<unsigned char> weak_;  // per right edge: a weak run end (markWeakEnds)
    std::vector<int> row_count_;
    std::vector<Stats> row_stats_;
    Stats stats_;
  };

  /// Uses the rig's cameras only (any projector model is ignored). Throws RigError / ParameterError.
  explicit StripeStereoReconstructor(const StereoMoireRig& rig);
  StripeStereoReconstructor(const StereoMoireRig& rig, const Params& params);

  const Params& params() const { return params_; }
  const ReconstructionParams& reconstructionParams() const override { return params_; }
  std::unique_ptr<StereoReconstructor::Workspace> createWorkspace() const override {
    return std::make_unique<Workspace>();
  }
  /// "stripe stereo (eq. 4 depth)".
  std::string methodName() const override;
  std::string summary(const StereoReconstructor::Workspace& ws) const override;
  /// "disparity window [lo, hi] px".
  std::string searchSummary() const override;
  /// Disparity window (x_L - x_R, pixels, rectified) of the working range.
  double minDisparity() const { return d_min_; }
  double maxDisparity() const { return d_max_; }

  /// Edges, correspondences and 3D points of one image pair, into `ws` (see
  /// StereoMoireReconstructor::match).
  void match(const cv::Mat& left, const cv::Mat& right, Workspace& ws) const;

 protected:
  /// One image per camera (ImageError otherwise), then match().
  void computeFrame(const StereoFrame& frame, StereoReconstructor::Workspace& ws) const override;

 private:
  /// Edge `to` of the other image can be the partner of `from` as far as the edges themselves
  /// tell: the same type, alike in contrast and brightness (max_level_ratio). The window is the
  /// caller's.
  bool isAlike(const StripeEdge& from, const StripeEdge& to) const;
  void candidatesOfRow(int v, Side& side) const;
  /// Curve-to-curve decisions over every curve's undecided edges; returns the decided count.
  size_t decideCurves(Side& side, Workspace& ws) const;
  void decideRun(Side& side, Workspace& ws, const int* edges, int n, size_t& decided) const;
  /// Rows of the other image's curve `x` where this image has no edge of its type at the
  /// position the run's nearest pair with it predicts, or only one of a curve beside the run's
  /// (`run_curve`) over the same rows (decideRun).
  int ownRows(const Side& side, const Workspace& ws, const Workspace::Vote& x, int run_curve) const;
  void proposeRow(int v, Workspace& ws) const;
  size_t acceptProposals(Workspace& ws) const;
  /// The region test (StripeStereoParams::region_margin_per_row); returns the pairs left out.
  size_t checkRegions(Workspace& ws) const;
  /// Marks the right edges of row v whose pair is a weak end of its run along the right curve.
  void markWeakEnds(int v, Workspace& ws) const;
  /// Takes the lone candidates of row v's open right edges that the images around them confirm
  /// (StripeStereoParams::appearance_lone_ncc).
  void confirmLoneCandidates(int v, Workspace& ws) const;
  void finishRow(int v, Workspace& ws) const;

  Params params_;
  double d_min_ = 0, d_max_ = 0;
};

}  // namespace moire_pcl
