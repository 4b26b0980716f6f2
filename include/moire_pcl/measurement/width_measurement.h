#pragma once
/// \file Width of an object across a direction (the seed's Table II: widths and diameters
/// across X), from the object's points, i.e. after the reference plane is removed.
///
/// The cloud is cut into slices across the direction (the rows of an organized cloud, or bands
/// `slice_m` thick along `slice_axis`); in each slice the points' positions along the direction
/// are merged into distinct samples (one per stripe edge) and their span is measured. The width
/// is the median span over the slices.
///
/// Sparse stripe sampling limits it: a stripe-edge cloud samples X only where an edge falls, every
/// `s` (the sampling interval, ~half the fringe period on the surface). An object of width W
/// holds the samples a, a + s, ..., so the span misses between 0 and 2 s of it (a part < s at
/// each side): W lies in [span, span + 2 s], and span + s is the unbiased estimate for a random
/// stripe phase (error up to +-s). The result carries all three; an object narrower than s may
/// hold a single sample per slice (span 0). Samples separated from the rest of their slice by more
/// than `max_gap_intervals` intervals (another object, a stray edge) are left out and counted.
/// Parts of the object that the projector does not light
/// (the shadowed side of a cylinder) hold no samples at all, which no sampling correction fixes.
///
/// A dense organized cloud (a point per pixel, as phase shifting gives; told by the object's
/// points lying in adjacent columns) is measured pixel by pixel instead: the interval is the
/// pixel's footprint p along the direction, and the object's end in a row lies between its last
/// point and the next point the row holds (of whatever surface). A reconstruction leaves a few
/// pixels out at a depth edge (the pixel that mixes the two surfaces and those its blur reaches
/// in either view); where the next point lies within `max_boundary_gap_px` columns, the end is
/// taken half way across that gap (off by at most half of it), and where it lies farther (a
/// shadow, a hole) nothing is known beyond the last point's own half pixel. Each row's estimate
/// is its span plus the two ends; the result is their median. Holes of up to `max_hole_px`
/// pixels inside the object's row do not split it.
#include "moire_pcl/common/precompile.h"  // PCL_NO_PRECOMPILE -> MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/measurement/measurement_common.h"

#include <pcl/pcl_base.h>
#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <memory>
#include <string>

namespace moire_pcl {

struct WidthResult {
  bool success = false;
  std::string reason;
  Eigen::Vector3f direction = Eigen::Vector3f::Constant(kNaNf);  ///< unit direction of the width
  double width_m = kNaN;              ///< median span of the samples over the slices
  double sampling_interval_m = kNaN;  ///< median distance between neighbouring samples (stripe
                                      ///< edges; dense clouds: the pixel's footprint)
  double width_estimate_m = kNaN;     ///< width_m + interval (unbiased for a random stripe phase);
                                      ///< dense clouds: the median of the rows' span + ends
  double width_max_m = kNaN;          ///< width_m + 2 interval: the widest object the samples allow
                                      ///< (dense: the median of span + both gaps over the rows whose
                                      ///< ends both have a point beyond; NaN when under half do)
  bool dense = false;                 ///< measured as a dense organized cloud (a point per pixel)
  double boundary_gap_px = kNaN;      ///< dense: median gap to the next point, in columns, over
                                      ///< the ends that had one within max_boundary_gap_px
  double span_min_m = kNaN, span_max_m = kNaN;  ///< smallest and largest span over the slices
  double samples_per_slice = kNaN;    ///< median number of distinct samples in a slice
  std::size_t slices = 0;             ///< slices measured
  std::size_t points = 0;             ///< finite points used
  std::size_t outlier_samples = 0;    ///< samples left out: apart from the slice's main group
};

/// Settings of WidthMeasurement (cloud units: metres).
struct WidthMeasurementParams {
  /// Direction of the width (normalised). ShapeMeasurement sets it to the cloud's x axis
  /// projected onto the reference plane.
  Eigen::Vector3f direction = Eigen::Vector3f::UnitX();
  /// Unorganized clouds: slices are bands `slice_m` thick along this axis (made orthogonal to
  /// `direction`). Organized clouds are sliced by image row.
  Eigen::Vector3f slice_axis = Eigen::Vector3f::UnitY();
  double slice_m = 2e-3;
  bool slice_by_row = true;  ///< organized clouds: one slice per image row
  double merge_m = 1e-3;     ///< positions within this of a run's first are one sample (one stripe edge)
  /// In a slice, samples farther than this many sampling intervals from their neighbours start a
  /// new group, and only the group with the most samples is measured (a stray edge far from the
  /// object must not stretch its width); 0 keeps every sample.
  double max_gap_intervals = 2.5;
  std::size_t min_slices = 5;  ///< fewer slices with points: "not found"
  /// Dense organized clouds: an end whose next point in the row lies within this many columns
  /// is taken half way across the gap (a depth edge's left-out pixels); farther, at the last
  /// point's half pixel (a shadow or a hole says nothing of where the object ends). The dense
  /// phase-shift reconstruction leaves 2-3 pixels of each surface out at a depth edge (its mixed
  /// pixel and the blur-contaminated ones; docs/dense.md).
  int max_boundary_gap_px = 6;
  /// Dense organized clouds: object points of a row at most this many missing pixels apart are
  /// one group (a few pixels left out inside a face); only the row's largest group is measured.
  int max_hole_px = 12;
  bool dense_boundaries = true;  ///< false: dense clouds are measured like stripe clouds
};

template <typename PointT>
class WidthMeasurement : public pcl::PCLBase<PointT> {
 public:
  using Ptr = std::shared_ptr<WidthMeasurement<PointT>>;
  using ConstPtr = std::shared_ptr<const WidthMeasurement<PointT>>;
  using Params = WidthMeasurementParams;

  WidthMeasurement();
  explicit WidthMeasurement(const Params& params);

  const Params& params() const { return params_; }
  void setParams(const Params& params);

  /// Width of the input's finite points (indices if set) across `direction`.
  WidthResult compute() const;

 protected:
  using pcl::PCLBase<PointT>::input_;
  using pcl::PCLBase<PointT>::indices_;
  using pcl::PCLBase<PointT>::fake_indices_;

  Params params_;

 private:
  WidthResult computeDense(const pcl::Indices& sorted, const Eigen::Vector3f& direction, WidthResult r) const;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE  // or PCL_NO_PRECOMPILE: common/precompile.h
#include "moire_pcl/measurement/impl/width_measurement.hpp"
#endif
