#pragma once
/// \file Keeps (or, negative, removes) the points within a distance of a plane: by default the
/// rig's reference plane, so `setNegative(true)` leaves the objects standing in front of it.
/// A pcl::FilterIndices: keep-organized, removed indices, in-place filtering all work as PCL's.
#include "moire_pcl/common/precompile.h"  // PCL_NO_PRECOMPILE -> MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <pcl/filters/filter_indices.h>

#include <Eigen/Core>

namespace moire_pcl {

template <typename PointT>
class ReferencePlaneFilter : public pcl::FilterIndices<PointT> {
  using Base = pcl::FilterIndices<PointT>;

 public:
  using Ptr = std::shared_ptr<ReferencePlaneFilter<PointT>>;
  using ConstPtr = std::shared_ptr<const ReferencePlaneFilter<PointT>>;

  explicit ReferencePlaneFilter(bool extract_removed_indices = false);

  /// a x + b y + c z + d = 0 in the cloud's frame, metres (the normal is normalised here).
  void setPlane(const Eigen::Vector4f& coefficients);
  /// The rig's reference plane (mm in the rig file, metres here); throws RigError when the rig
  /// has none.
  void setPlaneFromRig(const StereoMoireRig& rig);
  const Eigen::Vector4f& getPlane() const { return plane_; }
  /// Points with |distance| <= threshold are "on the plane" (kept; removed when negative).
  void setDistanceThreshold(float metres) { threshold_ = metres; }
  float getDistanceThreshold() const { return threshold_; }

 protected:
  using Base::filter_name_;
  using Base::indices_;
  using Base::input_;
  using Base::negative_;
  using Base::extract_removed_indices_;
  using Base::removed_indices_;
  void applyFilter(pcl::Indices& indices) override;

 private:
  Eigen::Vector4f plane_ = Eigen::Vector4f(0, 0, -1, 0.55f);
  float threshold_ = 0.005f;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE  // or PCL_NO_PRECOMPILE: common/precompile.h
#include "moire_pcl/filters/impl/reference_plane_filter.hpp"
#endif
