#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/filters/fringe_order_filter.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace moire_pcl {

template <typename PointT>
FringeOrderFilter<PointT>::FringeOrderFilter(bool extract_removed_indices) : Base(extract_removed_indices) {
  filter_name_ = "FringeOrderFilter";
}

template <typename PointT>
void FringeOrderFilter<PointT>::setOrderStepFromRig(const StereoMoireRig& rig, double zmin, double zmax) {
  std::vector<double> steps;
  const Eigen::Vector3d o = Eigen::Vector3d::Zero(), dir = Eigen::Vector3d::UnitZ();
  for (EdgeType t : {EdgeType::Rising, EdgeType::Falling}) {
    double prev = std::nan("");
    for (const LightPlane& lp : rig.lightPlanes()) {
      if (lp.edge != t) continue;
      const double z = lp.intersect(o, dir);
      if (std::isfinite(z) && z >= zmin && z <= zmax) {
        if (std::isfinite(prev)) steps.push_back(std::abs(1.0 / z - 1.0 / prev) * 1e3);  // 1/mm -> 1/m
        prev = z;
      } else {
        prev = std::nan("");
      }
    }
  }
  if (steps.empty()) throw RigError("light_planes", "no two same-type light planes cross the working range");
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  step_ = static_cast<float>(steps[steps.size() / 2]);
}

template <typename PointT>
void FringeOrderFilter<PointT>::applyFilter(pcl::Indices& indices) {
  indices.clear();
  removed_indices_->clear();
  if (!input_->isOrganized())
    throw ParameterError("FringeOrderFilter needs an organized cloud (points on the image grid)");
  if (!(step_ > 0)) throw ParameterError("FringeOrderFilter: set the order step (setOrderStep / setOrderStepFromRig)");
  const int W = static_cast<int>(input_->width), H = static_cast<int>(input_->height);
  std::vector<float> inv;
  inv.reserve(2 * rows_ * (2 * cols_ + 1));
  auto finite = [](const PointT& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && p.z > 0; };
  for (const auto i : *indices_) {
    const PointT& p = (*input_)[i];
    if (!finite(p)) {
      if (extract_removed_indices_) removed_indices_->push_back(i);
      continue;
    }
    const int u = static_cast<int>(i % W), v = static_cast<int>(i / W);
    inv.clear();
    for (int dv = -rows_; dv <= rows_; ++dv) {
      const int r = v + dv;
      if (dv == 0 || r < 0 || r >= H) continue;
      // The nearest point of this row within the column slack: the same edge curve.
      int best = -1;
      for (int du = 0; du <= cols_ && best < 0; ++du)
        for (int s : {-1, 1}) {
          const int c = u + s * du;
          if (c >= 0 && c < W && finite(input_->at(c, r))) {
            best = c;
            break;
          }
        }
      if (best >= 0) inv.push_back(1.0f / input_->at(best, r).z);
    }
    bool off = false;
    if (static_cast<int>(inv.size()) >= min_neighbours_) {
      std::nth_element(inv.begin(), inv.begin() + inv.size() / 2, inv.end());
      off = std::abs(1.0f / p.z - inv[inv.size() / 2]) > tolerance_ * step_;
    }
    if (off == negative_) indices.push_back(i);
    else if (extract_removed_indices_) removed_indices_->push_back(i);
  }
}

}  // namespace moire_pcl

#define MOIRE_PCL_INSTANTIATE_FringeOrderFilter(T) template class moire_pcl::FringeOrderFilter<T>;
