#pragma once
/// \file Removes points whose depth is off their edge curve by about a fringe order: the
/// signature of a wrong fringe order. Works on organized clouds from the reconstruction, whose
/// points lie along stripe edges: each point is compared with the points of the same edge in the
/// rows above and below (same column within a few pixels). A point whose inverse depth differs
/// from their median by more than `tolerance` of one fringe-order step is removed.
/// A pcl::FilterIndices (negative, keep-organized, removed indices as in PCL).
#include "moire_pcl/common/precompile.h"  // PCL_NO_PRECOMPILE -> MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <pcl/filters/filter_indices.h>

namespace moire_pcl {

template <typename PointT>
class FringeOrderFilter : public pcl::FilterIndices<PointT> {
  using Base = pcl::FilterIndices<PointT>;

 public:
  using Ptr = std::shared_ptr<FringeOrderFilter<PointT>>;
  using ConstPtr = std::shared_ptr<const FringeOrderFilter<PointT>>;

  explicit FringeOrderFilter(bool extract_removed_indices = false);

  /// Change of 1/z between neighbouring fringe orders of one edge type, in 1/m.
  void setOrderStep(float inverse_depth_per_m) { step_ = inverse_depth_per_m; }
  /// The order step of a rig: the median 1/z spacing of consecutive same-type light planes
  /// along the left camera's central ray, within [min_depth, max_depth] (mm).
  void setOrderStepFromRig(const StereoMoireRig& rig, double min_depth_mm = 150, double max_depth_mm = 3000);
  float getOrderStep() const { return step_; }
  /// Rows compared above and below (default 3) and the column slack of an edge (default 2 px).
  void setWindow(int rows, int columns) {
    rows_ = rows;
    cols_ = columns;
  }
  /// Fraction of an order step that marks a point as off its curve (default 0.5).
  void setTolerance(float fraction) { tolerance_ = fraction; }
  /// Neighbours needed to judge a point (default 2); points with fewer are kept.
  void setMinNeighbours(int n) { min_neighbours_ = n; }

 protected:
  using Base::filter_name_;
  using Base::indices_;
  using Base::input_;
  using Base::negative_;
  using Base::extract_removed_indices_;
  using Base::removed_indices_;
  void applyFilter(pcl::Indices& indices) override;

 private:
  float step_ = 0;
  int rows_ = 3, cols_ = 2, min_neighbours_ = 2;
  float tolerance_ = 0.5f;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE  // or PCL_NO_PRECOMPILE: common/precompile.h
#include "moire_pcl/filters/impl/fringe_order_filter.hpp"
#endif
