#pragma once
/// \file Plane measurement by RANSAC (PCL SACSegmentation, SACMODEL_PLANE, or
/// SACMODEL_PERPENDICULAR_PLANE when the normal is constrained to an axis): the reference plane,
/// object faces, the distance between parallel planes (thickness) and of a face to the
/// reference plane, with RMS residual and inlier ratio.
///
/// Units are the cloud's (metres for moire_pcl clouds). NaN points are skipped, so organized
/// clouds with holes can be passed as they are. Runs are deterministic: PCL seeds its samplers
/// with a fixed value, and `Params::seed` selects another repeatable run. When nothing fits the
/// result says so (`success == false`, `reason`), its numbers are NaN, and nothing is thrown;
/// exceptions (ParameterError) are kept for invalid parameters.
#include "moire_pcl/common/precompile.h"  // PCL_NO_PRECOMPILE -> MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/measurement/measurement_common.h"

#include <pcl/pcl_base.h>
#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace moire_pcl {

/// One fitted plane.
struct PlaneResult {
  bool success = false;
  std::string reason;  ///< why no plane was accepted (empty on success)
  /// (a, b, c, d), a x + b y + c z + d = 0, unit normal pointing to the sensor side (the origin
  /// of the cloud's frame is on the positive side); cloud units. NaN when not found.
  Eigen::Vector4f coefficients = Eigen::Vector4f::Constant(kNaNf);
  Eigen::Vector3f centroid = Eigen::Vector3f::Constant(kNaNf);  ///< of the inliers
  pcl::Indices inliers;          ///< indices into the input cloud, ascending
  std::size_t candidates = 0;    ///< finite points the plane was searched among
  double rms_m = kNaN;           ///< RMS distance of the inliers to the plane
  double peak_to_valley_m = kNaN;  ///< max - min signed distance of the inliers
  double inlier_ratio = 0;       ///< inliers / candidates
  double axis_angle_rad = kNaN;  ///< angle between the normal and the constraint axis, when constrained
};

/// The distance of a face from a reference plane (thickness of an object standing on it, or
/// the height of a face in front of it).
struct PlaneDistanceResult {
  bool success = false;
  std::string reason;
  PlaneResult reference;  ///< the plane distances are measured from
  PlaneResult face;       ///< the face, constrained parallel to the reference
  /// Mean signed distance of the face's inliers from the reference plane (= the distance of the
  /// face centroid), positive towards the sensor.
  double distance_m = kNaN;
  double distance_std_m = kNaN;  ///< spread of those distances (noise plus any tilt)
  double angle_rad = kNaN;       ///< angle between the two fitted normals
};

/// Computes the signed-distance statistics of the points `candidates` within `threshold` of a
/// given plane (used for a plane given by the user, not fitted). `plane` is normalised.
template <typename PointT>
PlaneResult planeStatistics(const pcl::PointCloud<PointT>& cloud, const pcl::Indices& candidates,
                            const Eigen::Vector4f& plane, double threshold);

/// Settings of PlaneMeasurement (cloud units: metres).
struct PlaneMeasurementParams {
  /// Inlier band: points within this distance of the plane belong to it (cloud units, m).
  /// 1 mm suits fused stereo-moire clouds (noise ~0.05 mm) and flat-enough real faces; use
  /// ~3 sigma of the depth noise otherwise (e.g. 5 mm for eq. 4 stereo depth at 550 mm).
  double distance_threshold_m = 1e-3;
  int max_iterations = 1000;         ///< RANSAC iterations
  double probability = 0.99;         ///< RANSAC stop probability
  bool optimize_coefficients = true; ///< least-squares refit on the inliers (then re-selected)
  std::uint64_t seed = 0;            ///< 0: PCL's fixed sampler seed; others: another repeatable run
  /// Constrain the normal to lie within `eps_angle_rad` of this axis
  /// (SACMODEL_PERPENDICULAR_PLANE: the plane is perpendicular to the axis).
  std::optional<Eigen::Vector3f> axis;
  double eps_angle_rad = 0.0873;     ///< 5 degrees
  std::size_t min_inliers = 30;      ///< fewer inliers: "not found"
  double min_inlier_ratio = 0.1;     ///< inliers / candidates below this: "not found"
  /// PlaneDistance: the face must be at least this far from the reference plane (m).
  double min_separation_m = 3e-3;
  /// Reference refinement: points within this band of a given plane are refitted (m).
  double reference_band_m = 10e-3;
};

template <typename PointT>
class PlaneMeasurement : public pcl::PCLBase<PointT> {
 public:
  using Ptr = std::shared_ptr<PlaneMeasurement<PointT>>;
  using ConstPtr = std::shared_ptr<const PlaneMeasurement<PointT>>;
  using Params = PlaneMeasurementParams;

  PlaneMeasurement();
  explicit PlaneMeasurement(const Params& params);

  const Params& params() const { return params_; }
  void setParams(const Params& params);

  /// The plane with the most inliers among the input's finite points (indices if set).
  PlaneResult compute() const;
  /// Up to `max_planes` planes, each found among the points the previous ones left; stops at the
  /// first that is not found (which is not returned unless it is the first).
  std::vector<PlaneResult> computePlanes(std::size_t max_planes) const;
  /// The plane near a prior: refitted on the points within `reference_band_m` of `prior`, with
  /// the normal constrained to the prior's within `eps_angle_rad`. Not found when too few points
  /// lie near it.
  PlaneResult refine(const Eigen::Vector4f& prior) const;
  /// The largest face parallel to `reference` (within eps_angle_rad) among the points that are
  /// not its inliers and at least `min_separation_m` from it, and its distance to it.
  PlaneDistanceResult computeDistance(const PlaneResult& reference) const;

 protected:
  using pcl::PCLBase<PointT>::input_;
  using pcl::PCLBase<PointT>::indices_;
  using pcl::PCLBase<PointT>::fake_indices_;

  /// Finite points among the user's indices (all points when none were set).
  pcl::Indices candidates() const;
  /// RANSAC among `candidates` (optionally with a normal axis constraint).
  PlaneResult fit(const pcl::Indices& candidates, const std::optional<Eigen::Vector3f>& axis) const;

  Params params_;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE  // or PCL_NO_PRECOMPILE: common/precompile.h
#include "moire_pcl/measurement/impl/plane_measurement.hpp"
#endif
