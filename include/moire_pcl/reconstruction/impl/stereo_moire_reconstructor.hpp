#pragma once
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/reconstruction/stereo_moire_reconstructor.h"

namespace moire_pcl {

template <typename PointT>
void StereoMoireReconstructor::toCloud(const Workspace& ws, pcl::PointCloud<PointT>& cloud) const {
  matchesToCloud(ws.matches(), outputSize(), params_.organized, cloud);
}

template <typename PointT>
void StereoMoireReconstructor::reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud,
                                           Workspace& ws) const {
  requireSingleShot(frame, "the stereo-moire reconstruction");
  match(frame.left.front(), frame.right.front(), ws);
  toCloud(ws, cloud);
  setCloudHeader(frame, params_.frame_id, cloud);
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr StereoMoireReconstructor::reconstruct(const StereoFrame& frame,
                                                                           ReconstructionStats* stats) const {
  Workspace ws;
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  reconstruct(frame, *cloud, ws);
  if (stats) *stats = ws.stats();
  return cloud;
}

}  // namespace moire_pcl
