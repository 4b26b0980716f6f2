#include "moire_pcl/io/dataset_layout.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/fringe/gray_code_decoder.h"
#include "moire_pcl/io/image_io.h"

#include <opencv2/core/persistence.hpp>
#include <opencv2/core.hpp>

#include <cmath>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <optional>

namespace fs = std::filesystem;

namespace moire_pcl {

namespace {
// A file-name pattern with one frame number: text, "%%" for a literal '%', and exactly one of
// %d, %Nd (space-padded) or %0Nd (zero-padded), N <= 20. Parsed here rather than handed to
// snprintf: a layout file is user input, and "%s" or "%n" in it would be undefined behaviour.
struct FramePattern {
  std::string prefix, suffix;
  int width = 0;
  bool zero_pad = false;
};

std::optional<FramePattern> parseFramePattern(const std::string& pattern, std::string& problem) {
  FramePattern fp;
  bool found = false;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    std::string& out = found ? fp.suffix : fp.prefix;
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    const bool zero = j < pattern.size() && pattern[j] == '0';
    if (zero) ++j;
    const std::size_t digits = j;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) ++j;
    if (j >= pattern.size() || pattern[j] != 'd' || j - digits > 2 || (zero && j == digits)) {
      problem = "'" + pattern.substr(i, std::min<std::size_t>(j + 1, pattern.size()) - i) + "' is not %d, %Nd or %0Nd";
      return std::nullopt;
    }
    if (found) {
      problem = "more than one frame number conversion";
      return std::nullopt;
    }
    found = true;
    fp.zero_pad = zero;
    fp.width = j > digits ? std::stoi(pattern.substr(digits, j - digits)) : 0;
    if (fp.width > 20) {
      problem = "field width " + std::to_string(fp.width) + " is above 20";
      return std::nullopt;
    }
    i = j;
  }
  if (!found) {
    problem = "no frame number conversion (%d, %Nd or %0Nd)";
    return std::nullopt;
  }
  return fp;
}

FramePattern checkedFramePattern(const std::string& pattern, const std::string& key, const std::string& layout) {
  std::string problem;
  const auto fp = parseFramePattern(pattern, problem);
  if (!fp)
    throw IoError("layout '" + layout + "': '" + key + "' pattern '" + pattern + "': " + problem +
                  "; it needs exactly one frame number (%d, %Nd or %0Nd), and %% for a literal %");
  return *fp;
}

std::string format(const std::string& pattern, int frame) {
  // Patterns were checked at load; the check here keeps this safe for any string.
  const FramePattern fp = checkedFramePattern(pattern, "pattern", "?");
  std::string n = std::to_string(std::abs(static_cast<long long>(frame)));
  const std::string sign = frame < 0 ? "-" : "";
  const std::size_t width = static_cast<std::size_t>(fp.width);
  if (fp.zero_pad && n.size() + sign.size() < width) n.insert(0, width - n.size() - sign.size(), '0');
  n = sign + n;
  if (n.size() < width) n.insert(0, width - n.size(), ' ');
  return fp.prefix + n + fp.suffix;
}
double number(const cv::FileNode& n, const std::string& key) {
  if (n.empty() || !(n.isReal() || n.isInt())) throw RigError(key, "missing or not a number (layout file)");
  return static_cast<double>(n);
}
}  // namespace

DatasetLayout DatasetLayout::load(const std::string& path) {
  cv::FileStorage f;
  try {
    if (!f.open(path, cv::FileStorage::READ)) throw IoError("cannot open layout '" + path + "'");
  } catch (const cv::Exception& e) {
    throw IoError("cannot parse layout '" + path + "': " + e.msg);
  }
  DatasetLayout l;
  l.name_ = f["name"].empty() ? fs::path(path).stem().string() : static_cast<std::string>(f["name"]);
  l.left_ = static_cast<std::string>(f["left"]);
  l.right_ = static_cast<std::string>(f["right"]);
  checkedFramePattern(l.left_, "left", path);
  checkedFramePattern(l.right_, "right", path);
  if (!f["white"].empty()) l.white_ = static_cast<int>(f["white"]);
  if (!f["black"].empty()) l.black_ = static_cast<int>(f["black"]);
  const cv::FileNode shots = f["shots"];
  if (shots.isMap())
    for (const auto& s : shots) l.shots_[s.name()] = static_cast<int>(s);
  if (!f["gray_normal"].empty()) f["gray_normal"] >> l.gray_normal_;
  if (!f["gray_inverse"].empty()) f["gray_inverse"] >> l.gray_inverse_;
  if (l.gray_normal_.size() != l.gray_inverse_.size())
    throw IoError("layout '" + path + "': gray_normal and gray_inverse need the same length");
  if (!f["rig"].empty()) {
    if (!f["cx_right"].empty()) throw RigError("cx_right", "is for inline cameras; a rig file gives M2 (layout file)");
    l.rig_ = StereoMoireRig::load((fs::path(path).parent_path() / static_cast<std::string>(f["rig"])).string());
  } else {
    const int w = static_cast<int>(number(f["image_width"], "image_width"));
    const int h = static_cast<int>(number(f["image_height"], "image_height"));
    Eigen::Matrix3d K;
    K << number(f["fx"], "fx"), 0, number(f["cx"], "cx"), 0, number(f["fy"], "fy"), number(f["cy"], "cy"), 0, 0, 1;
    // Cropped rectified pairs (the crop differing between the cameras) have their own cx each.
    Eigen::Matrix3d K2 = K;
    if (!f["cx_right"].empty()) K2(0, 2) = number(f["cx_right"], "cx_right");
    const double b = number(f["baseline_mm"], "baseline_mm");
    l.rig_ = StereoMoireRig(CameraModel(K, {}, {w, h}), CameraModel(K2, {}, {w, h}), Eigen::Matrix3d::Identity(),
                            Eigen::Vector3d(-b, 0, 0));
    l.rig_.validate();
  }
  const int W = l.rig_.left().imageSize().width;
  for (auto [key, width] : {std::pair<const char*, int*>{"left_image_width", &l.left_width_},
                            std::pair<const char*, int*>{"right_image_width", &l.right_width_}}) {
    if (f[key].empty()) continue;
    const double x = number(f[key], key);
    if (!(x >= 1 && x <= W && x == std::floor(x)))
      throw RigError(key, "must be a whole number of pixels in 1.." + std::to_string(W) + " (layout file)");
    *width = static_cast<int>(x);
  }
  if (!f["gray_rows_normal"].empty()) f["gray_rows_normal"] >> l.gray_rows_normal_;
  if (!f["gray_rows_inverse"].empty()) f["gray_rows_inverse"] >> l.gray_rows_inverse_;
  if (l.gray_rows_normal_.size() != l.gray_rows_inverse_.size())
    throw IoError("layout '" + path + "': gray_rows_normal and gray_rows_inverse need the same length");
  if (!f["rectify"].empty()) {
    const std::string how = f["rectify"].isString() ? static_cast<std::string>(f["rectify"]) : std::string("?");
    if (how != "gray_code") throw IoError("layout '" + path + "': 'rectify' can only be gray_code");
    if (l.gray_normal_.empty() || l.gray_rows_normal_.empty())
      throw IoError("layout '" + path + "': 'rectify: gray_code' needs gray_normal/gray_inverse (columns) and "
                    "gray_rows_normal/gray_rows_inverse (rows)");
    if (!f["rig"].empty())
      throw IoError("layout '" + path + "': 'rectify: gray_code' is for uncalibrated pairs; a rig file already "
                    "rectifies (give the rectified pair's nominal cameras inline)");
    l.rectify_ = true;
    if (!f["rectify_min_disparity_px"].empty())
      l.rectify_min_disparity_px_ = number(f["rectify_min_disparity_px"], "rectify_min_disparity_px");
  }
  if (!f["sequence"].empty()) f["sequence"] >> l.sequence_;
  if (!f["sequence"].empty() && l.sequence_.size() < 3)
    throw IoError("layout '" + path + "': 'sequence' needs at least 3 frames");
  return l;
}

std::string DatasetLayout::leftPath(const std::string& root, int frame) const {
  return (fs::path(root) / format(left_, frame)).string();
}
std::string DatasetLayout::rightPath(const std::string& root, int frame) const {
  return (fs::path(root) / format(right_, frame)).string();
}

int DatasetLayout::frameOf(const std::string& name) const {
  const auto it = shots_.find(name);
  if (it != shots_.end()) return it->second;
  try {
    size_t used = 0;
    const int k = std::stoi(name, &used);
    if (used == name.size() && k >= 0) return k;  // frame numbers count from 0
  } catch (...) {
  }
  std::string known;
  for (const auto& [n, k] : shots_) known += " " + n;
  throw ParameterError("layout '" + name_ + "' has no shot '" + name + "' (named shots:" + known + ", or give a frame number)");
}

cv::Mat DatasetLayout::image(const std::string& root, int frame, bool left) const {
  cv::Mat m = rawImage(root, frame, left);
  if (!rectify_) return m;
  const UncalibratedRectification& r = rectification(root);
  return left ? r.warpLeft(m) : r.warpRight(m);
}

const UncalibratedRectification& DatasetLayout::rectification(const std::string& root) const {
  if (!rectify_) throw ParameterError("layout '" + name_ + "' does not rectify (no 'rectify: gray_code')");
  std::lock_guard<std::mutex> lock(cache_->mutex);
  auto& cached = cache_->by_root[root];
  if (cached) return *cached;
  // Both codes of both views, on the raw images; equal (column, row) codes are the matches.
  const GrayCodeDecoder decoder;
  cv::Mat codes[2][2];  // [view][columns, rows]
  for (int view = 0; view < 2; ++view) {
    const bool left = view == 0;
    const GrayCodeSequence cols = codeSequence(root, left, gray_normal_, gray_inverse_, true);
    const GrayCodeSequence rows = codeSequence(root, left, gray_rows_normal_, gray_rows_inverse_, true);
    codes[view][0] = decoder.decode(cols.normal, cols.inverse, cols.white, cols.black);
    codes[view][1] = decoder.decode(rows.normal, rows.inverse, rows.white, rows.black);
  }
  const CodeCorrespondences m = matchCodeCentroids(codes[0][0], codes[0][1], codes[1][0], codes[1][1]);
  UncalibratedRectification::Params p;
  p.min_disparity_px = rectify_min_disparity_px_;
  cached = std::make_unique<UncalibratedRectification>(
      UncalibratedRectification::compute(m, rig_.left().imageSize(), p));
  return *cached;
}

cv::Mat DatasetLayout::rawImage(const std::string& root, int frame, bool left) const {
  const std::string path = left ? leftPath(root, frame) : rightPath(root, frame);
  cv::Mat m = readGrayImage(path);
  const int width = left ? left_width_ : right_width_;
  if (width > 0) {
    if (m.cols != width)
      throw ImageError("'" + path + "' is " + std::to_string(m.cols) + " px wide; the layout says " +
                       std::to_string(width));
    // Padded on the right to the rig's width by repeating the last column: no pixel moves (cx
    // holds), and a constant row extension adds no edge.
    const int pad = rig_.left().imageSize().width - width;
    if (pad > 0) cv::copyMakeBorder(m, m, 0, 0, 0, pad, cv::BORDER_REPLICATE);
  }
  const cv::Size expected = rig_.left().imageSize();
  if (m.size() != expected)
    throw ImageError("'" + path + "' is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + " but the layout's cameras are " +
                     std::to_string(expected.width) + "x" + std::to_string(expected.height));
  return m;
}

StereoFrame DatasetLayout::shot(const std::string& root, const std::string& name, bool normalize) const {
  const int k = frameOf(name);
  StereoFrame f;
  f.left.push_back(image(root, k, true));
  f.right.push_back(image(root, k, false));
  if (f.left[0].depth() != f.right[0].depth())
    throw ImageError("frame " + std::to_string(k) + ": the left and right images differ in bit depth");
  f.seq = static_cast<std::uint32_t>(k);
  if (normalize) {
    if (!hasWhiteBlack()) throw ParameterError("layout '" + name_ + "' has no white/black frames to normalise with");
    f.left[0] = normalizeStripes(f.left[0], image(root, white_, true), image(root, black_, true));
    f.right[0] = normalizeStripes(f.right[0], image(root, white_, false), image(root, black_, false));
  }
  return f;
}

std::vector<cv::Mat> DatasetLayout::sequence(const std::string& root, bool left) const {
  if (!hasSequence()) throw ParameterError("layout '" + name_ + "' has no 'sequence' of frames");
  std::vector<cv::Mat> s;
  for (int k : sequence_) s.push_back(image(root, k, left));
  return s;
}

GrayCodeSequence DatasetLayout::grayCode(const std::string& root, bool left) const {
  if (!hasGrayCode()) throw ParameterError("layout '" + name_ + "' has no Gray-code frames");
  return codeSequence(root, left, gray_normal_, gray_inverse_);
}

GrayCodeSequence DatasetLayout::grayCodeRows(const std::string& root, bool left) const {
  if (!hasGrayCodeRows()) throw ParameterError("layout '" + name_ + "' has no Gray-code row frames");
  return codeSequence(root, left, gray_rows_normal_, gray_rows_inverse_);
}

GrayCodeSequence DatasetLayout::codeSequence(const std::string& root, bool left, const std::vector<int>& normal,
                                             const std::vector<int>& inverse, bool raw) const {
  auto load = [&](int k) { return raw ? rawImage(root, k, left) : image(root, k, left); };
  GrayCodeSequence s;
  if (hasWhiteBlack()) {
    s.white = load(white_);
    s.black = load(black_);
  }
  for (int k : normal) s.normal.push_back(load(k));
  for (int k : inverse) s.inverse.push_back(load(k));
  return s;
}

}  // namespace moire_pcl
