#pragma once
/// \file Stripe edges of one image linked across rows into curves: the same stripe edge seen in
/// consecutive rows. The one linker every correspondence method uses (stereo-moire, cameras-only
/// stripe stereo), so that "a stripe" means the same thing everywhere.
#include "moire_pcl/fringe/stripe_edge_detector.h"

#include <cstddef>
#include <vector>

namespace moire_pcl {

struct EdgeCurveParams {
  /// Edges of consecutive rows link when they are mutual nearest neighbours of one type and
  /// closer than this fraction of the distance to the next same-type edge of either row (so a
  /// link never jumps to the neighbouring stripe) and than `max_link_px`.
  double link_fraction = 0.35;
  double max_link_px = 4.0;
  /// Run ends. Along a curve, a *run* is the edges matched alike (one light plane, or one curve
  /// of the other image). The first or last edge of a run is left out when its slope is below
  /// this fraction of its neighbour's in the run (a silhouette or shadow boundary cuts the
  /// stripe there; the blurred edge mixes the two surfaces and shifts), and an edge that no curve
  /// neighbour shares its match with is left out when `drop_isolated_edges` is set. On the
  /// random family (stereo-moire, 640x480 seeds 1-60) a quarter of such points were wrong
  /// against 0.5 % of all points; the two tests take 0.6 % of the points and 26 % of the wrong
  /// ones. 0 / false disable them.
  double min_end_slope_ratio = 0.7;
  bool drop_isolated_edges = true;
  /// Throws ParameterError unless 0 < link_fraction <= 0.5, max_link_px > 0 and
  /// min_end_slope_ratio is in [0, 1].
  void validate() const;
};

/// Links of one image's edges, by flat index `row * edges.capacity() + i` with i < edges.count(row)
/// (other indices hold nothing meaningful). Storage is reused frame after frame.
class EdgeCurves {
 public:
  /// Links `edges` (row-parallel); then numbers the curves in row-major order of their first
  /// edge. Throws ParameterError for bad parameters.
  void link(const StripeEdges& edges, const EdgeCurveParams& params);

  /// The linked edge in the previous / next row (its index in that row), -1 for none.
  int up(std::size_t e) const { return up_[e]; }
  int down(std::size_t e) const { return down_[e]; }
  /// Curve number of an edge (0 .. curveCount()-1); single edges are curves of one.
  int curve(std::size_t e) const { return id_[e]; }
  int curveCount() const { return count_; }
  /// Curves of two or more edges.
  int linkedCurveCount() const { return linked_; }
  /// The edges of the curve that starts at `head` (an edge with up(head) < 0), row by row, as
  /// flat indices, into `out` (cleared first).
  void curveFrom(std::size_t head, std::vector<int>& out) const;

  /// True when matched edge `i` of row `row` of `edges` (the image these curves link) is to be
  /// left out as a weak end of its run (EdgeCurveParams::min_end_slope_ratio,
  /// drop_isolated_edges). `same(row, i)` tells whether another edge is matched alike (same
  /// light plane, same partner curve); it is only called for this edge's curve neighbours.
  template <typename Same>
  bool isWeakRunEnd(const StripeEdges& edges, int row, int i, const EdgeCurveParams& params, Same same) const {
    const std::size_t e = static_cast<std::size_t>(row) * cap_ + i;
    const int u = up_[e], d = down_[e];
    const bool has_up = u >= 0 && same(row - 1, u), has_down = d >= 0 && same(row + 1, d);
    if (!has_up && !has_down) return params.drop_isolated_edges;
    if (has_up && has_down) return false;
    const StripeEdge& next = has_up ? edges.row(row - 1)[u] : edges.row(row + 1)[d];
    return edges.row(row)[i].slope < params.min_end_slope_ratio * next.slope;
  }

 private:
  std::vector<int> up_, down_, id_;
  int rows_ = 0, cap_ = 0;
  int count_ = 0, linked_ = 0;
};

}  // namespace moire_pcl
