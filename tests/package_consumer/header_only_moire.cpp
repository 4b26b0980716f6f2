// Compiled with MOIRE_PCL_NO_PRECOMPILE only: PlaneMeasurement<pcl::PointXYZRGB> has no
// instantiation in libmoire_pcl, so this links only if the define made the header include its
// implementation (PCL's own templates stay precompiled here).
#ifndef MOIRE_PCL_NO_PRECOMPILE
#error "built without MOIRE_PCL_NO_PRECOMPILE"
#endif
#ifdef PCL_NO_PRECOMPILE
#error "built with PCL_NO_PRECOMPILE"
#endif
#include "consumer.h"

#include <moire_pcl/measurement/plane_measurement.h>

#include <limits>

float dominantPlaneDistanceRGB(const pcl::PointCloud<pcl::PointXYZRGB>::ConstPtr& cloud) {
  moire_pcl::PlaneMeasurement<pcl::PointXYZRGB>::Ptr m(new moire_pcl::PlaneMeasurement<pcl::PointXYZRGB>);
  m->setInputCloud(cloud);
  const moire_pcl::PlaneResult r = m->compute();
  return r.success ? r.coefficients[3] : std::numeric_limits<float>::quiet_NaN();
}
