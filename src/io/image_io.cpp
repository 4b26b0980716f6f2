#include "moire_pcl/io/image_io.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/atomic_file.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace moire_pcl {

cv::Mat readGrayImage(const std::string& path) {
  {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw ImageError("cannot open image '" + path + "' (missing or unreadable)");
    f.seekg(0, std::ios::end);
    if (f.tellg() <= 0) throw ImageError("image '" + path + "' is an empty file");
  }
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw ImageError("cannot decode image '" + path + "': " + e.msg);
  }
  if (img.empty()) throw ImageError("cannot decode image '" + path + "' (not an image OpenCV can read)");
  if (img.depth() != CV_8U && img.depth() != CV_16U)
    throw ImageError("image '" + path + "' must be 8- or 16-bit, it has another pixel depth");
  if (img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  else if (img.channels() != 1)
    throw ImageError("image '" + path + "' has " + std::to_string(img.channels()) + " channels");
  if (img.cols < 3 || img.rows < 1) throw ImageError("image '" + path + "' is too small");
  return img;
}

std::vector<std::string> splitList(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

StereoFrame loadStereoFrame(const std::vector<std::string>& left, const std::vector<std::string>& right,
                            cv::Size expected) {
  if (left.empty() || right.empty()) throw ImageError("a frame needs at least one left and one right image");
  if (left.size() != right.size())
    throw ImageError("got " + std::to_string(left.size()) + " left and " + std::to_string(right.size()) +
                     " right images; a frame has the same number for each camera");
  StereoFrame f;
  for (const auto& p : left) f.left.push_back(readGrayImage(p));
  for (const auto& p : right) f.right.push_back(readGrayImage(p));
  const cv::Mat& ref = f.left.front();
  auto check = [&](const cv::Mat& m, const std::string& path) {
    if (m.size() != ref.size())
      throw ImageError("image '" + path + "' is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + " but '" +
                       left.front() + "' is " + std::to_string(ref.cols) + "x" + std::to_string(ref.rows));
    if (m.depth() != ref.depth())
      throw ImageError("image '" + path + "' and '" + left.front() + "' differ in bit depth (8 vs 16 bit)");
  };
  for (size_t i = 0; i < left.size(); ++i) check(f.left[i], left[i]);
  for (size_t i = 0; i < right.size(); ++i) check(f.right[i], right[i]);
  if (expected.area() > 0 && ref.size() != expected)
    throw ImageError("images are " + std::to_string(ref.cols) + "x" + std::to_string(ref.rows) +
                     " but the rig file says " + std::to_string(expected.width) + "x" + std::to_string(expected.height));
  return f;
}

void writeImageAtomic(const std::string& path, const cv::Mat& image) {
  const auto dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? ".png" : path.substr(dot);
  const std::string tmp = temporaryPathFor(path, ext);  // the extension picks the encoder
  bool ok = false;
  try {
    ok = cv::imwrite(tmp, image);
  } catch (const cv::Exception& e) {
    std::remove(tmp.c_str());
    throw IoError("cannot write image '" + path + "': " + e.msg);
  }
  if (!ok) {
    std::remove(tmp.c_str());
    throw IoError("cannot write image '" + path + "'");
  }
  commitTemporaryFile(tmp, path);
}

cv::Mat colorizeDepth(const cv::Mat& depth, double z_min, double z_max, int dilate_px) {
  if (depth.type() != CV_32FC1) throw ImageError("colorizeDepth: the depth image must be CV_32FC1 (NaN where unknown)");
  if (dilate_px < 0) throw ParameterError("colorizeDepth: dilate_px must be >= 0");
  if (z_min >= z_max) {
    std::vector<float> z;
    for (int v = 0; v < depth.rows; ++v)
      for (int u = 0; u < depth.cols; ++u)
        if (std::isfinite(depth.at<float>(v, u))) z.push_back(depth.at<float>(v, u));
    if (z.empty()) return cv::Mat::zeros(depth.size(), CV_8UC3);
    std::sort(z.begin(), z.end());
    z_min = z[z.size() / 100];
    z_max = z[z.size() * 99 / 100];
    if (z_max <= z_min) z_max = z_min + 1e-3;
  }
  cv::Mat gray(depth.size(), CV_8U, cv::Scalar(0)), mask(depth.size(), CV_8U, cv::Scalar(0));
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.at<float>(v, u);
      if (!std::isfinite(z)) continue;
      const double t = std::min(1.0, std::max(0.0, (z - z_min) / (z_max - z_min)));
      // near = warm; the darkest ends of TURBO are skipped so that points stand out on black
      gray.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::lround(30 + 200 * (1.0 - t)));
      mask.at<std::uint8_t>(v, u) = 255;
    }
  if (dilate_px > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * dilate_px + 1, 1));
    cv::dilate(gray, gray, k);
    cv::dilate(mask, mask, k);
  }
  cv::Mat color;
  cv::applyColorMap(gray, color, cv::COLORMAP_TURBO);
  color.setTo(cv::Scalar(0, 0, 0), ~mask);
  return color;
}

namespace {
cv::Mat toBgr8(const cv::Mat& m) {
  cv::Mat g = m;
  if (m.depth() == CV_16U) m.convertTo(g, CV_8U, 1.0 / 257.0);
  cv::Mat out;
  if (g.channels() == 1) cv::cvtColor(g, out, cv::COLOR_GRAY2BGR);
  else out = g.clone();
  return out;
}
void label(cv::Mat& img, const std::string& text) {
  const double scale = std::max(0.5, img.cols / 900.0);
  cv::putText(img, text, {10, static_cast<int>(28 * scale)}, cv::FONT_HERSHEY_SIMPLEX, scale, {0, 0, 0}, 4, cv::LINE_AA);
  cv::putText(img, text, {10, static_cast<int>(28 * scale)}, cv::FONT_HERSHEY_SIMPLEX, scale, {255, 255, 255}, 1,
              cv::LINE_AA);
}
}  // namespace

cv::Mat makePreview(const cv::Mat& left, const cv::Mat& right, const cv::Mat& depth_color, const std::string& caption) {
  cv::Mat l = toBgr8(left), r = toBgr8(right), d = depth_color.empty() ? cv::Mat::zeros(l.size(), CV_8UC3) : toBgr8(depth_color);
  label(l, "left camera");
  label(r, "right camera");
  label(d, caption.empty() ? "depth (near = red)" : caption);
  cv::Mat panel;
  cv::hconcat(std::vector<cv::Mat>{l, r, d}, panel);
  return panel;
}

}  // namespace moire_pcl
