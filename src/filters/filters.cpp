#include "moire_pcl/filters/impl/fringe_order_filter.hpp"
#include "moire_pcl/filters/impl/reference_plane_filter.hpp"

#include <pcl/point_types.h>

#ifndef MOIRE_PCL_NO_PRECOMPILE
MOIRE_PCL_INSTANTIATE_ReferencePlaneFilter(pcl::PointXYZ)
MOIRE_PCL_INSTANTIATE_ReferencePlaneFilter(pcl::PointXYZI)
MOIRE_PCL_INSTANTIATE_FringeOrderFilter(pcl::PointXYZ)
MOIRE_PCL_INSTANTIATE_FringeOrderFilter(pcl::PointXYZI)
#endif
