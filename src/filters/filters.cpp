#include "moire_pcl/filters/impl/fringe_order_filter.hpp"
#include "moire_pcl/filters/impl/reference_plane_filter.hpp"

#include <pcl/point_types.h>

// Always compiled, as the other modules' instantiations: a user built without
// (MOIRE_)PCL_NO_PRECOMPILE links these whatever defines the library was built with.
MOIRE_PCL_INSTANTIATE_ReferencePlaneFilter(pcl::PointXYZ)
MOIRE_PCL_INSTANTIATE_ReferencePlaneFilter(pcl::PointXYZI)
MOIRE_PCL_INSTANTIATE_FringeOrderFilter(pcl::PointXYZ)
MOIRE_PCL_INSTANTIATE_FringeOrderFilter(pcl::PointXYZI)
