#pragma once
/// \file Small helpers shared by the measurement classes: the finite points of a cloud (the
/// reconstruction's clouds are organized with NaN holes), plane orientation and the seeded
/// candidate order that makes RANSAC runs repeatable per seed.
#include <pcl/point_cloud.h>
#include <pcl/types.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

namespace moire_pcl {

/// NaN, for results that hold no number ("not found" never carries a plausible value).
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Indices of the finite points of `cloud` among `indices` (all points when `indices` is null).
/// Out-of-range indices are skipped.
template <typename PointT>
pcl::Indices finiteIndices(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices = nullptr) {
  pcl::Indices out;
  auto finite = [&](pcl::index_t i) {
    const PointT& p = cloud.points[static_cast<std::size_t>(i)];
    return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  };
  if (indices) {
    out.reserve(indices->size());
    for (pcl::index_t i : *indices)
      if (i >= 0 && static_cast<std::size_t>(i) < cloud.size() && finite(i)) out.push_back(i);
  } else {
    out.reserve(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (finite(static_cast<pcl::index_t>(i))) out.push_back(static_cast<pcl::index_t>(i));
  }
  return out;
}

/// The plane (a, b, c, d) with a unit normal, oriented so that `viewpoint` is on its positive
/// side (a x + b y + c z + d > 0 there): "in front of the plane" means towards the sensor.
/// Returns NaNs for a zero normal.
inline Eigen::Vector4f normalizePlane(const Eigen::Vector4f& plane, const Eigen::Vector3f& viewpoint = Eigen::Vector3f::Zero()) {
  const float n = plane.head<3>().norm();
  if (!(n > 0) || !std::isfinite(n)) return Eigen::Vector4f::Constant(kNaNf);
  Eigen::Vector4f p = plane / n;
  if (p.head<3>().dot(viewpoint) + p[3] < 0) p = -p;
  return p;
}

/// Signed distance of `x` from the plane (positive on the normal's side).
inline double signedDistance(const Eigen::Vector4f& plane, const Eigen::Vector3f& x) {
  return static_cast<double>(plane.head<3>().dot(x) + plane[3]);
}

/// Puts `indices` into the order a seed gives: seed 0 keeps them (PCL's samplers are seeded with
/// the fixed 12345, so the run is repeatable); any other seed permutes them with std::mt19937_64,
/// which changes the samples RANSAC draws, repeatably for that seed.
inline void seedOrder(pcl::Indices& indices, std::uint64_t seed) {
  if (seed == 0) return;
  std::mt19937_64 rng(seed);
  for (std::size_t i = indices.size(); i > 1; --i) {
    std::uniform_int_distribution<std::size_t> pick(0, i - 1);
    std::swap(indices[i - 1], indices[pick(rng)]);
  }
}

}  // namespace moire_pcl
