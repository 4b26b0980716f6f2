// A downstream program against the installed moire_pcl (the package.consumer test): one frame
// from the grabber on the virtual rig (the seed paper's environment 2: a box whose front face is
// 140 mm in front of the 550 mm reference plane), the points off the reference plane
// (ReferencePlaneFilter), the box face measured on them (PlaneMeasurement). The same again on
// pcl::PointXYZRGB, a point type the library is not compiled for, through PCL_NO_PRECOMPILE and
// MOIRE_PCL_NO_PRECOMPILE (header_only_*.cpp), must give the same figures.
// Exit 0 only when every check holds; each failure is printed.
#if __cplusplus < 201703L
#error "moire_pcl::moire_pcl did not raise the C++ standard to 17 (cxx_std_17)"
#endif
#include "consumer.h"

#include <moire_pcl/filters/reference_plane_filter.h>
#include <moire_pcl/simulation/simulated_source.h>
#include <moire_pcl/grabber/stereo_moire_file_grabber.h>
#include <moire_pcl/grabber/stereo_moire_grabber.h>
#include <moire_pcl/measurement/cylinder_measurement.h>
#include <moire_pcl/measurement/plane_measurement.h>
#include <moire_pcl/measurement/shape_measurement.h>
#include <moire_pcl/measurement/width_measurement.h>
#include <moire_pcl/simulation/paper_scenes.h>
#include <moire_pcl/version.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>

using namespace moire_pcl;

// PCL-style smart-pointer typedefs on the grabbers and the measurement classes.
template <typename T>
constexpr bool hasPointers() {
  return std::is_same<typename T::Ptr, std::shared_ptr<T>>::value &&
         std::is_same<typename T::ConstPtr, std::shared_ptr<const T>>::value;
}
static_assert(hasPointers<GrabberBase>(), "GrabberBase::Ptr/ConstPtr");
static_assert(hasPointers<StereoMoireGrabber>(), "StereoMoireGrabber::Ptr/ConstPtr");
static_assert(hasPointers<StereoMoireFileGrabberBase>(), "StereoMoireFileGrabberBase::Ptr/ConstPtr");
static_assert(hasPointers<StereoMoireFileGrabber<pcl::PointXYZ>>(), "StereoMoireFileGrabber::Ptr/ConstPtr");
static_assert(hasPointers<PlaneMeasurement<pcl::PointXYZ>>(), "PlaneMeasurement::Ptr/ConstPtr");
static_assert(hasPointers<CylinderMeasurement<pcl::PointXYZ>>(), "CylinderMeasurement::Ptr/ConstPtr");
static_assert(hasPointers<WidthMeasurement<pcl::PointXYZ>>(), "WidthMeasurement::Ptr/ConstPtr");
static_assert(hasPointers<ShapeMeasurement<pcl::PointXYZ>>(), "ShapeMeasurement::Ptr/ConstPtr");
static_assert(MOIRE_PCL_VERSION == MOIRE_PCL_VERSION_OF(MOIRE_PCL_VERSION_MAJOR, MOIRE_PCL_VERSION_MINOR,
                                                        MOIRE_PCL_VERSION_PATCH), "version.h");

namespace {
int failures = 0;
void check(bool ok, const std::string& what) {
  std::cout << (ok ? "ok   " : "FAIL ") << what << std::endl;
  if (!ok) ++failures;
}
}  // namespace

int main() {
  check(std::strcmp(MOIRE_PCL_VERSION_STRING, EXPECTED_VERSION) == 0,
        std::string("version.h says ") + MOIRE_PCL_VERSION_STRING + ", the package " + EXPECTED_VERSION);

  const SimulatedSetup env2 = makePaperScene("paper-env2");
  SimulatedSource::Params sp;
  sp.frames = 1;
  auto source = std::make_shared<SimulatedSource>(env2.rig, env2.scene, env2.imaging, sp);
  StereoMoireGrabber::Ptr grabber = std::make_shared<StereoMoireGrabber>(source);

  std::mutex mutex;
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr cloud;
  StereoMoireGrabber::FrameConstPtr frame;
  grabber->connect<StereoMoireGrabber::sig_cb_moire_point_cloud_images>(
      [&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c, const StereoMoireGrabber::FrameConstPtr& f) {
        std::lock_guard<std::mutex> lock(mutex);
        cloud = c;
        frame = f;
      });
  grabber->start();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (grabber->isRunning() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  grabber->stop();
  std::lock_guard<std::mutex> lock(mutex);
  check(cloud && frame, "the grabber published a cloud and its frame");
  if (!cloud || !frame) return 1;

  std::size_t points = 0;
  for (const auto& p : *cloud) points += std::isfinite(p.z);
  check(points > 1000, "the cloud has " + std::to_string(points) + " points (> 1000)");

  ReferencePlaneFilter<pcl::PointXYZI> off_plane;
  off_plane.setPlaneFromRig(env2.rig);
  off_plane.setNegative(true);
  off_plane.setInputCloud(cloud);
  pcl::PointCloud<pcl::PointXYZI>::Ptr objects(new pcl::PointCloud<pcl::PointXYZI>);
  off_plane.filter(*objects);
  check(objects->size() > 100 && objects->size() < points,
        "ReferencePlaneFilter: " + std::to_string(objects->size()) + " points off the reference plane");

  PlaneMeasurement<pcl::PointXYZI> face;
  face.setInputCloud(objects);
  const PlaneResult r = face.compute();
  // The box's front face: 550 - 140 = 410 mm from the camera, facing it.
  check(r.success && std::abs(r.coefficients[3] - 0.410f) < 0.003f && std::abs(r.coefficients[2] + 1.0f) < 0.01f,
        "PlaneMeasurement: the box face at " + std::to_string(r.coefficients[3] * 1e3) + " mm (410 expected), " +
            std::to_string(r.inliers.size()) + " inliers" + (r.success ? "" : ", " + r.reason));

  // Header-only instantiation on pcl::PointXYZRGB: same points, same filter, same plane.
  std::size_t points_rgb = 0;
  const auto objects_rgb = objectsRGB(grabber->reconstructor(), *frame, env2.rig, points_rgb);
  check(points_rgb == points, "PCL_NO_PRECOMPILE: toCloud<PointXYZRGB> gives " + std::to_string(points_rgb) + " points");
  check(objects_rgb->size() > 100 && objects_rgb->size() <= objects->size(),
        "PCL_NO_PRECOMPILE: FringeOrderFilter + ReferencePlaneFilter<PointXYZRGB> keep " +
            std::to_string(objects_rgb->size()) + " points off the plane");
  const float d_rgb = dominantPlaneDistanceRGB(objects_rgb);
  check(std::abs(d_rgb - 0.410f) < 0.003f,
        "MOIRE_PCL_NO_PRECOMPILE: PlaneMeasurement<PointXYZRGB> finds the face at " + std::to_string(d_rgb * 1e3) + " mm");

  std::cout << (failures ? "consumer: FAILED" : "consumer: all checks passed") << std::endl;
  return failures ? 1 : 0;
}
