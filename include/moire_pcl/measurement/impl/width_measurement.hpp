#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/measurement/width_measurement.h"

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
  r.slices = spans.size();
  if (spans.size() < std::max<std::size_t>(1, p.min_slices)) {
    std::ostringstream m;
    m << "no width: " << spans.size() << (by_row ? " image rows" : " slices") << " hold object points (" << idx.size()
      << " points; need at least " << std::max<std::size_t>(1, p.min_slices) << ")";
    const Eigen::Vector3f dd = r.direction;
    const std::size_t pts = r.points, sl = r.slices, out = r.outlier_samples;
    r = WidthResult();
    r.direction = dd;
    r.points = pts;
    r.slices = sl;
    r.outlier_samples = out;
    r.reason = m.str();
    return r;
  }
  r.width_m = detail::median(spans);
  r.span_min_m = *std::min_element(spans.begin(), spans.end());
  r.span_max_m = *std::max_element(spans.begin(), spans.end());
  r.samples_per_slice = detail::median(counts);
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

}  // namespace moire_pcl
