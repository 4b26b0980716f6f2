#include "moire_pcl/reconstruction/edge_curves.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>

namespace moire_pcl {

namespace {
// Nearest same-type edge of `row` (n edges, sorted by x) to x, and the distance from it to the
// next same-type edge of the row (the local stripe period). `p` is the first edge at or right of
// x (lower bound), kept by the caller as it sweeps along the other row.
int nearest(const StripeEdge* row, int n, int p, float x, EdgeType type, float& dist, float& period) {
  int best = -1;
  dist = 1e9f;
  for (int i = std::max(0, p - 3); i < std::min(n, p + 3); ++i)
    if (row[i].type == type && std::abs(row[i].x - x) < dist) {
      dist = std::abs(row[i].x - x);
      best = i;
    }
  period = 1e9f;
  if (best >= 0)
    for (int i = std::max(0, best - 3); i < std::min(n, best + 4); ++i)
      if (i != best && row[i].type == type) period = std::min(period, std::abs(row[i].x - row[best].x));
  return best;
}

// The lower bound of x in `row` (n edges sorted by x), searched from `hint` outwards: linking
// looks up positions next to the last one, where a binary search would cost its unpredictable
// branches every time.
int lowerBoundFrom(const StripeEdge* row, int n, int hint, float x) {
  int p = std::clamp(hint, 0, n);
  while (p > 0 && row[p - 1].x >= x) --p;
  while (p < n && row[p].x < x) ++p;
  return p;
}
}  // namespace

void EdgeCurveParams::validate() const {
  if (!(link_fraction > 0 && link_fraction <= 0.5) || !(max_link_px > 0))
    throw ParameterError("curve linking: link_fraction in (0, 0.5], max_link_px > 0");
  if (!(min_end_slope_ratio >= 0 && min_end_slope_ratio <= 1))
    throw ParameterError("curve run ends: min_end_slope_ratio must be in [0, 1]");
}

void EdgeCurves::link(const StripeEdges& edges, const EdgeCurveParams& p) {
  p.validate();
  const int H = edges.rows(), cap = edges.capacity();
  rows_ = H;
  cap_ = cap;
  resetPerEdge(up_, edges, -1);  // only the edges' entries: the other slots are never read
  resetPerEdge(down_, edges, -1);
  resetPerEdge(id_, edges, -1);
  const float frac = static_cast<float>(p.link_fraction), lmax = static_cast<float>(p.max_link_px);
  // Row v writes up_ of row v and down_ of row v-1 only: rows run in parallel.
  cv::parallel_for_(cv::Range(1, std::max(1, H)), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) {
      const StripeEdge* a = edges.row(v - 1);
      const StripeEdge* b = edges.row(v);
      const int na = edges.count(v - 1), nb = edges.count(v);
      int pa = 0;  // lower bound of b[j].x in row a: rows are sorted, so it only moves right
      for (int j = 0; j < nb; ++j) {
        float d, period;
        pa = lowerBoundFrom(a, na, pa, b[j].x);
        const int i = nearest(a, na, pa, b[j].x, b[j].type, d, period);
        if (i < 0 || d > std::min(lmax, frac * period)) continue;
        float d2, period2;
        const int pb = lowerBoundFrom(b, nb, j, a[i].x);
        if (nearest(b, nb, pb, a[i].x, a[i].type, d2, period2) != j || d > frac * period2) continue;
        up_[static_cast<std::size_t>(v) * cap + j] = i;
        down_[static_cast<std::size_t>(v - 1) * cap + i] = j;
      }
    }
  });
  count_ = linked_ = 0;
  for (int v = 0; v < H; ++v)
    for (int j = 0; j < edges.count(v); ++j) {
      const std::size_t e = static_cast<std::size_t>(v) * cap + j;
      if (up_[e] >= 0) continue;
      const int id = count_++;
      linked_ += down_[e] >= 0;
      for (int r = v, k = j; k >= 0; ++r) {
        const std::size_t f = static_cast<std::size_t>(r) * cap + k;
        id_[f] = id;
        k = r + 1 < H ? down_[f] : -1;
      }
    }
}

void EdgeCurves::curveFrom(std::size_t head, std::vector<int>& out) const {
  out.clear();
  for (int r = static_cast<int>(head / cap_), k = static_cast<int>(head % cap_); k >= 0; ++r) {
    const std::size_t e = static_cast<std::size_t>(r) * cap_ + k;
    out.push_back(static_cast<int>(e));
    k = r + 1 < rows_ ? down_[e] : -1;
  }
}

}  // namespace moire_pcl
