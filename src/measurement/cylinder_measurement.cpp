#include "moire_pcl/measurement/cylinder_measurement.h"

#include "moire_pcl/measurement/impl/cylinder_measurement.hpp"

#include <pcl/point_types.h>

namespace moire_pcl {

std::string toString(NormalMethod m) {
  switch (m) {
    case NormalMethod::Auto: return "auto";
    case NormalMethod::KdTree: return "kd-tree";
    case NormalMethod::IntegralImage: return "integral-image";
  }
  return "?";
}

template class CylinderMeasurement<pcl::PointXYZ>;
template class CylinderMeasurement<pcl::PointXYZI>;

}  // namespace moire_pcl
