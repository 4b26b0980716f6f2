#pragma once
// The header-only parts of the consumer (point types the library is not compiled for).
#include <moire_pcl/common/stereo_frame.h>
#include <moire_pcl/geometry/stereo_moire_rig.h>
#include <moire_pcl/reconstruction/stereo_reconstructor.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>

/// header_only_pcl.cpp, built with PCL_NO_PRECOMPILE: the frame reconstructed into a
/// pcl::PointXYZRGB cloud (StereoReconstructor::toCloud), then the points off the rig's
/// reference plane (ReferencePlaneFilter, negative), through FringeOrderFilter.
pcl::PointCloud<pcl::PointXYZRGB>::Ptr objectsRGB(const moire_pcl::StereoReconstructor& rec,
                                                  const moire_pcl::StereoFrame& frame,
                                                  const moire_pcl::StereoMoireRig& rig,
                                                  std::size_t& cloud_points);
/// header_only_moire.cpp, built with MOIRE_PCL_NO_PRECOMPILE: the d of the dominant plane of a
/// pcl::PointXYZRGB cloud (PlaneMeasurement), NaN when none is found.
float dominantPlaneDistanceRGB(const pcl::PointCloud<pcl::PointXYZRGB>::ConstPtr& cloud);
