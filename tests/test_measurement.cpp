// Shape measurement on synthetic clouds with known geometry: plane distances and cylinder
// radii under noise and outliers, stripe-sampled widths, and the "not found" results for clouds
// that hold nothing to measure.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/measurement/cylinder_measurement.h"
#include "moire_pcl/measurement/plane_measurement.h"
#include "moire_pcl/measurement/shape_measurement.h"
#include "moire_pcl/measurement/width_measurement.h"

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>

using namespace moire_pcl;

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

pcl::PointXYZ pt(const Eigen::Vector3d& p) { return pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())); }

// A tilted rig pose, so that no result can come from axis-aligned luck.
Eigen::Isometry3d pose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.02, -0.01, 0.03);
  return T;
}

/// Reference plane z = 0.55 (0.30 x 0.30 m) and a box face 50 mm in front of it (0.08 x 0.20 m),
/// Gaussian noise `sigma_m` along z, `outlier_ratio` of uniform outliers, a few NaN points; all
/// moved by `pose()`. Metres.
Cloud::Ptr planeAndFace(double sigma_m, double outlier_ratio, unsigned seed, double face_height_m = 0.05, int n_plane = 3000,
                        int n_face = 1200) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Isometry3d T = pose();
  Cloud::Ptr c(new Cloud);
  for (int i = 0; i < n_plane;) {  // reference plane, around the face
    const double x = -0.15 + 0.3 * u(rng), y = -0.15 + 0.3 * u(rng);
    if (std::abs(x) < 0.04 && std::abs(y) < 0.10) continue;
    ++i;
    c->push_back(pt(T * Eigen::Vector3d(x, y, 0.55 + noise(rng))));
  }
  for (int i = 0; i < n_face; ++i) {  // face
    const double x = -0.04 + 0.08 * u(rng), y = -0.10 + 0.20 * u(rng);
    c->push_back(pt(T * Eigen::Vector3d(x, y, 0.55 - face_height_m + noise(rng))));
  }
  const std::size_t n = c->size(), outliers = static_cast<std::size_t>(outlier_ratio * n);
  for (std::size_t i = 0; i < outliers; ++i)
    c->push_back(pt(T * Eigen::Vector3d(-0.15 + 0.3 * u(rng), -0.15 + 0.3 * u(rng), 0.40 + 0.2 * u(rng))));
  for (int i = 0; i < 20; ++i) c->push_back(pcl::PointXYZ(kNaNf, kNaNf, kNaNf));
  c->width = static_cast<std::uint32_t>(c->size());
  c->height = 1;
  c->is_dense = false;
  return c;
}

/// Points on a cylinder (axis through `base` along `axis`, radius r) over `arc_deg` of its
/// cross-section and 0.2 m of its length, radial noise, plus uniform outliers. Metres.
template <typename PointT = pcl::PointXYZ>
typename pcl::PointCloud<PointT>::Ptr cylinder(double r, double sigma_m, double outlier_ratio, unsigned seed,
                                               double arc_deg = 200, int n = 4000) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Isometry3d T = pose();
  typename pcl::PointCloud<PointT>::Ptr c(new pcl::PointCloud<PointT>);
  auto add = [&](const Eigen::Vector3d& p) {
    PointT q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
    c->push_back(q);
  };
  for (int i = 0; i < n; ++i) {
    const double th = (-arc_deg / 2 + arc_deg * u(rng)) * M_PI / 180, y = -0.1 + 0.2 * u(rng), rr = r + noise(rng);
    add(T * Eigen::Vector3d(rr * std::sin(th), y, 0.45 - rr * std::cos(th)));  // axis along y at x 0, z 0.45
  }
  for (int i = 0; i < static_cast<int>(outlier_ratio * n); ++i)
    add(T * Eigen::Vector3d(-0.15 + 0.3 * u(rng), -0.12 + 0.24 * u(rng), 0.3 + 0.3 * u(rng)));
  c->width = static_cast<std::uint32_t>(c->size());
  c->height = 1;
  return c;
}

Eigen::Vector3f trueAxis() { return (pose().linear() * Eigen::Vector3d::UnitY()).cast<float>(); }

double angleDeg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::acos(std::min(1.0f, std::abs(a.normalized().dot(b.normalized())))) * 180 / M_PI;
}

}  // namespace

// ---------------------------------------------------------------------------------- planes

TEST(PlaneMeasurement, ThicknessWithNoiseAndOutliers) {
  const Cloud::Ptr c = planeAndFace(0.3e-3, 0.15, 1);
  ShapeMeasurementParams p;
  p.thickness = true;
  p.planes = true;
  ShapeMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(c);
  const ShapeReport r = m.compute();
  ASSERT_TRUE(r.reference.success) << r.reference.reason;
  EXPECT_EQ(r.reference_source, "dominant plane");
  // The reference plane is z = 0.55 in the posed frame: normal R * (0, 0, -1), distance 0.55 m
  // from the origin of the pre-pose frame, i.e. n . t + 0.55 from the posed origin.
  const Eigen::Vector3f n_true = (pose().linear() * Eigen::Vector3d(0, 0, -1)).cast<float>();
  const double d_true = 0.55 - n_true.cast<double>().dot(pose().translation());
  EXPECT_LT(angleDeg(r.reference.coefficients.head<3>(), n_true), 0.1);
  EXPECT_GT(r.reference.coefficients.head<3>().dot(n_true), 0.99f);  // oriented towards the sensor
  EXPECT_NEAR(r.reference.coefficients[3], d_true, 0.1e-3);
  EXPECT_NEAR(r.reference.rms_m, 0.3e-3, 0.06e-3);  // the noise we put in
  ASSERT_TRUE(r.thickness.has_value());
  ASSERT_TRUE(r.thickness->success) << r.thickness->reason;
  EXPECT_NEAR(r.thickness->distance_m * 1e3, 50.0, 0.1);
  EXPECT_LT(r.thickness->angle_rad * 180 / M_PI, 0.5);
  // The face's inliers are the face: ~1200 points, outliers barely among them.
  EXPECT_NEAR(static_cast<double>(r.thickness->face.inliers.size()), 1200, 40);
  // The faces of the object: the box front first.
  ASSERT_FALSE(r.faces.empty());
  EXPECT_TRUE(r.faces.front().success);
  EXPECT_NEAR(r.faces.front().inliers.size(), 1200u, 40u);
}

TEST(PlaneMeasurement, DistanceToAGivenReferencePlaneThatIsNotTheLargest) {
  // A face larger than the visible reference plane (the seed's environment 2): without the
  // reference the dominant plane is the face; with it, the distance is measured from it.
  const Cloud::Ptr big = planeAndFace(0.2e-3, 0.05, 2, 0.14, 800, 3000);
  {
    PlaneMeasurement<pcl::PointXYZ> dominant;
    dominant.setInputCloud(big);
    const PlaneResult d = dominant.compute();
    ASSERT_TRUE(d.success);
    EXPECT_GT(d.inliers.size(), 2500u);  // the face, not the reference plane
  }
  const Eigen::Vector3d n_true = pose().linear() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector4f given(static_cast<float>(n_true.x()), static_cast<float>(n_true.y()), static_cast<float>(n_true.z()),
                              static_cast<float>(0.55 - n_true.dot(pose().translation()) + 2e-3));  // 2 mm off: refined
  ShapeMeasurementParams p;
  p.thickness = true;
  p.reference_plane = given;
  ShapeMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(big);
  const ShapeReport r = m.compute();
  EXPECT_EQ(r.reference_source, "given, refined on the cloud");
  ASSERT_TRUE(r.thickness && r.thickness->success) << (r.thickness ? r.thickness->reason : "");
  EXPECT_NEAR(r.thickness->distance_m * 1e3, 140.0, 0.1);
  // Not refined: the given plane's 2 mm error goes into the distance.
  p.refine_reference = false;
  m.setParams(p);
  const ShapeReport g = m.compute();
  EXPECT_EQ(g.reference_source, "given");
  ASSERT_TRUE(g.thickness && g.thickness->success);
  EXPECT_NEAR(g.thickness->distance_m * 1e3, 142.0, 0.1);
}

TEST(PlaneMeasurement, DeterministicAndSeedable) {
  const Cloud::Ptr c = planeAndFace(0.5e-3, 0.3, 4);
  PlaneMeasurement<pcl::PointXYZ> m;
  m.setInputCloud(c);
  const PlaneResult a = m.compute(), b = m.compute();
  ASSERT_TRUE(a.success);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.coefficients, b.coefficients);
  PlaneMeasurementParams p;
  p.seed = 7;
  m.setParams(p);
  const PlaneResult s1 = m.compute(), s2 = m.compute();
  ASSERT_TRUE(s1.success);
  EXPECT_EQ(s1.inliers, s2.inliers);
  EXPECT_LT(angleDeg(s1.coefficients.head<3>(), a.coefficients.head<3>()), 0.1);  // another run, the same plane
  EXPECT_TRUE(std::is_sorted(a.inliers.begin(), a.inliers.end()));
}

TEST(PlaneMeasurement, EmptyAllNaNAndPlanelessCloudsAreNotFound) {
  Cloud::Ptr empty(new Cloud);
  Cloud::Ptr nans(new Cloud);
  nans->resize(500, pcl::PointXYZ(kNaNf, kNaNf, kNaNf));
  // Planeless: a noisy sphere and a uniform cloud of points in a volume.
  Cloud::Ptr sphere(new Cloud), volume(new Cloud);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 3000; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    sphere->push_back(pt(Eigen::Vector3d(0, 0, 0.5) + (0.1 + 0.0003 * g(rng)) * d.normalized()));
    volume->push_back(pt(Eigen::Vector3d(u(rng), u(rng), 0.3 + u(rng)) * 0.3));
  }
  for (const Cloud::Ptr& c : {empty, nans, sphere, volume}) {
    PlaneMeasurement<pcl::PointXYZ> m;
    m.setInputCloud(c);
    PlaneResult r;
    ASSERT_NO_THROW(r = m.compute());
    EXPECT_FALSE(r.success);
    EXPECT_FALSE(r.reason.empty());
    EXPECT_TRUE(r.reason.rfind("no plane", 0) == 0) << r.reason;
    EXPECT_FALSE(std::isfinite(r.coefficients[0]));  // no garbage numbers
    EXPECT_FALSE(std::isfinite(r.rms_m));
    EXPECT_TRUE(r.inliers.empty());
    // The whole recipe reports instead of throwing.
    ShapeMeasurementParams p;
    p.planes = p.thickness = p.cylinder = p.width = true;
    ShapeMeasurement<pcl::PointXYZ> s(p);
    s.setInputCloud(c);
    ShapeReport rep;
    ASSERT_NO_THROW(rep = s.compute());
    EXPECT_FALSE(rep.reference.success);
    ASSERT_TRUE(rep.thickness);
    EXPECT_FALSE(rep.thickness->success);
    EXPECT_FALSE(rep.thickness->reason.empty());
    EXPECT_FALSE(std::isfinite(rep.thickness->distance_m));
    const std::string text = formatText(rep), json = formatJson(rep);
    EXPECT_NE(text.find("not found"), std::string::npos) << text;
    EXPECT_NE(json.find("\"found\": false"), std::string::npos) << json;
    for (const char* bad : {": nan", "[nan", "nan,", "nan]"}) EXPECT_EQ(json.find(bad), std::string::npos) << json;  // NaN is null
  }
  // Nothing to fit: no cylinder and no width either.
  CylinderMeasurement<pcl::PointXYZ> cyl;
  cyl.setInputCloud(empty);
  const CylinderResult ce = cyl.compute();
  EXPECT_FALSE(ce.success);
  EXPECT_FALSE(std::isfinite(ce.radius_m));
  WidthMeasurement<pcl::PointXYZ> w;
  w.setInputCloud(nans);
  const WidthResult we = w.compute();
  EXPECT_FALSE(we.success);
  EXPECT_FALSE(std::isfinite(we.width_m));
}

TEST(PlaneMeasurement, InvalidParametersThrowTypedErrors) {
  PlaneMeasurementParams p;
  p.distance_threshold_m = 0;
  EXPECT_THROW(PlaneMeasurement<pcl::PointXYZ>{p}, ParameterError);
  p = {};
  p.probability = 1.5;
  EXPECT_THROW(PlaneMeasurement<pcl::PointXYZ>{p}, ParameterError);
  CylinderMeasurementParams c;
  c.radius_max_m = c.radius_min_m;
  EXPECT_THROW(CylinderMeasurement<pcl::PointXYZ>{c}, ParameterError);
  PlaneMeasurement<pcl::PointXYZ> m;  // no input: a programming error, not "not found"
  EXPECT_THROW(m.compute(), ParameterError);
}

// ------------------------------------------------------------------------------- cylinders

TEST(CylinderMeasurement, RadiusWithNoiseAndOutliers) {
  for (double r : {0.035, 0.095}) {
    for (unsigned seed : {1u, 2u, 3u}) {
      SCOPED_TRACE("r " + std::to_string(r) + " seed " + std::to_string(seed));
      const auto c = cylinder(r, 0.3e-3, 0.2, seed);
      CylinderMeasurementParams p;
      p.normal_radius_m = 0.01;
      CylinderMeasurement<pcl::PointXYZ> m(p);
      m.setInputCloud(c);
      const CylinderResult res = m.compute();
      ASSERT_TRUE(res.success) << res.reason;
      EXPECT_GT(res.radius_m, 0.0);
      EXPECT_NEAR(res.radius_m, r, 0.005 * r);  // within 0.5 %
      EXPECT_LT(angleDeg(res.axis_direction, trueAxis()), 1.0);
      EXPECT_NEAR(res.rms_m, 0.3e-3, 0.1e-3);
      // Extent and arc: those of the surface, or more where an outlier happens to lie on the cylinder.
      EXPECT_GE(res.length_m, 0.195);
      EXPECT_LE(res.length_m, 0.245);
      EXPECT_GE(res.arc_rad * 180 / M_PI, 195);
      EXPECT_EQ(res.normals, NormalMethod::KdTree);  // unorganized
      // The axis passes through the true one (x 0, z 0.45 before the pose).
      const Eigen::Vector3d local = pose().inverse() * res.point_on_axis.cast<double>();
      EXPECT_NEAR(local.x(), 0.0, 0.5e-3);
      EXPECT_NEAR(local.z(), 0.45, 0.5e-3);
      // The refined radius is the mean radial distance of the inliers from the axis.
      double s = 0;
      for (pcl::index_t i : res.inliers) s += (c->points[i].getVector3fMap() - res.point_on_axis).cross(res.axis_direction).norm();
      EXPECT_NEAR(s / res.inliers.size(), res.radius_m, 1e-6);
    }
  }
}

TEST(CylinderMeasurement, RadiusIsNeverNegativeAcrossSeedsAndNoise) {
  // PCL's optimiser may return a negative radius (#5633); the result never does.
  for (unsigned seed = 1; seed <= 6; ++seed)
    for (double sigma : {0.1e-3, 1.0e-3}) {
      const auto c = cylinder<pcl::PointXYZI>(0.05, sigma, 0.3, 10 + seed, 120, 2500);
      CylinderMeasurementParams p;
      p.normal_radius_m = 0.01;
      p.seed = seed;
      p.distance_threshold_m = std::max(2e-3, 3 * sigma);
      CylinderMeasurement<pcl::PointXYZI> m(p);
      m.setInputCloud(c);
      const CylinderResult res = m.compute();
      ASSERT_TRUE(res.success) << res.reason;
      EXPECT_GT(res.radius_m, 0.0);
      EXPECT_NEAR(res.radius_m, 0.05, 0.005 * 0.05) << "seed " << seed << " sigma " << sigma << " PCL's radius " << res.pcl_radius_m;
    }
}

TEST(CylinderMeasurement, TwoStripesDoNotDetermineTheRadius) {
  // A stripe cloud samples a cylinder along lines parallel to its axis; two lines fit any radius.
  auto lines = [](std::initializer_list<double> angles_deg) {
    Cloud::Ptr c(new Cloud);
    std::mt19937 rng(9);
    std::normal_distribution<double> noise(0, 0.05e-3);
    for (double a : angles_deg)
      for (int k = 0; k < 400; ++k) {
        const double th = a * M_PI / 180, y = -0.1 + 0.2 * k / 399.0, r = 0.035 + noise(rng);
        c->push_back(pt(pose() * Eigen::Vector3d(r * std::sin(th), y, 0.45 - r * std::cos(th))));
      }
    c->width = static_cast<std::uint32_t>(c->size());
    c->height = 1;
    return c;
  };
  CylinderMeasurement<pcl::PointXYZ> m;
  m.setInputCloud(lines({-20, 25}));
  const CylinderResult two = m.compute();
  EXPECT_FALSE(two.success);
  EXPECT_FALSE(std::isfinite(two.radius_m));
  EXPECT_FALSE(two.reason.empty());
  // Three stripes over 90 degrees do (the seed's cylinder at 70 mm fringes).
  m.setInputCloud(lines({-40, 5, 50}));
  const CylinderResult three = m.compute();
  ASSERT_TRUE(three.success) << three.reason;
  EXPECT_NEAR(three.radius_m, 0.035, 0.005 * 0.035);
}

TEST(CylinderMeasurement, IntegralImageNormalsOnADenseOrganizedCloud) {
  // A 320 x 240 depth camera (f = 400 px) sees a cylinder (r 35 mm, axis along y, 450 mm away) in
  // front of a plane at 550 mm: a dense organized cloud with the background as outliers.
  const int W = 320, H = 240;
  const double f = 400, r = 0.035, zc = 0.45;
  Cloud::Ptr c(new Cloud(W, H));
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 0.2e-3);
  std::size_t on_cylinder = 0;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const Eigen::Vector3d d((u - W / 2.0) / f, (v - H / 2.0) / f, 1.0);
      // Ray t d against the circle x^2 + (z - zc)^2 = r^2.
      const double a = d.x() * d.x() + 1, b = -2 * zc, cc = zc * zc - r * r, disc = b * b - 4 * a * cc;
      double t = 0.55;
      if (disc >= 0) {
        t = (-b - std::sqrt(disc)) / (2 * a);
        ++on_cylinder;
      }
      Eigen::Vector3d p = t * d;
      p.z() += noise(rng);
      c->at(u, v) = pt(p);
    }
  for (int u = 0; u < W; u += 7) c->at(u, 100) = pcl::PointXYZ(kNaNf, kNaNf, kNaNf);  // holes
  c->is_dense = false;
  ShapeMeasurementParams p;
  p.cylinder = true;
  p.cylinder_params.normal_radius_m = 0.01;
  ShapeMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(c);
  const ShapeReport rep = m.compute();
  ASSERT_TRUE(rep.reference.success);
  EXPECT_NEAR(rep.reference.coefficients[3], 0.55, 0.2e-3);
  ASSERT_TRUE(rep.cylinder && rep.cylinder->success) << rep.cylinder->reason;
  EXPECT_EQ(rep.cylinder->normals, NormalMethod::IntegralImage);
  EXPECT_NEAR(rep.cylinder->radius_m, r, 0.005 * r);
  EXPECT_LT(angleDeg(rep.cylinder->axis_direction, Eigen::Vector3f::UnitY()), 1.0);
  EXPECT_GT(rep.cylinder->inliers.size(), on_cylinder * 8 / 10);
  // The k-d tree path gives the same radius.
  p.cylinder_params.normals = NormalMethod::KdTree;
  m.setParams(p);
  const ShapeReport kd = m.compute();
  ASSERT_TRUE(kd.cylinder && kd.cylinder->success) << kd.cylinder->reason;
  EXPECT_EQ(kd.cylinder->normals, NormalMethod::KdTree);
  EXPECT_NEAR(kd.cylinder->radius_m, r, 0.005 * r);
}

// ----------------------------------------------------------------------------------- widths

TEST(WidthMeasurement, StripeSampledBoxHasTheSamplingBounds) {
  // An organized cloud like the reconstruction's: per row, stripe edges every s on a face 80 mm
  // wide at z 0.5 and on the reference plane at 0.55 beside it.
  const double f = 800, cx = 319.5, cy = 239.5, s = 0.0318, W = 0.080, x0 = -0.04, phase = 0.011;
  Cloud::Ptr c(new Cloud(640, 480, pcl::PointXYZ(kNaNf, kNaNf, kNaNf)));
  c->is_dense = false;
  int n_on_face = 0;
  for (int v = 40; v < 440; ++v) {
    for (double x = x0 + phase - 10 * s; x < 0.2; x += s) {
      const bool face = x >= x0 && x <= x0 + W;
      const double z = face ? 0.5 : 0.55;
      const double xp = face ? x : x * 0.55 / 0.5;  // the same light plane lands farther out on the plane
      const double y = (v - cy) * z / f;
      const int u = static_cast<int>(std::lround(f * xp / z + cx));
      if (u < 0 || u >= 640) continue;
      if (!face && u >= std::lround(f * x0 / 0.5 + cx) - 1 && u <= std::lround(f * (x0 + W) / 0.5 + cx) + 1) continue;  // hidden
      c->at(u, v) = pt(Eigen::Vector3d(xp, y, z));
      if (face && v == 40) ++n_on_face;
    }
  }
  ASSERT_GE(n_on_face, 2);
  // A stray edge curve in front of the plane, far from the box (a shadow boundary taken for a
  // light plane): it must not stretch the width.
  for (int v = 40; v < 440; ++v) {
    const double z = 0.52, x = -0.16, y = (v - cy) * z / f;
    c->at(static_cast<int>(std::lround(f * x / z + cx)), v) = pt(Eigen::Vector3d(x, y, z));
  }
  ShapeMeasurementParams p;
  p.width = true;
  ShapeMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(c);
  const ShapeReport r = m.compute();
  ASSERT_TRUE(r.width && r.width->success) << r.width->reason;
  EXPECT_NEAR(r.width->width_m, (n_on_face - 1) * s, 1e-5);
  EXPECT_NEAR(r.width->sampling_interval_m, s, 1e-5);
  EXPECT_EQ(r.width->samples_per_slice, n_on_face);
  EXPECT_EQ(r.width->slices, 400u);
  EXPECT_EQ(r.width->outlier_samples, 400u);  // the stray curve, one sample per row
  EXPECT_LE(r.width->width_m, W);
  EXPECT_GE(r.width->width_max_m, W);
  EXPECT_NEAR(r.width->width_estimate_m, W, s);
  EXPECT_LT(angleDeg(r.width->direction, Eigen::Vector3f::UnitX()), 0.1);
  // Unorganized, the points are sliced along y instead of by row: the same width.
  Cloud::Ptr flat(new Cloud);
  for (const auto& q : *c)
    if (std::isfinite(q.z)) flat->push_back(q);
  m.setInputCloud(flat);
  const ShapeReport rf = m.compute();
  ASSERT_TRUE(rf.width && rf.width->success);
  EXPECT_NEAR(rf.width->width_m, r.width->width_m, 1e-5);
  EXPECT_NEAR(rf.width->sampling_interval_m, s, 1e-5);
}

// The cloud's width as ShapeMeasurement reports it (the reference plane found in the cloud).
static ShapeReport widthOf(const Cloud::Ptr& c, ShapeMeasurementParams p = ShapeMeasurementParams()) {
  p.width = true;
  ShapeMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(c);
  return m.compute();
}

// A dense cloud (a point per pixel, as phase shifting gives: 0.625 mm apart at z 0.5, closer than
// merge_m): the same box face, 80 mm wide, before the plane, every pixel reconstructed. It is
// measured pixel by pixel (not merged into runs, which made whole rows one sample when merging
// chained from neighbour to neighbour): the interval is the pixel, and each end lies half way to
// the plane's first pixel beside it.
TEST(WidthMeasurement, DenseCloudHasTheWidthOfItsFace) {
  const double f = 800, cx = 319.5, cy = 239.5, W = 0.080, x0 = -0.04;
  Cloud::Ptr c(new Cloud(640, 480, pcl::PointXYZ(kNaNf, kNaNf, kNaNf)));
  c->is_dense = false;
  const long u0 = std::lround(f * x0 / 0.5 + cx), u1 = std::lround(f * (x0 + W) / 0.5 + cx);
  for (int v = 40; v < 440; ++v)
    for (int u = 0; u < 640; ++u) {
      const bool face = u >= u0 && u <= u1;
      const double z = face ? 0.5 : 0.55;
      c->at(u, v) = pt(Eigen::Vector3d((u - cx) * z / f, (v - cy) * z / f, z));
    }
  const ShapeReport r = widthOf(c);
  ASSERT_TRUE(r.width && r.width->success) << r.width->reason;
  const double pitch = 0.5 / f;  // 0.625 mm
  EXPECT_TRUE(r.width->dense);
  EXPECT_NEAR(r.width->width_m, (u1 - u0) * pitch, 1e-5);
  EXPECT_NEAR(r.width->sampling_interval_m, pitch, 1e-5);
  EXPECT_EQ(r.width->samples_per_slice, u1 - u0 + 1);
  EXPECT_NEAR(r.width->boundary_gap_px, 1.0, 1e-9);
  EXPECT_NEAR(r.width->width_estimate_m, (u1 - u0 + 1) * pitch, 1e-5);  // each end half a pixel out
  EXPECT_NEAR(r.width->width_estimate_m, W, pitch);
  // As a stripe cloud (dense_boundaries off): runs of two pixels within merge_m are one sample.
  ShapeMeasurementParams p;
  p.width_params.dense_boundaries = false;
  const ShapeReport rs = widthOf(c, p);
  ASSERT_TRUE(rs.width && rs.width->success);
  EXPECT_FALSE(rs.width->dense);
  EXPECT_NEAR(rs.width->sampling_interval_m, 2 * pitch, 1e-5);
}

// The same face as the dense reconstruction leaves it: at each end the pixel that mixes the face
// with what lies beyond is left out, at the right one more (blur), and one of the plane beside it;
// at the left the projector's shadow on the plane (30 pixels without a point). The span falls
// 3-4 pixels short; the right end is found half way across its gap, the left (the shadow says
// nothing) half a pixel out, and the estimate is within 1.5 pixels of the face.
TEST(WidthMeasurement, DenseEndsLieHalfWayAcrossADepthEdgesGap) {
  const double f = 800, cx = 319.5, cy = 239.5, W = 0.080, xa = -0.0407, xb = xa + W;
  const double ua = f * xa / 0.5 + cx, ub = f * xb / 0.5 + cx;  // the face's ends, columns
  const long ma = std::lround(ua), mb = std::lround(ub);          // the pixels that mix them
  Cloud::Ptr c(new Cloud(640, 480, pcl::PointXYZ(kNaNf, kNaNf, kNaNf)));
  c->is_dense = false;
  for (int v = 40; v < 440; ++v)
    for (int u = 0; u < 640; ++u) {
      const bool face = u > ma && u < mb - 1;
      const bool plane = (u < ma - 30) || u > mb + 1;
      if (!face && !plane) continue;
      const double z = face ? 0.5 : 0.55;
      c->at(u, v) = pt(Eigen::Vector3d((u - cx) * z / f, (v - cy) * z / f, z));
    }
  const ShapeReport r = widthOf(c);
  ASSERT_TRUE(r.width && r.width->success) << r.width->reason;
  const double pitch = 0.5 / f;
  ASSERT_TRUE(r.width->dense);
  EXPECT_NEAR(r.width->width_m, (mb - 2 - (ma + 1)) * pitch, 1e-5);
  EXPECT_LT(r.width->width_m, W - 2.5 * pitch);
  EXPECT_NEAR(r.width->width_estimate_m, W, 1.5 * pitch);
  EXPECT_LE(r.width->width_m + pitch, W);  // the lower bound holds
  EXPECT_TRUE(std::isnan(r.width->width_max_m)) << "the shadow leaves the left ends unbounded";
  EXPECT_NEAR(r.width->boundary_gap_px, 4.0, 1e-9);  // the right ends' gaps; the shadow's are past the limit
  EXPECT_NE(formatText(r).find("at least"), std::string::npos) << formatText(r);
  // With no gap allowed, both ends are the last points' half pixels: the span's shortfall stays.
  ShapeMeasurementParams p;
  p.width_params.max_boundary_gap_px = 1;
  const ShapeReport r1 = widthOf(c, p);
  ASSERT_TRUE(r1.width && r1.width->success);
  EXPECT_NEAR(r1.width->width_estimate_m, r.width->width_m + pitch, 1e-5);
}

// WidthMeasurement on its own, given the face's points: the width runs along -X as well as +X,
// indices given twice count once, a hole of a few pixels inside the face does not split it, and
// the upper bound holds where both ends have a point beyond them.
TEST(WidthMeasurement, DenseModeHoldsForAnyDirectionDuplicatesAndHoles) {
  const double f = 800, cx = 319.5, cy = 239.5, W = 0.080, xa = -0.0407, xb = xa + W, pitch = 0.5 / f;
  const long ma = std::lround(f * xa / 0.5 + cx), mb = std::lround(f * xb / 0.5 + cx);
  Cloud::Ptr c(new Cloud(640, 480, pcl::PointXYZ(kNaNf, kNaNf, kNaNf)));
  auto face = std::make_shared<pcl::Indices>();
  for (int v = 40; v < 440; ++v)
    for (int u = 0; u < 640; ++u) {
      const bool on = u > ma && u < mb - 1, hole = v % 2 == 0 && u >= ma + 40 && u < ma + 43;
      if (hole || (!on && u >= ma - 1 && u <= mb + 1)) continue;  // left out: mixed and blurred pixels
      const double z = on ? 0.5 : 0.55;
      c->at(u, v) = pt(Eigen::Vector3d((u - cx) * z / f, (v - cy) * z / f, z));
      if (on) face->push_back(v * 640 + u);
    }
  WidthMeasurementParams p;
  WidthMeasurement<pcl::PointXYZ> w(p);
  w.setInputCloud(c);
  w.setIndices(face);
  const WidthResult plus = w.compute();
  ASSERT_TRUE(plus.success) << plus.reason;
  EXPECT_TRUE(plus.dense);
  EXPECT_EQ(plus.outlier_samples, 0u) << "the 3-pixel holes split no row";
  EXPECT_NEAR(plus.width_estimate_m, W, 1.5 * pitch);
  EXPECT_GE(plus.width_max_m, W);
  EXPECT_LE(plus.width_m + pitch, W);
  p.direction = -Eigen::Vector3f::UnitX();
  w.setParams(p);
  const WidthResult minus = w.compute();
  ASSERT_TRUE(minus.success);
  EXPECT_NEAR(minus.width_m, plus.width_m, 1e-6);
  EXPECT_NEAR(minus.width_estimate_m, plus.width_estimate_m, 1e-6);
  EXPECT_NEAR(minus.width_max_m, plus.width_max_m, 1e-6);
  auto twice = std::make_shared<pcl::Indices>(*face);
  twice->insert(twice->end(), face->begin(), face->end());
  w.setIndices(twice);
  const WidthResult dup = w.compute();
  ASSERT_TRUE(dup.success);
  EXPECT_TRUE(dup.dense);
  EXPECT_NEAR(dup.width_estimate_m, minus.width_estimate_m, 1e-6);
  EXPECT_EQ(dup.samples_per_slice, minus.samples_per_slice);
  p.max_boundary_gap_px = 0;
  EXPECT_THROW(w.setParams(p), ParameterError);
}

// A stripe cloud whose edges are two pixels thick is still a stripe cloud: measured by its
// samples (one per edge), not pixel by pixel.
TEST(WidthMeasurement, ThickStripeEdgesAreNotADenseCloud) {
  const double f = 800, cx = 319.5, cy = 239.5, z = 0.5;
  Cloud::Ptr c(new Cloud(640, 480, pcl::PointXYZ(kNaNf, kNaNf, kNaNf)));
  for (int v = 40; v < 440; ++v)
    for (int u = 200; u < 330; u += 16)
      for (int k = 0; k < 2; ++k) c->at(u + k, v) = pt(Eigen::Vector3d((u + k - cx) * z / f, (v - cy) * z / f, z));
  WidthMeasurement<pcl::PointXYZ> w;
  w.setInputCloud(c);
  const WidthResult r = w.compute();
  ASSERT_TRUE(r.success) << r.reason;
  EXPECT_FALSE(r.dense);
  EXPECT_EQ(r.samples_per_slice, 9);
  EXPECT_NEAR(r.sampling_interval_m, 16 * z / f, 1e-5);
}

TEST(ShapeReport, TextAndJsonAreInMillimetres) {
  const Cloud::Ptr c = planeAndFace(0.2e-3, 0.0, 6);
  ShapeMeasurementParams p;
  p.thickness = true;
  ShapeMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(c);
  ShapeReport r = m.compute();
  r.source = "a \"quoted\" name.pcd";
  ASSERT_TRUE(r.thickness && r.thickness->success);
  const std::string json = formatJson(r), text = formatText(r);
  char expect[64];
  std::snprintf(expect, sizeof expect, "\"distance_mm\": %.4f", r.thickness->distance_m * 1e3);
  EXPECT_NE(json.find(expect), std::string::npos) << json;
  EXPECT_NE(json.find("\"units\": \"mm\""), std::string::npos);
  EXPECT_NE(json.find("a \\\"quoted\\\" name.pcd"), std::string::npos);
  EXPECT_NE(text.find("thickness"), std::string::npos);
  EXPECT_NE(text.find(" mm"), std::string::npos);
  // The PointXYZI instantiation measures the same.
  pcl::PointCloud<pcl::PointXYZI>::Ptr ci(new pcl::PointCloud<pcl::PointXYZI>);
  for (const auto& q : *c) {
    pcl::PointXYZI qi;
    qi.x = q.x, qi.y = q.y, qi.z = q.z, qi.intensity = 100;
    ci->push_back(qi);
  }
  ShapeMeasurement<pcl::PointXYZI> mi(p);
  mi.setInputCloud(ci);
  const ShapeReport ri = mi.compute();
  ASSERT_TRUE(ri.thickness && ri.thickness->success);
  EXPECT_DOUBLE_EQ(ri.thickness->distance_m, r.thickness->distance_m);
}
