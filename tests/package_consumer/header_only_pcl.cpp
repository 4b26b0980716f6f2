// Compiled with PCL_NO_PRECOMPILE only (not MOIRE_PCL_NO_PRECOMPILE): pcl::PointXYZRGB has no
// instantiation in libmoire_pcl, so this links only if PCL's define made the headers include
// their implementations.
#ifndef PCL_NO_PRECOMPILE
#error "built without PCL_NO_PRECOMPILE"
#endif
#ifdef MOIRE_PCL_NO_PRECOMPILE
#error "MOIRE_PCL_NO_PRECOMPILE is set: this file must test PCL_NO_PRECOMPILE alone"
#endif
#include "consumer.h"

#include <moire_pcl/filters/fringe_order_filter.h>
#include <moire_pcl/filters/reference_plane_filter.h>

#include <cmath>

pcl::PointCloud<pcl::PointXYZRGB>::Ptr objectsRGB(const moire_pcl::StereoReconstructor& rec,
                                                  const moire_pcl::StereoFrame& frame,
                                                  const moire_pcl::StereoMoireRig& rig,
                                                  std::size_t& cloud_points) {
  auto ws = rec.createWorkspace();
  rec.compute(frame, *ws);
  pcl::PointCloud<pcl::PointXYZRGB>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZRGB>);
  rec.toCloud(*ws, *cloud);
  cloud_points = 0;
  for (const auto& p : *cloud) cloud_points += std::isfinite(p.z);

  moire_pcl::FringeOrderFilter<pcl::PointXYZRGB> order(true);  // removed indices: keep-organized needs them
  order.setOrderStepFromRig(rig);
  order.setKeepOrganized(true);
  order.setInputCloud(cloud);
  pcl::PointCloud<pcl::PointXYZRGB>::Ptr consistent(new pcl::PointCloud<pcl::PointXYZRGB>);
  order.filter(*consistent);

  moire_pcl::ReferencePlaneFilter<pcl::PointXYZRGB>::Ptr off_plane(new moire_pcl::ReferencePlaneFilter<pcl::PointXYZRGB>);
  off_plane->setPlaneFromRig(rig);
  off_plane->setNegative(true);
  off_plane->setInputCloud(consistent);
  pcl::PointCloud<pcl::PointXYZRGB>::Ptr objects(new pcl::PointCloud<pcl::PointXYZRGB>);
  off_plane->filter(*objects);
  return objects;
}
