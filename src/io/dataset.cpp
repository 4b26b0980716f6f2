#include "moire_pcl/io/dataset.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/image_io.h"

#include <opencv2/core/persistence.hpp>

#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

namespace fs = std::filesystem;

namespace moire_pcl {

namespace {
const char* kManifest = "dataset.yml";
const char* kFormat = "moire_pcl-dataset";

std::vector<std::string> readNames(const cv::FileNode& n, const std::string& what) {
  std::vector<std::string> out;
  if (n.isString()) out.push_back(static_cast<std::string>(n));
  else if (n.isSeq())
    for (const auto& e : n) out.push_back(static_cast<std::string>(e));
  if (out.empty()) throw IoError("dataset manifest: a frame has no " + what + " images");
  return out;
}
}  // namespace

ImageSequenceSource::ImageSequenceSource(const std::string& dir) : dir_(dir) {
  const std::string manifest = (fs::path(dir) / kManifest).string();
  if (!fs::exists(manifest)) throw IoError("'" + dir + "' is not a dataset folder (no " + kManifest + ")");
  cv::FileStorage f;
  try {
    f.open(manifest, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw IoError("cannot parse '" + manifest + "': " + e.msg);
  }
  if (!f.isOpened()) throw IoError("cannot open '" + manifest + "'");
  if (static_cast<std::string>(f["format"]) != kFormat)
    throw IoError("'" + manifest + "' is not a moire_pcl dataset manifest (format: " + kFormat + ")");
  const std::string rig_file = f["rig"].empty() ? "rig.yml" : static_cast<std::string>(f["rig"]);
  rig_ = StereoMoireRig::load(path(rig_file));
  steps_ = f["steps"].empty() ? 1 : static_cast<int>(f["steps"]);
  if (steps_ < 1) throw IoError("dataset manifest: steps must be >= 1");
  const cv::FileNode frames = f["frames"];
  if (!frames.isSeq()) throw IoError("dataset manifest: 'frames' must be a list");
  for (const auto& fr : frames) {
    DatasetFrame d;
    d.left = readNames(fr["left"], "left");
    d.right = readNames(fr["right"], "right");
    if (static_cast<int>(d.left.size()) != steps_ || static_cast<int>(d.right.size()) != steps_)
      throw IoError("dataset manifest: frame " + std::to_string(frames_.size()) + " needs " + std::to_string(steps_) +
                    " images per camera");
    d.stamp_us = fr["stamp_us"].empty() ? 0 : static_cast<std::uint64_t>(static_cast<double>(fr["stamp_us"]));
    d.seq = fr["seq"].empty() ? static_cast<std::uint32_t>(frames_.size()) : static_cast<std::uint32_t>(static_cast<int>(fr["seq"]));
    const cv::FileNode pose = fr["pose"];
    if (!pose.empty()) {
      std::vector<double> p;
      pose >> p;
      if (p.size() != 7) throw IoError("dataset manifest: pose needs 7 numbers (x y z qw qx qy qz)");
      d.has_pose = true;
      d.position_mm = {p[0], p[1], p[2]};
      d.orientation = Eigen::Quaterniond(p[3], p[4], p[5], p[6]).normalized();
    }
    frames_.push_back(std::move(d));
  }
}

std::string ImageSequenceSource::path(const std::string& relative) const {
  const fs::path p(relative);
  return p.is_absolute() ? relative : (fs::path(dir_) / p).string();
}

const DatasetFrame& ImageSequenceSource::entry(std::size_t index) const {
  if (index >= frames_.size())
    throw IoError("dataset '" + dir_ + "' has " + std::to_string(frames_.size()) + " frames, asked for frame " +
                  std::to_string(index));
  return frames_[index];
}

StereoFrame ImageSequenceSource::load(std::size_t index) const {
  const DatasetFrame& d = entry(index);
  std::vector<std::string> l, r;
  for (const auto& s : d.left) l.push_back(path(s));
  for (const auto& s : d.right) r.push_back(path(s));
  StereoFrame f = loadStereoFrame(l, r, rig_.left().imageSize());
  f.stamp_us = d.stamp_us;
  f.seq = d.seq;
  if (d.has_pose) {
    f.sensor_origin = Eigen::Vector4f(static_cast<float>(d.position_mm.x() * 1e-3), static_cast<float>(d.position_mm.y() * 1e-3),
                                      static_cast<float>(d.position_mm.z() * 1e-3), 1.0f);
    f.sensor_orientation = d.orientation.cast<float>();
  }
  return f;
}

bool ImageSequenceSource::grab(StereoFrame& frame) {
  if (next_ >= frames_.size()) return false;
  frame = load(next_++);
  return true;
}

// ---------------------------------------------------------------------------------------------
DatasetWriter::DatasetWriter(const std::string& dir, const StereoMoireRig& rig) : dir_(dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw IoError("cannot create dataset folder '" + dir + "'");
  rig.save((fs::path(dir) / "rig.yml").string());
}

DatasetWriter::~DatasetWriter() {
  try {
    close();
  } catch (...) {  // destructors must not throw; close() explicitly to see errors
  }
}

void DatasetWriter::write(const StereoFrame& frame) {
  if (closed_) throw IoError("dataset '" + dir_ + "' is closed");
  if (frame.empty() || frame.left.size() != frame.right.size()) throw ImageError("cannot record an incomplete frame");
  if (steps_ < 0) steps_ = static_cast<int>(frame.left.size());
  if (static_cast<int>(frame.left.size()) != steps_)
    throw ImageError("all frames of a dataset need the same number of images per camera");
  DatasetFrame d;
  const std::size_t i = frames_.size();
  for (int k = 0; k < steps_; ++k) {
    std::ostringstream l, r;
    l << "frame_" << std::setw(6) << std::setfill('0') << i << "_left_" << k << ".png";
    r << "frame_" << std::setw(6) << std::setfill('0') << i << "_right_" << k << ".png";
    writeImageAtomic((fs::path(dir_) / l.str()).string(), frame.left[k]);
    writeImageAtomic((fs::path(dir_) / r.str()).string(), frame.right[k]);
    d.left.push_back(l.str());
    d.right.push_back(r.str());
  }
  d.stamp_us = frame.stamp_us;
  d.seq = frame.seq;
  d.has_pose = true;
  d.position_mm = frame.sensor_origin.head<3>().cast<double>() * 1e3;
  d.orientation = frame.sensor_orientation.cast<double>();
  frames_.push_back(std::move(d));
}

void DatasetWriter::close() {
  if (closed_) return;
  closed_ = true;
  const std::string manifest = (fs::path(dir_) / kManifest).string();
  std::string text;
  try {
    cv::FileStorage f(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    f << "format" << kFormat << "version" << 1 << "rig" << "rig.yml" << "steps" << std::max(1, steps_);
    f << "frames" << "[";
    for (const auto& d : frames_) {
      f << "{";
      f << "left" << d.left << "right" << d.right;
      f << "stamp_us" << static_cast<double>(d.stamp_us) << "seq" << static_cast<int>(d.seq);
      if (d.has_pose)
        f << "pose" << std::vector<double>{d.position_mm.x(), d.position_mm.y(), d.position_mm.z(), d.orientation.w(),
                                           d.orientation.x(), d.orientation.y(), d.orientation.z()};
      f << "}";
    }
    f << "]";
    text = f.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw IoError("cannot write '" + manifest + "': " + e.msg);
  }
  writeTextFileAtomic(manifest, text);
}

}  // namespace moire_pcl
