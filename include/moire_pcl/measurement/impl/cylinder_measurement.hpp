#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/measurement/cylinder_measurement.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/common/io.h>
#include <pcl/features/integral_image_normal.h>
#include <pcl/features/normal_3d.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/sample_consensus/sac_model_cylinder.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <vector>

namespace moire_pcl {

namespace detail {

/// Radial distance of p from the axis through c along unit d.
inline double radialDistance(const Eigen::Vector3f& p, const Eigen::Vector3f& c, const Eigen::Vector3f& d) {
  return static_cast<double>((p - c).cross(d).norm());
}

inline void notFound(CylinderResult& r, const std::string& reason) {
  CylinderResult e;
  e.candidates = r.candidates;
  e.normals_used = r.normals_used;
  e.normals = r.normals;
  e.pcl_radius_m = r.pcl_radius_m;
  e.reason = reason;
  r = std::move(e);
}

/// Fraction of the points `idx` (ascending) of an organized cloud whose right and lower
/// neighbours on the image grid are among them too: ~1 for a dense surface, 0 for the sparse
/// stripe clouds (and for a single stripe, whose bounding box it would fill).
inline double gridDensity(const pcl::Indices& idx, std::uint32_t width) {
  if (idx.empty() || width == 0) return 0.0;
  std::size_t dense = 0;
  for (pcl::index_t i : idx) {
    const bool right = (i + 1) % static_cast<pcl::index_t>(width) != 0 && std::binary_search(idx.begin(), idx.end(), i + 1);
    const bool down = std::binary_search(idx.begin(), idx.end(), i + static_cast<pcl::index_t>(width));
    if (right && down) ++dense;
  }
  return static_cast<double>(dense) / static_cast<double>(idx.size());
}

/// Least squares cylinder in double precision on a minimal parametrisation around a current
/// model (axis point c0, unit direction d0): x = (a, b, alpha, beta, r), c = c0 + a u + b v,
/// d = normalise(d0 + alpha u + beta v); residual_i = |(p_i - c) x d| - r. PCL's own optimiser
/// works in float on the 7 redundant coefficients and stops ~0.1 mm from the optimum on
/// clouds half a metre from the origin; this is Eigen's Levenberg-Marquardt on 5 parameters.
struct CylinderFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  CylinderFunctor(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& c0_, const Eigen::Vector3d& d0_)
      : p(pts), c0(c0_), d0(d0_), u(d0_.unitOrthogonal()), v(d0_.cross(u)) {}
  int inputs() const { return 5; }
  int values() const { return static_cast<int>(p.size()); }
  void model(const Eigen::VectorXd& x, Eigen::Vector3d& c, Eigen::Vector3d& d) const {
    c = c0 + x[0] * u + x[1] * v;
    d = (d0 + x[2] * u + x[3] * v).normalized();
  }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    Eigen::Vector3d c, d;
    model(x, c, d);
    for (std::size_t i = 0; i < p.size(); ++i) f[static_cast<Eigen::Index>(i)] = (p[i] - c).cross(d).norm() - x[4];
    return 0;
  }
  const std::vector<Eigen::Vector3d>& p;
  Eigen::Vector3d c0, d0, u, v;
};

/// Refines model m (7 PCL coefficients) on the points `in`; returns false when it cannot.
template <typename PointT>
bool refineCylinder(const pcl::PointCloud<PointT>& cloud, const pcl::Indices& in, Eigen::VectorXf& m) {
  if (in.size() < 6) return false;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(in.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (pcl::index_t i : in) {
    pts.push_back(cloud.points[static_cast<std::size_t>(i)].getVector3fMap().template cast<double>());
    mean += pts.back();
  }
  mean /= static_cast<double>(pts.size());
  Eigen::Vector3d d0 = m.segment<3>(3).cast<double>().normalized();
  Eigen::Vector3d c0 = m.head<3>().cast<double>();
  c0 += d0 * d0.dot(mean - c0);  // axis point nearest the points' centroid
  CylinderFunctor f(pts, c0, d0);
  Eigen::NumericalDiff<CylinderFunctor> nd(f);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<CylinderFunctor>> lm(nd);
  Eigen::VectorXd x(5);
  x << 0, 0, 0, 0, std::abs(static_cast<double>(m[6]));
  lm.minimize(x);
  Eigen::Vector3d c, d;
  f.model(x, c, d);
  if (!x.allFinite() || !c.allFinite() || !d.allFinite()) return false;
  m.head<3>() = c.cast<float>();
  m.segment<3>(3) = d.cast<float>();
  m[6] = static_cast<float>(std::abs(x[4]));
  return true;
}

}  // namespace detail

template <typename PointT>
CylinderMeasurement<PointT>::CylinderMeasurement() : CylinderMeasurement(Params()) {}

template <typename PointT>
CylinderMeasurement<PointT>::CylinderMeasurement(const Params& params) {
  setParams(params);
}

template <typename PointT>
void CylinderMeasurement<PointT>::setParams(const Params& p) {
  if (!(p.distance_threshold_m > 0) || p.max_iterations <= 0 || !(p.probability > 0 && p.probability < 1))
    throw ParameterError("CylinderMeasurement: distance_threshold_m > 0, max_iterations > 0 and 0 < probability < 1 are required");
  if (!(p.normal_distance_weight >= 0 && p.normal_distance_weight <= 1))
    throw ParameterError("CylinderMeasurement: normal_distance_weight must be in [0, 1]");
  if (!(p.radius_min_m >= 0) || !(p.radius_max_m > p.radius_min_m))
    throw ParameterError("CylinderMeasurement: 0 <= radius_min_m < radius_max_m is required");
  if (!(p.normal_radius_m > 0) && p.normal_k < 3)
    throw ParameterError("CylinderMeasurement: normal_radius_m > 0 or normal_k >= 3 is required");
  if (!(p.eps_angle_rad >= 0) || !(p.min_inlier_ratio >= 0 && p.min_inlier_ratio <= 1) || !(p.min_arc_rad >= 0) ||
      !(p.arc_end_margin_rad >= 0) || !(p.integral_smoothing_px > 0) || !(p.integral_max_depth_change > 0))
    throw ParameterError("CylinderMeasurement: angles, ratios and integral-image settings must be non-negative "
                         "(smoothing and depth change positive)");
  if (p.axis && !(p.axis->norm() > 0)) throw ParameterError("CylinderMeasurement: the constraint axis must not be zero");
  params_ = p;
}

template <typename PointT>
CylinderResult CylinderMeasurement<PointT>::compute() const {
  if (!input_) throw ParameterError("CylinderMeasurement: no input cloud (call setInputCloud)");
  const Params& p = params_;
  CylinderResult r;
  const bool user_indices = indices_ && !fake_indices_;
  pcl::Indices cand = finiteIndices(*input_, user_indices ? indices_.get() : nullptr);
  std::sort(cand.begin(), cand.end());
  cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
  r.candidates = cand.size();
  const std::size_t need = std::max<std::size_t>(10, p.min_inliers);
  if (cand.size() < need) {
    detail::notFound(r, "no cylinder: only " + std::to_string(cand.size()) + " finite points to search (need at least " +
                            std::to_string(need) + ")");
    return r;
  }

  // ---- normals, aligned with cand
  NormalMethod method = p.normals;
  if (method == NormalMethod::Auto)
    method = input_->isOrganized() && detail::gridDensity(cand, input_->width) >= p.integral_min_fill ? NormalMethod::IntegralImage
                                                                                                   : NormalMethod::KdTree;
  r.normals = method;
  pcl::PointCloud<pcl::Normal> normals;
  if (method == NormalMethod::IntegralImage) {
    if (!input_->isOrganized()) {
      detail::notFound(r, "no cylinder: integral-image normals need an organized cloud");
      return r;
    }
    // Points outside the candidates become holes, so that no window mixes in the background.
    auto masked = std::make_shared<pcl::PointCloud<PointT>>(*input_);
    std::vector<char> keep(input_->size(), 0);
    for (pcl::index_t i : cand) keep[static_cast<std::size_t>(i)] = 1;
    for (std::size_t i = 0; i < masked->size(); ++i)
      if (!keep[i]) masked->points[i].x = masked->points[i].y = masked->points[i].z = kNaNf;
    pcl::IntegralImageNormalEstimation<PointT, pcl::Normal> ne;
    ne.setNormalEstimationMethod(pcl::IntegralImageNormalEstimation<PointT, pcl::Normal>::COVARIANCE_MATRIX);
    ne.setNormalSmoothingSize(p.integral_smoothing_px);
    ne.setMaxDepthChangeFactor(p.integral_max_depth_change);
    ne.setInputCloud(masked);
    pcl::PointCloud<pcl::Normal> full;
    ne.compute(full);
    normals.resize(cand.size());
    for (std::size_t k = 0; k < cand.size(); ++k) normals.points[k] = full.points[static_cast<std::size_t>(cand[k])];
  } else {
    auto sub = std::make_shared<pcl::PointCloud<PointT>>();
    pcl::copyPointCloud(*input_, cand, *sub);
    pcl::NormalEstimation<PointT, pcl::Normal> ne;
    ne.setInputCloud(sub);
    ne.setSearchMethod(std::make_shared<pcl::search::KdTree<PointT>>());
    if (p.normal_radius_m > 0) ne.setRadiusSearch(p.normal_radius_m);
    else ne.setKSearch(p.normal_k);
    ne.compute(normals);
  }

  // ---- RANSAC on the candidates with a finite normal
  pcl::Indices used;  // positions in cand
  for (std::size_t k = 0; k < cand.size(); ++k)
    if (normals.points[k].getNormalVector3fMap().allFinite()) used.push_back(static_cast<pcl::index_t>(k));
  r.normals_used = used.size();
  if (used.size() < need) {
    detail::notFound(r, "no cylinder: only " + std::to_string(used.size()) + " of " + std::to_string(cand.size()) +
                            " points have a normal (" + toString(method) + " normals)");
    return r;
  }
  auto pts = std::make_shared<pcl::PointCloud<PointT>>();
  auto nrm = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  pts->reserve(used.size());
  nrm->reserve(used.size());
  for (pcl::index_t k : used) {
    pts->push_back(input_->points[static_cast<std::size_t>(cand[static_cast<std::size_t>(k)])]);
    nrm->push_back(normals.points[static_cast<std::size_t>(k)]);
  }
  auto order = std::make_shared<pcl::Indices>(pts->size());
  for (std::size_t i = 0; i < order->size(); ++i) (*order)[i] = static_cast<pcl::index_t>(i);
  seedOrder(*order, p.seed);

  pcl::SACSegmentationFromNormals<PointT, pcl::Normal> seg;  // random = false: fixed sampler seed
  seg.setModelType(pcl::SACMODEL_CYLINDER);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setNormalDistanceWeight(p.normal_distance_weight);
  seg.setDistanceThreshold(p.distance_threshold_m);
  seg.setMaxIterations(p.max_iterations);
  seg.setProbability(p.probability);
  seg.setRadiusLimits(p.radius_min_m, p.radius_max_m);
  seg.setOptimizeCoefficients(true);
  if (p.axis) {
    seg.setAxis(p.axis->normalized());
    seg.setEpsAngle(p.eps_angle_rad);
  }
  seg.setInputCloud(pts);
  seg.setInputNormals(nrm);
  seg.setIndices(order);
  pcl::PointIndices sac_inliers;
  pcl::ModelCoefficients coeffs;
  seg.segment(sac_inliers, coeffs);
  if (coeffs.values.size() != 7 || sac_inliers.indices.empty()) {
    std::ostringstream m;
    m << "no cylinder: RANSAC found no model with a radius in [" << p.radius_min_m * 1e3 << ", " << p.radius_max_m * 1e3
      << "] mm among " << used.size() << " points";
    detail::notFound(r, m.str());
    return r;
  }
  Eigen::VectorXf c = Eigen::Map<const Eigen::VectorXf>(coeffs.values.data(), 7);
  r.pcl_radius_m = c[6];
  if (!c.allFinite() || !(c.segment<3>(3).norm() > 0)) {
    detail::notFound(r, "no cylinder: RANSAC returned a degenerate model");
    return r;
  }
  c.segment<3>(3).normalize();
  c[6] = std::abs(c[6]);  // PCL #5633: the optimiser may flip the radius's sign

  // ---- refinement by distance alone (PR #6338: do not keep the normal-weighted radius)
  auto selectInliers = [&](const Eigen::VectorXf& m) {
    pcl::Indices in;
    const Eigen::Vector3f c0 = m.head<3>(), d = m.segment<3>(3);
    for (pcl::index_t i : cand)
      if (std::abs(detail::radialDistance(input_->points[static_cast<std::size_t>(i)].getVector3fMap(), c0, d) - m[6]) <=
          p.distance_threshold_m)
        in.push_back(i);
    return in;
  };
  auto meanRadius = [&](const Eigen::VectorXf& m, const pcl::Indices& in) {
    double s = 0;
    for (pcl::index_t i : in) s += detail::radialDistance(input_->points[static_cast<std::size_t>(i)].getVector3fMap(), m.head<3>(), m.segment<3>(3));
    return in.empty() ? kNaN : s / static_cast<double>(in.size());
  };
  pcl::Indices inl;
  if (p.refine_radius) {
    // Alternating: select by distance, least squares on the selection (double precision), radius =
    // mean radial distance.
    auto polish = [&](Eigen::VectorXf m, pcl::Indices start) {
      pcl::Indices in = start.empty() ? selectInliers(m) : std::move(start);
      for (int round = 0; round < 4; ++round) {
        Eigen::VectorXf refined = m;
        if (!detail::refineCylinder(*input_, in, refined)) break;
        m = refined;
        m[6] = static_cast<float>(meanRadius(m, in));
        pcl::Indices next = selectInliers(m);
        const bool same = next == in;
        in = std::move(next);
        if (same) break;
      }
      if (!in.empty()) m[6] = static_cast<float>(meanRadius(m, in));
      in = selectInliers(m);
      return std::make_pair(m, in);
    };
    auto best = polish(c, {});
    // RANSAC's hypotheses come from two points and their normals; on stripe clouds the normals
    // of the outer stripes are biased, and the best hypothesis may pass through two stripes only.
    // Its axis direction is still good (normals rotated about the axis keep their cross product
    // along it), so the cross-section is fitted on its own: the points projected along the axis,
    // a circle by RANSAC (SACMODEL_CIRCLE2D; three stripes are three clusters on one circle).
    // The result is kept when it explains more points.
    if (p.cross_section_circle && best.second.size() < cand.size()) {
      const Eigen::VectorXf& bm = best.first;
      const Eigen::Vector3f d = Eigen::Vector3f(bm[3], bm[4], bm[5]).normalized(), u = d.unitOrthogonal(), v = d.cross(u);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (pcl::index_t i : cand) mean += input_->points[static_cast<std::size_t>(i)].getVector3fMap().template cast<double>();
      const Eigen::Vector3f o = (mean / static_cast<double>(cand.size())).cast<float>();
      auto flat = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
      flat->reserve(cand.size());
      for (pcl::index_t i : cand) {
        const Eigen::Vector3f q = input_->points[static_cast<std::size_t>(i)].getVector3fMap() - o;
        flat->push_back(pcl::PointXYZ(q.dot(u), q.dot(v), 0.0f));
      }
      auto order2 = std::make_shared<pcl::Indices>(flat->size());
      for (std::size_t i = 0; i < order2->size(); ++i) (*order2)[i] = static_cast<pcl::index_t>(i);
      seedOrder(*order2, p.seed);
      pcl::SACSegmentation<pcl::PointXYZ> circle;
      circle.setModelType(pcl::SACMODEL_CIRCLE2D);
      circle.setMethodType(pcl::SAC_RANSAC);
      circle.setDistanceThreshold(p.distance_threshold_m);
      circle.setMaxIterations(p.max_iterations);
      circle.setProbability(p.probability);
      circle.setRadiusLimits(p.radius_min_m, p.radius_max_m);
      circle.setOptimizeCoefficients(true);
      circle.setInputCloud(flat);
      circle.setIndices(order2);
      pcl::PointIndices cin;
      pcl::ModelCoefficients cc;
      circle.segment(cin, cc);
      if (cc.values.size() == 3 && !cin.indices.empty() && std::isfinite(cc.values[2])) {
        Eigen::VectorXf m(7);
        m.head<3>() = o + cc.values[0] * u + cc.values[1] * v;
        m.segment<3>(3) = d;
        m[6] = std::abs(cc.values[2]);
        const auto alt = polish(m, {});
        if (alt.second.size() > best.second.size()) best = alt;
      }
    }
    c = best.first;
    inl = std::move(best.second);
  } else {
    for (pcl::index_t k : sac_inliers.indices) inl.push_back(cand[static_cast<std::size_t>(used[static_cast<std::size_t>(k)])]);
    std::sort(inl.begin(), inl.end());
  }

  // ---- statistics
  const Eigen::Vector3f c0 = c.head<3>();
  Eigen::Vector3f d = c.segment<3>(3);
  int big = 0;
  d.cwiseAbs().maxCoeff(&big);
  if (d[big] < 0) d = -d;
  const double radius = c[6];
  const std::size_t n = inl.size();
  r.inlier_ratio = static_cast<double>(n) / static_cast<double>(cand.size());
  if (n < need || r.inlier_ratio < p.min_inlier_ratio) {
    std::ostringstream s;
    s << "no cylinder: the best one holds " << n << " of " << cand.size() << " points (" << 100.0 * r.inlier_ratio
      << " %); at least " << need << " and " << 100.0 * p.min_inlier_ratio << " % are required";
    detail::notFound(r, s.str());
    return r;
  }
  if (!(radius >= p.radius_min_m && radius <= p.radius_max_m)) {
    std::ostringstream s;
    s << "no cylinder: the refined radius " << radius * 1e3 << " mm is outside the search limits [" << p.radius_min_m * 1e3
      << ", " << p.radius_max_m * 1e3 << "] mm";
    detail::notFound(r, s.str());
    return r;
  }
  const Eigen::Vector3f u = d.unitOrthogonal(), v = d.cross(u);
  std::vector<double> ang;
  ang.reserve(n);
  double tmin = std::numeric_limits<double>::infinity(), tmax = -tmin, s2 = 0;
  for (pcl::index_t i : inl) {
    const Eigen::Vector3f q = input_->points[static_cast<std::size_t>(i)].getVector3fMap() - c0;
    const double t = q.dot(d);
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    const Eigen::Vector3f radial = q - static_cast<float>(t) * d;
    ang.push_back(std::atan2(static_cast<double>(radial.dot(v)), static_cast<double>(radial.dot(u))));
    const double e = radial.norm() - radius;
    s2 += e * e;
  }
  // Covered arc: the circle minus its largest empty gap.
  std::sort(ang.begin(), ang.end());
  double gap = ang.front() + 2 * M_PI - ang.back();
  double start = ang.front();
  for (std::size_t k = 1; k < ang.size(); ++k)
    if (ang[k] - ang[k - 1] > gap) {
      gap = ang[k] - ang[k - 1];
      start = ang[k];
    }
  const double arc = 2 * M_PI - gap;
  const double margin = std::max(p.arc_end_margin_rad, 1.5 * p.distance_threshold_m / radius);
  std::size_t interior = 0;
  for (double a : ang) {
    double rel = a - start;
    if (rel < 0) rel += 2 * M_PI;
    if (rel > margin && rel < arc - margin) ++interior;
  }
  const std::size_t need_interior = std::max<std::size_t>(3, n / 20);
  if (arc < p.min_arc_rad || interior < need_interior) {
    std::ostringstream s;
    s.precision(3);
    s << "no cylinder: the radius is not determined: the " << n << " inliers cover " << arc * 180 / M_PI
      << " deg of the cross-section with " << interior << " points inside its ends (need " << p.min_arc_rad * 180 / M_PI
      << " deg and " << need_interior << " points); sparse stripes sample a cylinder along lines parallel to its axis, and "
      << "two lines fit any radius";
    detail::notFound(r, s.str());
    return r;
  }
  r.axis_direction = d;
  r.axis_start = c0 + static_cast<float>(tmin) * d;
  r.axis_end = c0 + static_cast<float>(tmax) * d;
  r.point_on_axis = 0.5f * (r.axis_start + r.axis_end);
  r.length_m = tmax - tmin;
  r.radius_m = radius;
  r.rms_m = std::sqrt(s2 / static_cast<double>(n));
  r.arc_rad = arc;
  r.inliers = std::move(inl);
  r.success = true;
  return r;
}

}  // namespace moire_pcl
