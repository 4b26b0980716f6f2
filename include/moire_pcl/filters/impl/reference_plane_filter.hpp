#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/filters/reference_plane_filter.h"

#include <cmath>

namespace moire_pcl {

template <typename PointT>
ReferencePlaneFilter<PointT>::ReferencePlaneFilter(bool extract_removed_indices) : Base(extract_removed_indices) {
  filter_name_ = "ReferencePlaneFilter";
}

template <typename PointT>
void ReferencePlaneFilter<PointT>::setPlane(const Eigen::Vector4f& c) {
  const float n = c.head<3>().norm();
  if (!(n > 0) || !c.allFinite()) throw ParameterError("ReferencePlaneFilter: the plane needs a finite, non-zero normal");
  plane_ = c / n;
}

template <typename PointT>
void ReferencePlaneFilter<PointT>::setPlaneFromRig(const StereoMoireRig& rig) {
  if (!rig.referencePlane()) throw RigError("reference_plane", "the rig has no reference plane");
  const Eigen::Vector4d& p = *rig.referencePlane();
  setPlane(Eigen::Vector4f(float(p[0]), float(p[1]), float(p[2]), float(p[3] * 1e-3)));
}

template <typename PointT>
void ReferencePlaneFilter<PointT>::applyFilter(pcl::Indices& indices) {
  indices.clear();
  indices.reserve(indices_->size());
  removed_indices_->clear();
  for (const auto i : *indices_) {
    const PointT& p = (*input_)[i];
    // Non-finite points are never kept, whatever the side (as pcl::PassThrough).
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      if (extract_removed_indices_) removed_indices_->push_back(i);
      continue;
    }
    const float d = plane_[0] * p.x + plane_[1] * p.y + plane_[2] * p.z + plane_[3];
    const bool on_plane = std::abs(d) <= threshold_;
    if (on_plane != negative_) indices.push_back(i);
    else if (extract_removed_indices_) removed_indices_->push_back(i);
  }
}

}  // namespace moire_pcl

#define MOIRE_PCL_INSTANTIATE_ReferencePlaneFilter(T) template class moire_pcl::ReferencePlaneFilter<T>;
