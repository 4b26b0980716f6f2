#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/measurement/width_measurement.h"

#include <pcl/common/point_tests.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <vector>

namespace moire_pcl {

namespace detail {

inline double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  const double hi = v[h];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + h));
}

// The spans' statistics over the slices (width_m, their extremes, samples per slice), or a
// "no width" result (false) when fewer than `min_slices` slices hold object points.
inline bool spanStatistics(WidthResult& r, const std::vector<double>& spans, const std::vector<double>& counts,
                           std::size_t min_slices, const char* slice_name) {
  r.slices = spans.size();
  const std::size_t need = std::max<std::size_t>(1, min_slices);
  if (spans.size() < need) {
    std::ostringstream m;
    m << "no width: " << spans.size() << " " << slice_name << " hold object points (" << r.points
      << " points; need at least " << need << ")";
    r.success = false;
    r.reason = m.str();
    return false;
  }
  r.width_m = median(spans);
  r.span_min_m = *std::min_element(spans.begin(), spans.end());
  r.span_max_m = *std::max_element(spans.begin(), spans.end());
  r.samples_per_slice = median(counts);
  return true;
}

}  // namespace detail

template <typename PointT>
WidthMeasurement<PointT>::WidthMeasurement() : WidthMeasurement(Params()) {}

template <typename PointT>
WidthMeasurement<PointT>::WidthMeasurement(const Params& params) {
  setParams(params);
}

template <typename PointT>
void WidthMeasurement<PointT>::setParams(const Params& p) {
  if (!(p.direction.norm() > 0) || !p.direction.allFinite())
    throw ParameterError("WidthMeasurement: the direction must be a non-zero vector");
  if (!(p.slice_m > 0) || !(p.merge_m >= 0) || !(p.max_gap_intervals >= 0))
    throw ParameterError("WidthMeasurement: slice_m > 0, merge_m >= 0 and max_gap_intervals >= 0 are required");
  if (p.max_boundary_gap_px < 1 || p.max_hole_px < 0)
    throw ParameterError("WidthMeasurement: max_boundary_gap_px >= 1 and max_hole_px >= 0 are required");
  const Eigen::Vector3f d = p.direction.normalized();
  if (!(p.slice_axis - p.slice_axis.dot(d) * d).allFinite() || !((p.slice_axis - p.slice_axis.dot(d) * d).norm() > 1e-6f))
    throw ParameterError("WidthMeasurement: the slice axis must not be parallel to the direction");
  params_ = p;
}

template <typename PointT>
WidthResult WidthMeasurement<PointT>::compute() const {
  if (!input_) throw ParameterError("WidthMeasurement: no input cloud (call setInputCloud)");
  const Params& p = params_;
  WidthResult r;
  const Eigen::Vector3f d = p.direction.normalized();
  Eigen::Vector3f s = p.slice_axis - p.slice_axis.dot(d) * d;
  s.normalize();
  r.direction = d;
  const bool user_indices = indices_ && !fake_indices_;
  const pcl::Indices idx = finiteIndices(*input_, user_indices ? indices_.get() : nullptr);
  r.points = idx.size();
  const bool by_row = p.slice_by_row && input_->isOrganized();

  if (by_row && p.dense_boundaries && !idx.empty()) {
    // Dense when nearly all of the object's row neighbours are adjacent pixels (a stripe
    // cloud's lie half a period apart; an edge a pixel or two thick still leaves most of its
    // steps a period long).
    std::size_t adjacent = 0, steps = 0;
    const pcl::index_t W = static_cast<pcl::index_t>(input_->width);
    pcl::Indices sorted = idx;
    std::sort(sorted.begin(), sorted.end());
    sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());  // indices given twice
    for (std::size_t k = 1; k < sorted.size(); ++k)
      if (sorted[k] / W == sorted[k - 1] / W) {
        ++steps;
        adjacent += sorted[k] - sorted[k - 1] == 1;
      }
    if (steps > 0 && 5 * adjacent >= 4 * steps) return computeDense(sorted, d, r);
  }
  std::map<long, std::vector<double>> slices;  // slice key -> positions along d
  for (pcl::index_t i : idx) {
    const Eigen::Vector3f x = input_->points[static_cast<std::size_t>(i)].getVector3fMap();
    const long key = by_row ? static_cast<long>(i / static_cast<pcl::index_t>(input_->width))
                            : static_cast<long>(std::floor(static_cast<double>(x.dot(s)) / p.slice_m));
    slices[key].push_back(static_cast<double>(x.dot(d)));
  }
  // Distinct samples per slice: positions within merge_m of a run's first are one stripe edge.
  // Measured from the run's first, not chained from neighbour to neighbour: a dense cloud (a
  // point per pixel, closer than merge_m) would otherwise chain whole stretches into one sample.
  std::vector<std::vector<double>> samples;
  samples.reserve(slices.size());
  for (auto& [key, pos] : slices) {
    std::sort(pos.begin(), pos.end());
    std::vector<double> sm;
    double run_sum = pos.front(), run_first = pos.front();
    int run_n = 1;
    for (std::size_t k = 1; k <= pos.size(); ++k) {
      if (k < pos.size() && pos[k] - run_first <= p.merge_m) {
        run_sum += pos[k];
        ++run_n;
        continue;
      }
      sm.push_back(run_sum / run_n);
      if (k < pos.size()) {
        run_sum = run_first = pos[k];
        run_n = 1;
      }
    }
    samples.push_back(std::move(sm));
  }
  auto medianGap = [](const std::vector<double>& sm) {
    std::vector<double> g;
    for (std::size_t k = 1; k < sm.size(); ++k) g.push_back(sm[k] - sm[k - 1]);
    return detail::median(g);
  };
  // The sampling interval over all slices, then each slice's main group of samples.
  if (p.max_gap_intervals > 0) {
    std::vector<double> all_gaps;
    for (const auto& sm : samples)
      if (sm.size() >= 2) all_gaps.push_back(medianGap(sm));
    const double s0 = detail::median(all_gaps);
    if (std::isfinite(s0) && s0 > 0)
      for (auto& sm : samples) {
        std::size_t best_first = 0, best_n = 0, first = 0;
        for (std::size_t k = 1; k <= sm.size(); ++k)
          if (k == sm.size() || sm[k] - sm[k - 1] > p.max_gap_intervals * s0) {
            if (k - first > best_n) best_first = first, best_n = k - first;
            first = k;
          }
        r.outlier_samples += sm.size() - best_n;
        sm = std::vector<double>(sm.begin() + static_cast<long>(best_first), sm.begin() + static_cast<long>(best_first + best_n));
      }
  }
  std::vector<double> spans, gaps, counts;
  for (const auto& sm : samples) {
    spans.push_back(sm.back() - sm.front());
    counts.push_back(static_cast<double>(sm.size()));
    if (sm.size() >= 2) gaps.push_back(medianGap(sm));
  }
  if (!detail::spanStatistics(r, spans, counts, p.min_slices, by_row ? "image rows" : "slices")) return r;
  if (!gaps.empty()) {
    r.sampling_interval_m = detail::median(gaps);
    r.width_estimate_m = r.width_m + r.sampling_interval_m;
    r.width_max_m = r.width_m + 2 * r.sampling_interval_m;
  } else {
    r.reason = "one sample per slice: the object is narrower than the sampling interval can tell (bounds unknown)";
  }
  r.success = true;
  return r;
}

template <typename PointT>
WidthResult WidthMeasurement<PointT>::computeDense(const pcl::Indices& sorted, const Eigen::Vector3f& d,
                                                   WidthResult r) const {
  const Params& p = params_;
  const auto& cloud = *input_;
  const int W = static_cast<int>(cloud.width);
  r.dense = true;
  auto pos = [&](pcl::index_t i) { return static_cast<double>(cloud.points[static_cast<std::size_t>(i)].getVector3fMap().dot(d)); };
  // The pixel footprint along d: adjacent object pixels of a row.
  std::vector<double> foot;
  for (std::size_t k = 1; k < sorted.size(); ++k)
    if (sorted[k] - sorted[k - 1] == 1 && sorted[k] / W == sorted[k - 1] / W) foot.push_back(std::abs(pos(sorted[k]) - pos(sorted[k - 1])));
  const double px = detail::median(foot);
  const int G = p.max_boundary_gap_px, hole = p.max_hole_px;
  std::vector<double> spans, estimates, maxima, counts, gaps;
  for (std::size_t a = 0; a < sorted.size();) {
    const int row = static_cast<int>(sorted[a] / W);
    std::size_t b = a;
    while (b < sorted.size() && static_cast<int>(sorted[b] / W) == row) ++b;
    // Groups of the row: holes of up to `hole` pixels inside; the one with the most points.
    std::size_t best_first = a, best_n = 0, first = a;
    for (std::size_t k = a + 1; k <= b; ++k)
      if (k == b || sorted[k] - sorted[k - 1] > hole + 1) {
        if (k - first > best_n) best_first = first, best_n = k - first;
        first = k;
      }
    r.outlier_samples += (b - a) - best_n;
    double lo = pos(sorted[best_first]), hi = lo;
    for (std::size_t k = best_first; k < best_first + best_n; ++k) {
      lo = std::min(lo, pos(sorted[k]));
      hi = std::max(hi, pos(sorted[k]));
    }
    // Each end: the columns from the group's first (last) column to the row's next point
    // beyond it; 0 when none lies within G (or the image ends first).
    auto gapBeyond = [&](pcl::index_t c, int dir) {
      for (int g = 1; g <= G; ++g) {
        const int x = static_cast<int>(c) + dir * g;
        if (x < 0 || x >= W) return 0;
        if (pcl::isFinite(cloud.at(x, row))) return g;
      }
      return 0;
    };
    const pcl::index_t c_first = sorted[best_first] % W, c_last = sorted[best_first + best_n - 1] % W;
    const int g_first = gapBeyond(c_first, -1), g_last = gapBeyond(c_last, 1);
    // Which column end is the low end along d: the positions' change from the first column to
    // the last (a direction against the column order reverses them).
    const bool rising = pos(sorted[best_first + best_n - 1]) >= pos(sorted[best_first]);
    const int g_lo = rising ? g_first : g_last, g_hi = rising ? g_last : g_first;
    const double span = hi - lo;
    const double end_lo = g_lo > 0 ? 0.5 * g_lo : 0.5, end_hi = g_hi > 0 ? 0.5 * g_hi : 0.5;
    spans.push_back(span);
    counts.push_back(static_cast<double>(best_n));
    estimates.push_back(span + px * (end_lo + end_hi));
    if (g_lo > 0 && g_hi > 0) maxima.push_back(span + px * (g_lo + g_hi));
    if (g_lo > 0) gaps.push_back(g_lo);
    if (g_hi > 0) gaps.push_back(g_hi);
    a = b;
  }
  if (!detail::spanStatistics(r, spans, counts, p.min_slices, "image rows")) return r;
  if (!(px > 0)) {
    r.width_m = r.span_min_m = r.span_max_m = r.samples_per_slice = kNaN;
    r.reason = "no width: the object's neighbouring pixels lie at one position along the direction";
    return r;
  }
  r.sampling_interval_m = px;
  r.width_estimate_m = detail::median(estimates);
  // An upper bound only from rows whose two ends both have a point beyond them.
  if (2 * maxima.size() >= spans.size()) r.width_max_m = detail::median(maxima);
  if (!gaps.empty()) r.boundary_gap_px = detail::median(gaps);
  r.success = true;
  return r;
}

}  // namespace moire_pcl
