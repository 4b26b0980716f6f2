#pragma once
/// \file Cylinder measurement by RANSAC: PCL normals (integral-image normals for dense organized
/// clouds, k-d tree neighbourhoods otherwise), then SACSegmentationFromNormals with
/// SACMODEL_CYLINDER, then a refinement that does not trust PCL's radius: PCL's optimiser can
/// return a negative radius (PCL #5633) and a radius biased towards sqrt(r^2 + sigma^2)
/// (PR #6338), so the radius is taken as |r| and then re-estimated as the mean radial distance of
/// the inliers (selected by point distance alone) from an axis refined by least squares in
/// double precision (PCL's own optimiser works in float and stops ~0.1 mm short). On sparse
/// stripe clouds the normals are poor, so the cross-section is also fitted as a circle
/// (SACMODEL_CIRCLE2D) along the RANSAC axis, and the better-supported cylinder is kept.
///
/// A cylinder is "found" only when its radius is determined: the inliers must cover an arc of
/// the cross-section with points inside it, not just its two ends. Sparse stripe clouds sample a
/// cylinder along a few lines parallel to its axis; two lines fit every radius equally well, so
/// such a fit is reported as not found rather than as a number.
///
/// Units are the cloud's (metres). NaN points are skipped. Deterministic (see PlaneMeasurement).
#include "moire_pcl/common/precompile.h"  // PCL_NO_PRECOMPILE -> MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/measurement/measurement_common.h"

#include <pcl/pcl_base.h>
#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace moire_pcl {

enum class NormalMethod {
  Auto,           ///< integral image when the cloud is organized and dense enough, else k-d tree
  KdTree,         ///< pcl::NormalEstimation over a radius (or k) neighbourhood
  IntegralImage,  ///< pcl::IntegralImageNormalEstimation (organized clouds only)
};
std::string toString(NormalMethod m);

struct CylinderResult {
  bool success = false;
  std::string reason;  ///< why no cylinder was accepted (empty on success)
  Eigen::Vector3f axis_direction = Eigen::Vector3f::Constant(kNaNf);  ///< unit; largest component positive
  Eigen::Vector3f point_on_axis = Eigen::Vector3f::Constant(kNaNf);   ///< middle of the inliers' extent
  Eigen::Vector3f axis_start = Eigen::Vector3f::Constant(kNaNf);      ///< axis point of the lowest inlier projection
  Eigen::Vector3f axis_end = Eigen::Vector3f::Constant(kNaNf);        ///< ... and of the highest
  double length_m = kNaN;       ///< extent of the inliers along the axis
  double radius_m = kNaN;       ///< refined radius (mean radial distance of the inliers)
  double pcl_radius_m = kNaN;   ///< the radius PCL's optimiser returned (may be negative or biased)
  double rms_m = kNaN;          ///< RMS of (radial distance - radius) over the inliers
  double arc_rad = kNaN;        ///< angle of the cross-section the inliers cover
  std::size_t candidates = 0;   ///< finite points searched
  std::size_t normals_used = 0; ///< candidates with a finite normal (the RANSAC input)
  pcl::Indices inliers;         ///< indices into the input cloud, ascending
  double inlier_ratio = 0;      ///< inliers / candidates
  NormalMethod normals = NormalMethod::Auto;  ///< the method actually used
};

/// Settings of CylinderMeasurement (cloud units: metres).
struct CylinderMeasurementParams {
  /// Inlier band around the cylinder surface (m). 2 mm suits fused stereo-moire clouds; use
  /// ~3 sigma of the depth noise for noisier ones.
  double distance_threshold_m = 2e-3;
  /// Weight of the normal's angle (rad) against the point distance (m) in PCL's RANSAC score.
  /// Normals of sparse stripe clouds are smoothed over neighbouring stripes and off by several
  /// degrees, so it is kept small; the refinement uses distances only.
  double normal_distance_weight = 0.002;
  double radius_min_m = 0.005;  ///< radius limits of the search
  double radius_max_m = 0.5;
  int max_iterations = 10000;
  double probability = 0.99;
  std::uint64_t seed = 0;  ///< 0: PCL's fixed sampler seed; others: another repeatable run
  /// Constrain the axis to lie within `eps_angle_rad` of this direction.
  std::optional<Eigen::Vector3f> axis;
  double eps_angle_rad = 0.0873;  ///< 5 degrees
  NormalMethod normals = NormalMethod::Auto;
  /// k-d tree normals: neighbourhood radius (m; used when > 0, else `normal_k`). On stripe
  /// clouds it must reach the neighbouring stripes (the points of one stripe are collinear).
  double normal_radius_m = 0.04;
  int normal_k = 30;
  /// Integral-image normals: smoothing window (px) and max depth change factor (PCL's).
  float integral_smoothing_px = 10.0f;
  float integral_max_depth_change = 0.02f;
  /// Auto uses integral images when the finite points fill at least this fraction of their
  /// bounding box on the image grid (the stripe clouds fill ~2 %: every point borders a hole,
  /// where integral-image normals are undefined).
  double integral_min_fill = 0.5;
  bool refine_radius = true;   ///< |r|, LM on distance-selected inliers, mean radial distance
/// With refine_radius: also fit the cross-section along the RANSAC axis as a circle
/// (SACMODEL_CIRCLE2D) and keep that cylinder when it has more inliers; this is what finds
/// the radius on sparse stripe clouds, whose normals make poor two-point hypotheses.
bool cross_section_circle = true;
  std::size_t min_inliers = 30;
  double min_inlier_ratio = 0.1;
  double min_arc_rad = 0.26;   ///< 15 degrees of the cross-section must be covered
  /// Inliers strictly inside the covered arc (farther than this from both its ends) needed to
  /// fix the radius; at least 3 and 1 % of the inliers.
  double arc_end_margin_rad = 0.035;  ///< 2 degrees
};

template <typename PointT>
class CylinderMeasurement : public pcl::PCLBase<PointT> {
 public:
  using Ptr = std::shared_ptr<CylinderMeasurement<PointT>>;
  using ConstPtr = std::shared_ptr<const CylinderMeasurement<PointT>>;
  using Params = CylinderMeasurementParams;

  CylinderMeasurement();
  explicit CylinderMeasurement(const Params& params);

  const Params& params() const { return params_; }
  void setParams(const Params& params);

  /// The cylinder with the most inliers among the input's finite points (indices if set).
  CylinderResult compute() const;

 protected:
  using pcl::PCLBase<PointT>::input_;
  using pcl::PCLBase<PointT>::indices_;
  using pcl::PCLBase<PointT>::fake_indices_;

  Params params_;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE  // or PCL_NO_PRECOMPILE: common/precompile.h
#include "moire_pcl/measurement/impl/cylinder_measurement.hpp"
#endif
