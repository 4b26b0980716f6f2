// ReferencePlaneFilter and FringeOrderFilter on clouds with known answers, with PCL's
// FilterIndices semantics: negative, keep-organized, removed indices, in place, NaN input.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/filters/fringe_order_filter.h"
#include "moire_pcl/filters/reference_plane_filter.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <pcl/point_types.h>

#include <cmath>
#include <random>
#include <set>

using namespace moire_pcl;

namespace {

// 20 x 10 organized cloud: left half on the plane z = 0.55, right half an object at z = 0.45,
// and every 7th point NaN.
pcl::PointCloud<pcl::PointXYZ>::Ptr planeAndObject() {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>(20, 10));
  for (int v = 0; v < 10; ++v)
    for (int u = 0; u < 20; ++u) {
      auto& p = c->at(u, v);
      const float z = u < 10 ? 0.55f : 0.45f;
      p = {0.01f * u, 0.01f * v, z + 0.0005f * ((u + v) % 3 - 1)};  // +-0.5 mm roughness
      if ((v * 20 + u) % 7 == 0) p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
    }
  c->is_dense = false;
  c->header.frame_id = "moire_left";
  c->header.stamp = 1234;
  c->sensor_origin_ = Eigen::Vector4f(0.1f, 0.2f, 0.3f, 1.f);
  return c;
}

std::size_t finiteCount(const pcl::PointCloud<pcl::PointXYZ>& c) {
  std::size_t n = 0;
  for (const auto& p : c) n += std::isfinite(p.z);
  return n;
}

}  // namespace

TEST(ReferencePlaneFilter, KeepsOrRemovesThePlane) {
  const auto in = planeAndObject();
  std::size_t plane_pts = 0, object_pts = 0;
  for (int v = 0; v < 10; ++v)
    for (int u = 0; u < 20; ++u)
      if (std::isfinite(in->at(u, v).z)) (u < 10 ? plane_pts : object_pts)++;
  ReferencePlaneFilter<pcl::PointXYZ> f(true);
  f.setInputCloud(in);
  f.setPlaneFromRig(makeSeedRig());  // z = 550 mm
  f.setDistanceThreshold(0.002f);

  pcl::PointCloud<pcl::PointXYZ> out;
  f.filter(out);
  EXPECT_EQ(out.size(), plane_pts);
  for (const auto& p : out) EXPECT_NEAR(p.z, 0.55f, 0.002f);
  EXPECT_EQ(f.getRemovedIndices()->size(), in->size() - plane_pts);  // objects and NaNs
  EXPECT_EQ(out.header.stamp, 1234u);
  EXPECT_TRUE(out.sensor_origin_.isApprox(in->sensor_origin_));

  f.setNegative(true);  // the objects in front of the reference plane
  f.filter(out);
  EXPECT_EQ(out.size(), object_pts);
  for (const auto& p : out) EXPECT_NEAR(p.z, 0.45f, 0.002f);

  f.setKeepOrganized(true);
  f.filter(out);
  EXPECT_EQ(out.width, 20u);
  EXPECT_EQ(out.height, 10u);
  EXPECT_FALSE(out.is_dense);
  EXPECT_EQ(finiteCount(out), object_pts);
  for (int u = 0; u < 10; ++u) EXPECT_FALSE(std::isfinite(out.at(u, 3).z));

  pcl::Indices idx;
  f.filter(idx);
  EXPECT_EQ(idx.size(), object_pts);
  for (auto i : idx) EXPECT_GE(static_cast<int>(i % 20), 10);
}

TEST(ReferencePlaneFilter, InPlaceAndBadPlanes) {
  auto cloud = planeAndObject();
  ReferencePlaneFilter<pcl::PointXYZ> f;
  f.setPlane(Eigen::Vector4f(0, 0, -2.0f, 1.1f));  // z = 0.55, normal not unit: normalised
  EXPECT_NEAR(f.getPlane()[3], 0.55f, 1e-6);
  f.setInputCloud(cloud);
  f.setNegative(true);
  f.filter(*cloud);
  for (const auto& p : *cloud) EXPECT_NEAR(p.z, 0.45f, 0.002f);
  EXPECT_THROW(f.setPlane(Eigen::Vector4f::Zero()), ParameterError);
  StereoMoireRig no_ref = makeSeedRig();
  no_ref.setReferencePlane(std::nullopt);
  EXPECT_THROW(f.setPlaneFromRig(no_ref), RigError);
}

TEST(FringeOrderFilter, RemovesPointsOffByAFringeOrder) {
  const auto& s = test::rendered("paper-env2");
  StereoMoireReconstructor rec(s.setup.rig);
  StereoMoireReconstructor::Workspace ws;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  rec.reconstruct(s.frame, *cloud, ws);

  FringeOrderFilter<pcl::PointXYZ> f(true);
  f.setOrderStepFromRig(s.setup.rig);
  // The seed rig's order step: P / (z_ref b) = 70 / (550 * 262) per mm.
  EXPECT_NEAR(f.getOrderStep(), 70.0 / (550.0 * 262.0) * 1e3, 0.01);

  // Clean cloud: (almost) nothing goes.
  f.setInputCloud(cloud);
  pcl::Indices kept;
  f.filter(kept);
  const std::size_t clean = finiteCount(*cloud);
  EXPECT_GE(kept.size(), clean * 995 / 1000);

  // Move 60 random points by one order along their line of sight: those must go.
  std::vector<std::size_t> valid;
  for (std::size_t i = 0; i < cloud->size(); ++i)
    if (std::isfinite((*cloud)[i].z)) valid.push_back(i);
  std::mt19937 rng(7);
  std::shuffle(valid.begin(), valid.end(), rng);
  std::set<pcl::index_t> bad;
  for (int k = 0; k < 60; ++k) {
    auto& p = (*cloud)[valid[k]];
    const float z = p.z, z2 = 1.0f / (1.0f / z + (k % 2 ? 1 : -1) * f.getOrderStep());
    p.x *= z2 / z;
    p.y *= z2 / z;
    p.z = z2;
    bad.insert(static_cast<pcl::index_t>(valid[k]));
  }
  f.filter(kept);
  std::size_t bad_kept = 0;
  for (auto i : kept) bad_kept += bad.count(i);
  EXPECT_LE(bad_kept, 1u);
  EXPECT_GE(kept.size(), (clean - 60) * 99 / 100);

  f.setNegative(true);  // just the suspects
  pcl::Indices suspects;
  f.filter(suspects);
  std::size_t bad_found = 0;
  for (auto i : suspects) bad_found += bad.count(i);
  EXPECT_GE(bad_found, 59u);
  EXPECT_LE(suspects.size(), 60u + clean / 100);

  // keep-organized: same grid, suspects become NaN.
  f.setNegative(false);
  f.setKeepOrganized(true);
  pcl::PointCloud<pcl::PointXYZ> out;
  f.filter(out);
  EXPECT_EQ(out.width, cloud->width);
  EXPECT_EQ(out.height, cloud->height);
  for (auto i : bad) EXPECT_FALSE(std::isfinite(out[i].z));
}

TEST(FringeOrderFilter, NeedsAnOrganizedCloudAndAStep) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr flat(new pcl::PointCloud<pcl::PointXYZ>);
  flat->push_back({0, 0, 1});
  flat->push_back({0, 0, 1});
  FringeOrderFilter<pcl::PointXYZ> f;
  f.setOrderStep(0.5f);
  f.setInputCloud(flat);
  pcl::Indices idx;
  EXPECT_THROW(f.filter(idx), ParameterError);
  FringeOrderFilter<pcl::PointXYZ> g;
  g.setInputCloud(planeAndObject());
  EXPECT_THROW(g.filter(idx), ParameterError);
}
