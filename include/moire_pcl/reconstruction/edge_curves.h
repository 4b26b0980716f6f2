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
  /// Throws ParameterError unless 0 < link_fraction <= 0.5 and max_link_px > 0.
  void validate() const;
};

/// Links of one image's edges, by flat index `row * edges.capacity() + i`. Storage is reused
/// frame after frame.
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

 private:
  std::vector<int> up_, down_, id_;
  int rows_ = 0, cap_ = 0;
  int count_ = 0, linked_ = 0;
};

}  // namespace moire_pcl
