#pragma once
/// \file The seed paper's stereo-moire reconstruction (Section III.C), made exact and fast.
///
/// For every stripe edge in the right image (row v, sub-pixel x_R, type rising/falling) the
/// camera ray is intersected with every projector light plane of the same edge type (the
/// candidates A, B, C, ... of the paper). Each candidate is projected into the left image with
/// the left projection matrix M_L; candidates outside the working range (C1: positive disparity)
/// or outside the left image are dropped; a candidate is *confirmed* when the left image has an
/// edge of the same type at the projected position, within a tolerance derived from the two
/// edges' measured position uncertainty. One confirmed candidate gives a match; more than one
/// makes the edge ambiguous (left out and counted, never guessed). Matches of a row must keep
/// their order in both images (C2); an edge seen by one camera only simply finds no
/// confirmation (C3, occlusion).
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
  size_t ambiguous = 0;        ///< more than one candidate confirmed, or the gate too wide to tell orders apart
  size_t unconfirmed = 0;      ///< candidates in range, none confirmed by the left image
  size_t out_of_range = 0;     ///< no candidate inside the working range and the left image
  size_t order_conflicts = 0;  ///< matches dropped by the ordering constraint (C2)
  size_t shared_conflicts = 0; ///< dropped: two right edges claimed one left edge or one plane
  size_t biased_curves = 0;    ///< matches dropped because their edge curve is off its plane
  float noise_left_gl = 0, noise_right_gl = 0;  ///< measured image noise
};

class StereoMoireReconstructor {
 public:
  struct Params {
    DepthMode depth = DepthMode::Fused;
    double min_depth_mm = 150.0;    ///< working range (z in the left frame)
    double max_depth_mm = 3000.0;
    double gate_sigmas = 4.0;       ///< confirm when |residual| <= gate_sigmas * sigma(residual)
    double min_tolerance_px = 0.05; ///< floor of the gate (calibration and model error)
    double max_tolerance_px = 1.0;  ///< edges needing a wider gate are too uncertain to use
    /// A match is ambiguous when its gate exceeds this fraction of the distance to the
    /// neighbouring same-type candidate (the next fringe order) in the left image.
    double max_gate_fraction = 0.3;
    /// Corresponding edges must agree in bright level and contrast within this ratio (the
    /// paper's intensity comparison; loosen it for cameras with unequal gains).
    double max_level_ratio = 1.5;
    bool enforce_ordering = true;   ///< constraint C2
    /// Edge curves (a plane's matches linked across rows) whose mean residual exceeds this
    /// fraction of the distance to the next fringe order (and `min_curve_bias_px`), and is
    /// `curve_bias_sigmas` standard errors from zero, are not light-plane edges (shadow and
    /// occlusion boundaries near a plane) and are dropped; 0 disables the test.
    double max_curve_bias_fraction = 0.035;
    double min_curve_bias_px = 0.03;
    double curve_bias_sigmas = 5.0;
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
    struct RowCounts {
      int ambiguous, unconfirmed, out_of_range;
    };
    cv::Mat left_, right_;
    StripeEdges left_edges_, right_edges_;
    std::vector<EdgeMatch> row_matches_;  // rows x capacity
    std::vector<int> row_count_;
    std::vector<RowCounts> row_stats_;
    std::vector<EdgeMatch> matches_;
    ReconstructionStats stats_;
    std::vector<char> drop_;  // row constraints
    std::vector<int> kept_;
    struct Curve {
      int n;
      double sum_r, sum_s2, sum_spacing;
    };
    struct OpenCurve {
      int row;
      float x;
      int curve;
    };
    static constexpr int kOpenCurves = 4;
    std::vector<OpenCurve> open_;  // planes x kOpenCurves
    std::vector<int> curve_of_;
    std::vector<Curve> curves_;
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
  void matchRow(int v, Workspace& ws) const;
  size_t rejectBiasedCurves(Workspace& ws) const;

  StereoMoireRig rig_;
  Params params_;
  StripeEdgeDetector detector_;
  StereoRectification rect_;
  std::vector<PlaneCoeffs> planes_[2];  // by image edge type: [0] falling, [1] rising
  double w_min_ = 0, w_max_ = 0;        // inverse depth range
  double w_max_above_ = 0;              // the next double above w_max_ (inclusive upper bound)
  double dcx_ = 0;                      // cx_R - cx_L
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/reconstruction/impl/stereo_moire_reconstructor.hpp"
#endif
