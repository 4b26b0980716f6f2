#pragma once
#include "moire_pcl/grabber/stereo_moire_file_grabber.h"

namespace moire_pcl {

template <typename PointT>
void StereoMoireFileGrabberBase::cloudAt(std::size_t idx, pcl::PointCloud<PointT>& cloud) const {
  auto ws = takeWorkspace();
  reconstructor_->reconstruct(source_.load(idx), cloud, *ws);
  returnWorkspace(std::move(ws));  // not after an exception: a broken workspace is dropped
}

template <typename PointT>
StereoMoireFileGrabber<PointT>::StereoMoireFileGrabber(const std::string& dir, float fps, bool repeat)
    : StereoMoireFileGrabber(dir, fps, repeat, StereoReconstructor::Params()) {}

template <typename PointT>
StereoMoireFileGrabber<PointT>::StereoMoireFileGrabber(const std::string& dir, float fps, bool repeat,
                                                       const StereoReconstructor::Params& params)
    : StereoMoireFileGrabberBase(dir, fps, repeat, params) {
  sig_cloud_ = this->template createSignal<sig_cb_moire_file_cloud>();
}

template <typename PointT>
const typename pcl::PointCloud<PointT>::ConstPtr StereoMoireFileGrabber<PointT>::operator[](std::size_t idx) const {
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  cloudAt(idx, *cloud);
  return cloud;
}

template <typename PointT>
void StereoMoireFileGrabber<PointT>::publish(std::size_t idx) {
  // The cloud first: a frame that does not reconstruct is not published, not even its name.
  const auto cloud = sig_cloud_->num_slots() > 0 ? (*this)[idx] : nullptr;
  if (sig_file_name_->num_slots() > 0) (*sig_file_name_)(getLeftFileNameAtIndex(idx));
  if (cloud) (*sig_cloud_)(cloud);
}

}  // namespace moire_pcl
