#pragma once
#include "moire_pcl/reconstruction/stereo_reconstructor.h"

namespace moire_pcl {

template <typename PointT>
void StereoReconstructor::toCloud(const Workspace& ws, pcl::PointCloud<PointT>& cloud) const {
  matchesToCloud(ws.matches(), outputSize(), organized(), cloud);
  setCloudHeader(ws.header(), frameId(), cloud);
}

template <typename PointT>
void StereoReconstructor::reconstruct(const StereoFrame& frame, pcl::PointCloud<PointT>& cloud, Workspace& ws) const {
  compute(frame, ws);
  toCloud(ws, cloud);
}

}  // namespace moire_pcl
