#pragma once
/// \file The measurement recipe of the seed's Tables I-III on one cloud, in the PCL tutorial's
/// order: the reference plane first (given and refined on the cloud, or the dominant plane), then
/// the object = the points in front of it, then the requested measurements:
///   - faces:     planes among the object points (PlaneMeasurement::computePlanes);
///   - thickness: the largest face parallel to the reference plane and its distance from it
///                (object 1's thickness, object 2's distance to the reference plane);
///   - cylinder:  the cylinder among the object points (radius, axis, extent);
///   - width:     the object's width across the cloud's x axis projected onto the reference
///                plane (Table II), with its stripe-sampling bounds.
/// Each part that finds nothing says why in its own result; the others still run.
#include "moire_pcl/common/precompile.h"  // PCL_NO_PRECOMPILE -> MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/measurement/shape_report.h"

#include <pcl/pcl_base.h>

#include <memory>
#include <optional>

namespace moire_pcl {

/// Settings of ShapeMeasurement (cloud units: metres).
struct ShapeMeasurementParams {
  bool planes = false;       ///< fit faces among the object points
  std::size_t max_faces = 3;
  bool thickness = false;    ///< face parallel to the reference plane and its distance
  bool cylinder = false;
  bool width = false;
  /// The reference plane (a, b, c, d), metres, when known (e.g. the rig file's, converted from
  /// mm). Without it the dominant plane of the cloud is the reference.
  std::optional<Eigen::Vector4f> reference_plane;
  /// Refit the given plane on the points within `plane.reference_band_m` of it (so that distances
  /// are measured between two surfaces of the same cloud); falls back to the plane as given.
  bool refine_reference = true;
  /// Object points: farther than max(object_margin_m, object_margin_sigmas * the reference
  /// plane's RMS) in front of the reference plane (towards the sensor), so that the plane's own
  /// noise does not become object points in noisy (eq. 4) clouds.
  double object_margin_m = 3e-3;
  double object_margin_sigmas = 4.0;
  /// Also count points that far *behind* the reference plane as object points. Nothing real lies
  /// behind it; plain moire puts the parts of an object more than half a fringe order high there
  /// (the 2-pi wrap), so this is how its wrapped readings are measured at all.
  bool object_both_sides = false;
  PlaneMeasurementParams plane;
  CylinderMeasurementParams cylinder_params;
  WidthMeasurementParams width_params;  ///< its direction is replaced by x projected on the reference plane
};

template <typename PointT>
class ShapeMeasurement : public pcl::PCLBase<PointT> {
 public:
  using Ptr = std::shared_ptr<ShapeMeasurement<PointT>>;
  using ConstPtr = std::shared_ptr<const ShapeMeasurement<PointT>>;
  using Params = ShapeMeasurementParams;

  ShapeMeasurement();
  explicit ShapeMeasurement(const Params& params);

  const Params& params() const { return params_; }
  void setParams(const Params& params);

  ShapeReport compute() const;

 protected:
  using pcl::PCLBase<PointT>::input_;
  using pcl::PCLBase<PointT>::indices_;
  using pcl::PCLBase<PointT>::fake_indices_;

  Params params_;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE  // or PCL_NO_PRECOMPILE: common/precompile.h
#include "moire_pcl/measurement/impl/shape_measurement.hpp"
#endif
