#include "moire_pcl/measurement/plane_measurement.h"

#include "moire_pcl/measurement/impl/plane_measurement.hpp"

#include <pcl/point_types.h>

namespace moire_pcl {

#define MOIRE_INSTANTIATE_PLANE_MEASUREMENT(T)                                                                      \
  template class PlaneMeasurement<T>;                                                                               \
  template PlaneResult planeStatistics<T>(const pcl::PointCloud<T>&, const pcl::Indices&, const Eigen::Vector4f&, double);
MOIRE_INSTANTIATE_PLANE_MEASUREMENT(pcl::PointXYZ)
MOIRE_INSTANTIATE_PLANE_MEASUREMENT(pcl::PointXYZI)

}  // namespace moire_pcl
