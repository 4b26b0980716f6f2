#include "moire_pcl/measurement/width_measurement.h"

#include "moire_pcl/measurement/impl/width_measurement.hpp"

#include <pcl/point_types.h>

namespace moire_pcl {

template class WidthMeasurement<pcl::PointXYZ>;
template class WidthMeasurement<pcl::PointXYZI>;

}  // namespace moire_pcl
