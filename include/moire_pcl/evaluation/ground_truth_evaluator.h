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
  /// All true light-plane edges seen lit by both cameras (computed once, lazily).
  const std::vector<TruthEdge>& truthEdges() const;

 private:
  const VirtualRig& vr_;
  const StereoRectification& rect_;
  mutable std::vector<TruthEdge> truth_edges_;
  mutable bool truth_ready_ = false;
};

}  // namespace moire_pcl
