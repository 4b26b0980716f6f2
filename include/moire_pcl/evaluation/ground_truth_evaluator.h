#pragma once
/// \file Compares reconstructed edges with the virtual rig's ground truth: depth error along the
/// line of sight, fringe-order errors, and coverage of the edges both cameras see lit.
#include "moire_pcl/geometry/rectification.h"
#include "moire_pcl/reconstruction/edge_match.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <limits>
#include <optional>
#include <set>
#include <vector>

namespace moire_pcl {

/// Truth for one reconstructed point. The error is the distance to the nearest true surface
/// (what a comparison with the object's CAD model gives); at occlusion boundaries the pixel ray
/// through a correct point may graze past the object, so a per-pixel depth difference would
/// blame the point for the background behind it.
struct PointTruth {
  double distance_mm = 0;      ///< distance to the nearest true surface
  int surface = -1;            ///< that surface's id
  double depth_error_mm = std::numeric_limits<double>::quiet_NaN();  ///< z - true z along the
                               ///< point's left pixel ray (NaN when the ray escapes)
  double column_error_px = std::numeric_limits<double>::quiet_NaN();  ///< projector column of
                               ///< the nearest surface point minus the matched plane's
};

struct AccuracyReport {
  size_t points = 0;          ///< points evaluated (nearest surface in the filter)
  /// Point-to-surface distance statistics, mm.
  double rms_mm = 0, median_mm = 0, p99_mm = 0, max_mm = 0;
  /// Mean signed depth error along the pixel rays (bias), mm, over points whose ray hits the
  /// same surface.
  double mean_depth_error_mm = 0;
  size_t wrong_order = 0;     ///< |column error| > period / 4: matched to the wrong fringe order
  size_t off_plane = 0;       ///< period/50 < |column error| <= period/4: not a light-plane edge
  size_t truth_edges = 0;     ///< light-plane edges both cameras see lit (coverage denominator)
  size_t truth_found = 0;     ///< of those, reconstructed (same plane, within 1 px)
  double wrongOrderRatio() const { return points ? double(wrong_order) / points : 0.0; }
  double coverage() const { return truth_edges ? double(truth_found) / truth_edges : 0.0; }
};

/// Method-independent truth of one correspondence: where the left image shows the surface point
/// that the match's right edge sees. Needs no light plane, so it judges cameras-only matches
/// (plane = -1) and stereo-moire matches alike.
struct CorrespondenceTruth {
  bool surface = false;     ///< the right pixel ray meets a surface that the left camera sees
  double x_left = std::numeric_limits<double>::quiet_NaN();     ///< its rectified left column
  double period_px = std::numeric_limits<double>::quiet_NaN();  ///< local left-image stripe
                            ///< period there (NaN where it cannot be measured)
  double tolerance_px = 1;  ///< min(period / 4, 3 px); 1 px where the period is unknown
  bool wrong = true;        ///< no such surface, or |x_left - truth| > tolerance
};

/// The method-independent counts over a match set.
struct CorrespondenceReport {
  size_t matches = 0;
  size_t wrong = 0;         ///< CorrespondenceTruth::wrong
  size_t no_surface = 0;    ///< of those, the right ray met nothing the left camera sees
  size_t truth_edges = 0;   ///< light-plane edges both cameras see lit
  size_t truth_found = 0;   ///< of those, with any match within 1 px in the same row
  double wrongRatio() const { return matches ? double(wrong) / matches : 0.0; }
  double coverage() const { return truth_edges ? double(truth_found) / truth_edges : 0.0; }
};

/// Dense (phase-shift) results against the truth of every rectified left pixel.
struct DenseReport {
  size_t points = 0;
  /// Point-to-surface distance statistics over the points of a right order, mm.
  double rms_mm = 0, median_mm = 0, p99_mm = 0, max_mm = 0;
  /// Wrong fringe order: the projector column of the point is more than half a period from the
  /// column of the surface point the left pixel sees, lit or shadowed, or, where the pixel
  /// centre's ray misses everything (a pixel on an object's rim), of the surface point nearest
  /// to the point (a point in the wrong order is a whole period off).
  size_t wrong_order = 0;
  size_t near_edge_points = 0, near_edge_wrong = 0;  ///< points within 3 px of a depth edge, and of those wrong
  /// Pixels whose surface the projector lights and the right camera sees, well modulated in
  /// both images (when masks are given): the coverage denominator; of those, with a point of
  /// the right order.
  size_t eligible = 0, found = 0;
  double wrongOrderRatio() const { return points ? double(wrong_order) / points : 0.0; }
  double nearEdgeWrongRatio() const { return near_edge_points ? double(near_edge_wrong) / near_edge_points : 0.0; }
  double coverage() const { return eligible ? double(found) / eligible : 0.0; }
};

/// A true light-plane edge crossing of a rectified left-image row.
struct TruthEdge {
  int row = 0;
  double x = 0;     ///< rectified left column
  int plane = -1;   ///< light-plane index
  int surface = -1;
};

class GroundTruthEvaluator {
 public:
  /// `rect` must be the reconstruction's rectification (its grid is the one evaluated).
  GroundTruthEvaluator(const VirtualRig& rig, const StereoRectification& rect);

  PointTruth truthOf(const EdgeMatch& m) const;
  /// Statistics over the matches whose true surface is in `surfaces` (all when empty). Coverage
  /// counts truth edges on those surfaces.
  AccuracyReport evaluate(const std::vector<EdgeMatch>& matches, const std::set<int>& surfaces = {}) const;
  /// Casts the right pixel ray at (x_right, row) of the rectified right image, takes its first hit
  /// and projects it into the rectified left image. The match is wrong when x_left is further
  /// from that than a quarter of the local stripe period, or 3 px if that is less. Why: a
  /// same-type edge of another fringe order lies a whole period away, so P/4 splits right from
  /// wrong orders with margin for sub-pixel noise (~0.1 px) and for the period varying across a
  /// surface; with wide stripes (P > 12 px) a match several pixels off is not a wrong order but
  /// still a gross error (a shadow or silhouette edge taken for a stripe: eq. 4 moves ~z/d mm per
  /// pixel), and 3 px is still many times the position noise. The local period is measured along
  /// the row from the projector columns of the surface half a pixel to either side.
  CorrespondenceTruth correspondenceOf(const EdgeMatch& m) const;
  /// correspondenceOf() over the matches, and coverage by any match (no plane needed).
  CorrespondenceReport evaluateCorrespondence(const std::vector<EdgeMatch>& matches) const;
  /// Dense matches (one per rectified left pixel) against the truth of each pixel. `left_mask`
  /// and `right_mask` (rectified, CV_8U, optional) say which pixels are well modulated: an
  /// eligible pixel is so in the left mask and, where its surface point shows in the right
  /// image, in the right mask.
  DenseReport evaluateDense(const std::vector<EdgeMatch>& matches, const cv::Mat& left_mask = cv::Mat(),
                            const cv::Mat& right_mask = cv::Mat()) const;
  /// All true light-plane edges seen lit by both cameras (computed once, lazily).
  const std::vector<TruthEdge>& truthEdges() const;

 private:
  const VirtualRig& vr_;
  const StereoRectification& rect_;
  mutable std::vector<TruthEdge> truth_edges_;
  mutable bool truth_ready_ = false;
};

}  // namespace moire_pcl
