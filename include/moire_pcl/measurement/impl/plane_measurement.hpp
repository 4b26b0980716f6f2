#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/measurement/plane_measurement.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

namespace moire_pcl {

namespace detail {

/// Fills centroid, RMS, peak-to-valley and ratio of `r` from its inliers and coefficients.
template <typename PointT>
void planeInlierStats(const pcl::PointCloud<PointT>& cloud, PlaneResult& r) {
  const std::size_t n = r.inliers.size();
  if (n == 0) return;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double s2 = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (pcl::index_t i : r.inliers) {
    const Eigen::Vector3f p = cloud.points[static_cast<std::size_t>(i)].getVector3fMap();
    sum += p.cast<double>();
    const double d = signedDistance(r.coefficients, p);
    s2 += d * d;
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  r.centroid = (sum / static_cast<double>(n)).cast<float>();
  r.rms_m = std::sqrt(s2 / static_cast<double>(n));
  r.peak_to_valley_m = hi - lo;
  r.inlier_ratio = r.candidates ? static_cast<double>(n) / static_cast<double>(r.candidates) : 0.0;
}

inline std::string percent(double ratio) {
  std::ostringstream s;
  s.precision(3);
  s << 100.0 * ratio << " %";
  return s.str();
}

/// Marks a result as not found: numbers back to NaN, inliers dropped, the reason kept.
inline void notFound(PlaneResult& r, const std::string& reason) {
  const std::size_t candidates = r.candidates;
  r = PlaneResult();
  r.candidates = candidates;
  r.reason = reason;
}

}  // namespace detail

template <typename PointT>
PlaneResult planeStatistics(const pcl::PointCloud<PointT>& cloud, const pcl::Indices& candidates,
                            const Eigen::Vector4f& plane, double threshold) {
  PlaneResult r;
  r.candidates = candidates.size();
  r.coefficients = normalizePlane(plane);
  if (!r.coefficients.allFinite()) {
    detail::notFound(r, "the given plane has no valid normal");
    return r;
  }
  for (pcl::index_t i : candidates) {
    const Eigen::Vector3f p = cloud.points[static_cast<std::size_t>(i)].getVector3fMap();
    if (p.allFinite() && std::abs(signedDistance(r.coefficients, p)) <= threshold) r.inliers.push_back(i);
  }
  std::sort(r.inliers.begin(), r.inliers.end());
  if (r.inliers.empty()) {
    const Eigen::Vector4f c = r.coefficients;
    detail::notFound(r, "no point lies within the threshold of the given plane");
    r.coefficients = c;  // the given plane is still the given plane
    return r;
  }
  detail::planeInlierStats(cloud, r);
  r.success = true;
  return r;
}

template <typename PointT>
PlaneMeasurement<PointT>::PlaneMeasurement() : PlaneMeasurement(Params()) {}

template <typename PointT>
PlaneMeasurement<PointT>::PlaneMeasurement(const Params& params) {
  setParams(params);
}

template <typename PointT>
void PlaneMeasurement<PointT>::setParams(const Params& p) {
  if (!(p.distance_threshold_m > 0) || p.max_iterations <= 0 || !(p.probability > 0 && p.probability < 1))
    throw ParameterError("PlaneMeasurement: distance_threshold_m > 0, max_iterations > 0 and 0 < probability < 1 are required");
  if (!(p.eps_angle_rad >= 0) || !(p.min_inlier_ratio >= 0 && p.min_inlier_ratio <= 1) || !(p.min_separation_m >= 0) ||
      !(p.reference_band_m > 0))
    throw ParameterError("PlaneMeasurement: eps_angle_rad >= 0, 0 <= min_inlier_ratio <= 1, min_separation_m >= 0 and "
                         "reference_band_m > 0 are required");
  if (p.axis && !(p.axis->norm() > 0)) throw ParameterError("PlaneMeasurement: the constraint axis must not be zero");
  params_ = p;
}

template <typename PointT>
pcl::Indices PlaneMeasurement<PointT>::candidates() const {
  if (!input_) throw ParameterError("PlaneMeasurement: no input cloud (call setInputCloud)");
  const bool user_indices = indices_ && !fake_indices_;
  pcl::Indices c = finiteIndices(*input_, user_indices ? indices_.get() : nullptr);
  std::sort(c.begin(), c.end());  // set operations below need ascending, unique indices
  c.erase(std::unique(c.begin(), c.end()), c.end());
  return c;
}

template <typename PointT>
PlaneResult PlaneMeasurement<PointT>::fit(const pcl::Indices& cand, const std::optional<Eigen::Vector3f>& axis) const {
  PlaneResult r;
  r.candidates = cand.size();
  const std::size_t need = std::max<std::size_t>(3, params_.min_inliers);
  if (cand.size() < need) {
    detail::notFound(r, "no plane: only " + std::to_string(cand.size()) + " finite points to search (need at least " +
                            std::to_string(need) + ")");
    return r;
  }
  pcl::SACSegmentation<PointT> seg;  // random = false: PCL's fixed sampler seed
  seg.setModelType(axis ? pcl::SACMODEL_PERPENDICULAR_PLANE : pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(params_.distance_threshold_m);
  seg.setMaxIterations(params_.max_iterations);
  seg.setProbability(params_.probability);
  seg.setOptimizeCoefficients(params_.optimize_coefficients);
  if (axis) {
    seg.setAxis(axis->normalized());
    seg.setEpsAngle(params_.eps_angle_rad);
  }
  auto idx = std::make_shared<pcl::Indices>(cand);
  seedOrder(*idx, params_.seed);
  seg.setInputCloud(input_);
  seg.setIndices(idx);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeffs;
  seg.segment(inliers, coeffs);
  if (coeffs.values.size() != 4 || inliers.indices.empty()) {
    detail::notFound(r, std::string("no plane: RANSAC found no model") + (axis ? " within the axis constraint" : "") +
                            " among " + std::to_string(cand.size()) + " points");
    return r;
  }
  r.coefficients = normalizePlane(Eigen::Vector4f(coeffs.values[0], coeffs.values[1], coeffs.values[2], coeffs.values[3]));
  if (!r.coefficients.allFinite()) {
    detail::notFound(r, "no plane: RANSAC returned a degenerate model");
    return r;
  }
  r.inliers = std::move(inliers.indices);
  std::sort(r.inliers.begin(), r.inliers.end());
  detail::planeInlierStats(*input_, r);
  if (axis) {
    const double c = std::abs(static_cast<double>(r.coefficients.head<3>().dot(axis->normalized())));
    r.axis_angle_rad = std::acos(std::min(1.0, c));
  }
  if (r.inliers.size() < need || r.inlier_ratio < params_.min_inlier_ratio) {
    std::ostringstream s;
    s << "no plane: the best one holds " << r.inliers.size() << " of " << cand.size() << " points ("
      << detail::percent(r.inlier_ratio) << "); at least " << need << " and " << detail::percent(params_.min_inlier_ratio)
      << " are required";
    detail::notFound(r, s.str());
    return r;
  }
  r.success = true;
  return r;
}

template <typename PointT>
PlaneResult PlaneMeasurement<PointT>::compute() const {
  return fit(candidates(), params_.axis);
}

template <typename PointT>
std::vector<PlaneResult> PlaneMeasurement<PointT>::computePlanes(std::size_t max_planes) const {
  std::vector<PlaneResult> out;
  pcl::Indices rest = candidates();
  for (std::size_t k = 0; k < max_planes; ++k) {
    PlaneResult r = fit(rest, params_.axis);
    if (!r.success) {
      if (out.empty()) out.push_back(std::move(r));
      break;
    }
    pcl::Indices next;
    next.reserve(rest.size());
    std::set_difference(rest.begin(), rest.end(), r.inliers.begin(), r.inliers.end(), std::back_inserter(next));
    rest.swap(next);
    out.push_back(std::move(r));
  }
  return out;
}

template <typename PointT>
PlaneResult PlaneMeasurement<PointT>::refine(const Eigen::Vector4f& prior_plane) const {
  const Eigen::Vector4f prior = normalizePlane(prior_plane);
  PlaneResult r;
  if (!prior.allFinite()) {
    detail::notFound(r, "the given plane has no valid normal");
    return r;
  }
  const pcl::Indices all = candidates();
  pcl::Indices near;
  for (pcl::index_t i : all)
    if (std::abs(signedDistance(prior, input_->points[static_cast<std::size_t>(i)].getVector3fMap())) <= params_.reference_band_m)
      near.push_back(i);
  r = fit(near, Eigen::Vector3f(prior.head<3>()));
  if (!r.success) {
    std::ostringstream s;
    s << "the given plane could not be refined: " << near.size() << " of " << all.size() << " points lie within "
      << params_.reference_band_m * 1e3 << " mm of it (" << r.reason << ")";
    r.reason = s.str();
  }
  r.candidates = all.size();
  if (r.success) r.inlier_ratio = all.empty() ? 0.0 : static_cast<double>(r.inliers.size()) / all.size();
  return r;
}

template <typename PointT>
PlaneDistanceResult PlaneMeasurement<PointT>::computeDistance(const PlaneResult& reference) const {
  PlaneDistanceResult d;
  d.reference = reference;
  if (!reference.success || !reference.coefficients.allFinite()) {
    d.reason = "no reference plane" + (reference.reason.empty() ? std::string() : ": " + reference.reason);
    return d;
  }
  const Eigen::Vector4f ref = normalizePlane(reference.coefficients);
  pcl::Indices rest;
  {
    pcl::Indices all = candidates();
    pcl::Indices off;
    std::set_difference(all.begin(), all.end(), reference.inliers.begin(), reference.inliers.end(), std::back_inserter(off));
    for (pcl::index_t i : off)
      if (std::abs(signedDistance(ref, input_->points[static_cast<std::size_t>(i)].getVector3fMap())) >= params_.min_separation_m)
        rest.push_back(i);
  }
  d.face = fit(rest, Eigen::Vector3f(ref.head<3>()));
  if (!d.face.success) {
    d.reason = "no face parallel to the reference plane: " + d.face.reason;
    return d;
  }
  double sum = 0, s2 = 0;
  for (pcl::index_t i : d.face.inliers) {
    const double h = signedDistance(ref, input_->points[static_cast<std::size_t>(i)].getVector3fMap());
    sum += h;
    s2 += h * h;
  }
  const double n = static_cast<double>(d.face.inliers.size());
  d.distance_m = sum / n;
  d.distance_std_m = std::sqrt(std::max(0.0, s2 / n - d.distance_m * d.distance_m));
  d.angle_rad = std::acos(std::min(1.0, std::abs(static_cast<double>(d.face.coefficients.head<3>().dot(ref.head<3>())))));
  d.success = true;
  return d;
}

}  // namespace moire_pcl
