#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/measurement/impl/cylinder_measurement.hpp"
#include "moire_pcl/measurement/impl/plane_measurement.hpp"
#include "moire_pcl/measurement/impl/width_measurement.hpp"
#include "moire_pcl/measurement/shape_measurement.h"

#include <memory>

namespace moire_pcl {

template <typename PointT>
ShapeMeasurement<PointT>::ShapeMeasurement() : ShapeMeasurement(Params()) {}

template <typename PointT>
ShapeMeasurement<PointT>::ShapeMeasurement(const Params& params) {
  setParams(params);
}

template <typename PointT>
void ShapeMeasurement<PointT>::setParams(const Params& p) {
  // Let each part check its own settings now, not in the middle of a measurement.
  PlaneMeasurement<PointT>{p.plane};
  CylinderMeasurement<PointT>{p.cylinder_params};
  WidthMeasurement<PointT>{p.width_params};
  if (!(p.object_margin_m >= 0) || !(p.object_margin_sigmas >= 0))
    throw ParameterError("ShapeMeasurement: object_margin_m and object_margin_sigmas must be >= 0");
  if (p.reference_plane && !(p.reference_plane->head<3>().norm() > 0 && p.reference_plane->allFinite()))
    throw ParameterError("ShapeMeasurement: the reference plane needs a finite, non-zero normal");
  params_ = p;
}

template <typename PointT>
ShapeReport ShapeMeasurement<PointT>::compute() const {
  if (!input_) throw ParameterError("ShapeMeasurement: no input cloud (call setInputCloud)");
  const Params& p = params_;
  ShapeReport rep;
  rep.points = input_->size();
  const bool user_indices = indices_ && !fake_indices_;
  auto finite = std::make_shared<pcl::Indices>(finiteIndices(*input_, user_indices ? indices_.get() : nullptr));
  std::sort(finite->begin(), finite->end());
  finite->erase(std::unique(finite->begin(), finite->end()), finite->end());
  rep.finite_points = finite->size();

  PlaneMeasurement<PointT> planes(p.plane);
  planes.setInputCloud(input_);
  planes.setIndices(finite);

  // ---- reference plane
  rep.reference_given = p.reference_plane;
  if (p.reference_plane) {
    const Eigen::Vector4f given = normalizePlane(*p.reference_plane);
    if (p.refine_reference) {
      rep.reference = planes.refine(given);
      rep.reference_source = "given, refined on the cloud";
    }
    if (!p.refine_reference || !rep.reference.success) {
      const std::string why = rep.reference.reason;
      rep.reference = planeStatistics(*input_, *finite, given, p.plane.distance_threshold_m);
      rep.reference.success = true;  // a given plane is a reference even when no point lies on it
      rep.reference.coefficients = given;
      rep.reference_source = p.refine_reference ? "given (not refined: " + why + ")" : "given";
      rep.reference.reason.clear();
    }
  } else {
    rep.reference = planes.compute();
    rep.reference_source = "dominant plane";
  }

  // ---- object = points in front of the reference plane
  auto object = std::make_shared<pcl::Indices>();
  if (rep.reference.success) {
    rep.object_margin_m = p.object_margin_m;
    if (std::isfinite(rep.reference.rms_m)) rep.object_margin_m = std::max(rep.object_margin_m, p.object_margin_sigmas * rep.reference.rms_m);
    for (pcl::index_t i : *finite) {
      const double h = signedDistance(rep.reference.coefficients, input_->points[static_cast<std::size_t>(i)].getVector3fMap());
      if (h > rep.object_margin_m || (p.object_both_sides && h < -rep.object_margin_m)) object->push_back(i);
    }
  } else {
    *object = *finite;  // no reference plane: the whole cloud is the object
  }
  rep.object = *object;
  rep.object_points = object->size();

  if (p.planes) {
    rep.planes_requested = true;
    PlaneMeasurement<PointT> faces(p.plane);
    faces.setInputCloud(input_);
    faces.setIndices(object);
    rep.faces = faces.computePlanes(p.max_faces);
  }
  if (p.thickness) rep.thickness = planes.computeDistance(rep.reference);
  if (p.cylinder) {
    CylinderMeasurement<PointT> cyl(p.cylinder_params);
    cyl.setInputCloud(input_);
    cyl.setIndices(object);
    rep.cylinder = cyl.compute();
  }
  if (p.width) {
    WidthMeasurementParams wp = p.width_params;
    if (rep.reference.success) {
      const Eigen::Vector3f n = rep.reference.coefficients.head<3>();
      Eigen::Vector3f x = Eigen::Vector3f::UnitX() - n.x() * n;
      if (x.norm() < 1e-3f) x = Eigen::Vector3f::UnitY() - n.y() * n;  // plane facing along x
      wp.direction = x.normalized();
      wp.slice_axis = n.cross(wp.direction);
    }
    WidthMeasurement<PointT> w(wp);
    w.setInputCloud(input_);
    w.setIndices(object);
    rep.width = w.compute();
  }
  return rep;
}

}  // namespace moire_pcl
