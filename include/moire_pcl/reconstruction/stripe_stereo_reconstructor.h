#pragma once
/// \file Cameras-only stripe stereo: a rig whose projector is not calibrated (or a projector that
/// cannot be modelled). Correspondence uses what the two images alone give, decided per stripe:
///   1. candidates: for each right edge, the left edges of the same type and brightness inside
///      the disparity window of the working range (stripes repeat, so a window wider than one
///      period holds several);
///   2. curves: both images' edges are linked across rows (one linker, edge_curves.h), so a
///      candidate names a left *curve*;
///   3. curve to curve: a right curve takes the left curve that explains most of its rows, less
///      the rows the left curve has on its own (the true partner starts and ends where it does,
///      at object and shadow boundaries), when it wins by a clear margin; parts it does not
///      explain are split off and decided again;
///   4. propagation along rows: between two decided pairs of a row, undecided edges whose type
///      sequence is the same in both images are paired in order (C2, no occlusion between
///      them); a curve whose rows agree on one left curve takes it. Repeated while it decides
///      more;
///   5. rejectors: a left edge claimed twice is trusted for neither, and order is kept (C2).
/// What stays ambiguous is left out and counted, never guessed. Depth is eq. (4), z = T f / d.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/reconstruction/edge_curves.h"
#include "moire_pcl/reconstruction/edge_match.h"

#include <pcl/point_cloud.h>

#include <string>
#include <vector>

namespace moire_pcl {

class StripeStereoReconstructor {
 public:
  struct Params {
    double min_depth_mm = 150.0;   ///< working range, gives the disparity window
    double max_depth_mm = 3000.0;
    double max_level_ratio = 1.5;  ///< bright level and contrast of partners agree within this
    int max_candidates = 8;        ///< more same-type candidates than this: ambiguous at once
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
    EdgeCurveParams curves;        ///< linking of both images' edges
    bool organized = true;
    std::string frame_id = "moire_left";
    StripeEdgeDetector::Params edges;
    StereoRectification::Params rectification;
  };

  struct Stats {
    size_t left_edges = 0, right_edges = 0, matched = 0;
    size_t ambiguous = 0;      ///< candidates, but neither its curve nor its row decides among them
    size_t no_candidate = 0;   ///< nothing of the same type in the window
    size_t conflicts = 0;      ///< dropped by uniqueness or ordering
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
    std::vector<unsigned char> fate;
    std::vector<int> to_len;          // edges per curve of the other image
    void setup(const StripeEdges& from, const StripeEdges& to, const EdgeCurves& from_curves,
               const EdgeCurves& to_curves, double lo_px, double hi_px);
  };

  class Workspace {
   public:
    const StripeEdges& leftEdges() const { return left_edges_; }
    const StripeEdges& rightEdges() const { return right_edges_; }
    const std::vector<EdgeMatch>& matches() const { return matches_; }
    const Stats& stats() const { return stats_; }

   private:
    friend class StripeStereoReconstructor;
    static constexpr int kMax = 16;
    cv::Mat left_, right_;
    StripeEdges left_edges_, right_edges_;
    EdgeCurves left_curves_, right_curves_;
    Side side_[2];  // [0] right edges looking for left partners, [1] the reverse
    std::vector<int> chain_;
    struct Vote {
      int curve, n;
    };
    std::vector<Vote> votes_;
    struct Track {
      int n, last_row;
      float last_d;
    };
    std::vector<Track> tracks_;
    std::vector<int> track_of_;
    std::vector<EdgeMatch> row_matches_;
    std::vector<int> row_count_;
    std::vector<Stats> row_stats_;
    std::vector<EdgeMatch> matches_;
    Stats stats_;
  };

  /// Uses the rig's cameras only (any projector model is ignored). Throws RigError / ParameterError.
  explicit StripeStereoReconstructor(const StereoMoireRig& rig);
  StripeStereoReconstructor(const StereoMoireRig& rig, const Params& params);

  const Params& params() const { return params_; }
  const StereoRectification& rectification() const { return rect_; }
  cv::Size outputSize() const { return rect_.imageSize(); }
  /// Disparity window (x_L - x_R, pixels, rectified) of the working range.
  double minDisparity() const { return d_min_; }
  double maxDisparity() const { return d_max_; }

  void match(const cv::Mat& left, const cv::Mat& right, Workspace& ws) const;
  /// Instantiated for pcl::PointXYZ and pcl::PointXYZI (see StereoMoireReconstructor).
  template <typename PointT>
  void reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const;

 private:
  void candidatesOfRow(int v, Side& side) const;
  /// Curve-to-curve decisions over every curve's undecided edges; returns the decided count.
  size_t decideCurves(Side& side, Workspace& ws) const;
  void decideRun(Side& side, Workspace& ws, const int* edges, int n, size_t& decided) const;
  void proposeRow(int v, Workspace& ws) const;
  size_t acceptProposals(Workspace& ws) const;
  void finishRow(int v, Workspace& ws) const;

  StereoMoireRig rig_;
  Params params_;
  StereoRectification rect_;
  double d_min_ = 0, d_max_ = 0, dcx_ = 0;
};

}  // namespace moire_pcl
