#include "moire_pcl/io/video_capture_source.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>

namespace moire_pcl {

namespace {
bool isIndex(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

void open(cv::VideoCapture& cap, const std::string& what, int api) {
  bool ok = false;
  try {
    ok = isIndex(what) ? cap.open(std::stoi(what), api) : cap.open(what, api);
  } catch (const cv::Exception& e) {
    throw IoError("cannot open video input '" + what + "': " + e.msg);
  }
  if (!ok || !cap.isOpened())
    throw IoError("cannot open video input '" + what + "' (no such device or unreadable video file)");
}

cv::Mat toGray(const cv::Mat& in) {
  cv::Mat g;
  if (in.channels() == 3) cv::cvtColor(in, g, cv::COLOR_BGR2GRAY);
  else if (in.channels() == 4) cv::cvtColor(in, g, cv::COLOR_BGRA2GRAY);
  else g = in.clone();
  if (g.depth() != CV_8U && g.depth() != CV_16U) g.convertTo(g, CV_8U);
  return g;
}
}  // namespace

VideoCaptureSource::VideoCaptureSource(const std::string& left, const std::string& right, const StereoMoireRig& rig)
    : VideoCaptureSource(left, right, rig, Params()) {}

VideoCaptureSource::VideoCaptureSource(const std::string& left, const std::string& right, const StereoMoireRig& rig,
                                       const Params& params)
    : rig_(rig), params_(params), left_name_(left), right_name_(right) {
  if (params.steps < 1) throw ParameterError("VideoCaptureSource: steps must be >= 1");
  rig_.validate();
  open(left_, left, params.api);
  open(right_, right, params.api);
  files_ = !isIndex(left) && !isIndex(right);
}

std::size_t VideoCaptureSource::size() const {
  if (!files_) return params_.max_frames;
  const double n = std::min(left_.get(cv::CAP_PROP_FRAME_COUNT), right_.get(cv::CAP_PROP_FRAME_COUNT));
  const std::size_t frames = n > 0 ? static_cast<std::size_t>(n) / params_.steps : 0;
  return params_.max_frames ? std::min(frames, params_.max_frames) : frames;
}

bool VideoCaptureSource::rewind() {
  if (!files_) return false;
  produced_ = 0;
  return left_.set(cv::CAP_PROP_POS_FRAMES, 0) && right_.set(cv::CAP_PROP_POS_FRAMES, 0);
}

bool VideoCaptureSource::grab(StereoFrame& frame) {
  if (params_.max_frames && produced_ >= params_.max_frames) return false;
  StereoFrame f;
  const double pos_ms = left_.get(cv::CAP_PROP_POS_MSEC);
  for (int k = 0; k < params_.steps; ++k) {
    if (!left_.grab() || !right_.grab()) return false;
    cv::Mat l, r;
    if (!left_.retrieve(l) || !right_.retrieve(r) || l.empty() || r.empty()) return false;
    f.left.push_back(toGray(l));
    f.right.push_back(toGray(r));
    const cv::Size want = rig_.left().imageSize();
    if (f.left.back().size() != want || f.right.back().size() != want)
      throw ImageError("video frames are " + std::to_string(f.left.back().cols) + "x" + std::to_string(f.left.back().rows) +
                       " (left '" + left_name_ + "') and " + std::to_string(f.right.back().cols) + "x" +
                       std::to_string(f.right.back().rows) + " (right '" + right_name_ + "'), the rig says " +
                       std::to_string(want.width) + "x" + std::to_string(want.height));
  }
  f.seq = static_cast<std::uint32_t>(produced_++);
  if (files_ && pos_ms >= 0) {
    f.stamp_us = static_cast<std::uint64_t>(pos_ms * 1000.0 + 0.5);
  } else {
    f.stamp_us = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
  }
  frame = std::move(f);
  return true;
}

}  // namespace moire_pcl
