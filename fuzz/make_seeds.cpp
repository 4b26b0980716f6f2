// Writes the seed corpus of the fuzz targets (fuzz/corpus/<target>/, fuzz/README.md):
//   rig_file/        the hand-written rig of tests/hostile_inputs.h, rigs saved by the library
//                    (light planes, cameras only, distortion), a sinusoid projector and the
//                    hostile rigs and rig texts of the battery;
//   pcd/             small valid clouds in the three encodings and the battery's hostile PCD files
//                    (all but the few of more than 16 kB);
//   reconstruction/  frames of a plane and of a box on it rendered for the target's rig (every
//                    flag of the input layout once), a frame of noise and an empty input.
// Run by hand when a seed is added: cmake --build build-fuzz --target fuzz_make_seeds &&
// build-fuzz/bin/fuzz_make_seeds fuzz/corpus
#include "fuzz_common.h"
#include "hostile_inputs.h"

#include "moire_pcl/io/cloud_io.h"

#include <pcl/common/io.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>

namespace fs = std::filesystem;
using namespace moire_pcl;

namespace {

void writeFile(const fs::path& path, const std::string& content) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << content;
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

void rigSeeds(const fs::path& dir) {
  writeFile(dir / "hand_written.yml", test::kHandWrittenRig);
  writeFile(dir / "sinusoid.yml", test::withRigLine(test::kHandWrittenRig, "pattern_type", "pattern_type: sinusoid"));
  auto saved = [&](const std::string& name, const StereoMoireRig& rig) {
    rig.save((dir / name).string());
  };
  const StereoMoireRig small = fuzz::makeFuzzRig(true, false);
  saved("small_projector.yml", small);
  saved("cameras_only.yml", fuzz::makeFuzzRig(false, false));
  saved("distorted.yml", fuzz::makeFuzzRig(true, true));
  StereoMoireRig planes = small;
  planes.setLightPlanes(small.lightPlanes());
  saved("light_planes.yml", planes);
  for (const auto& r : test::hostileRigs()) writeFile(dir / ("hostile_" + r.name + ".yml"), r.text());
  for (const auto& r : test::hostileRigTexts()) writeFile(dir / ("hostile_" + r.name + ".yml"), r.text);
}

void pcdSeeds(const fs::path& dir) {
  pcl::PointCloud<pcl::PointXYZI> c(4, 3);  // organized, one hole
  for (std::size_t i = 0; i < c.size(); ++i)
    c[i] = pcl::PointXYZI(0.01f * i, -0.02f * i, 0.5f + 0.001f * i, 100.0f + i);
  c[5].x = c[5].y = c[5].z = std::numeric_limits<float>::quiet_NaN();
  c.is_dense = false;
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pcl::copyPointCloud(c, xyz);
  pcl::PCDWriter w;
  auto check = [](int rc, const std::string& name) {
    if (rc != 0) throw std::runtime_error("cannot write " + name);
  };
  check(w.writeASCII((dir / "xyzi_ascii.pcd").string(), c), "xyzi_ascii.pcd");
  check(w.writeBinary((dir / "xyzi_binary.pcd").string(), c), "xyzi_binary.pcd");
  check(w.writeBinaryCompressed((dir / "xyzi_compressed.pcd").string(), c), "xyzi_compressed.pcd");
  check(w.writeASCII((dir / "xyz_ascii.pcd").string(), xyz), "xyz_ascii.pcd");
  check(w.writeBinary((dir / "xyz_binary.pcd").string(), xyz), "xyz_binary.pcd");
  check(w.writeBinaryCompressed((dir / "xyz_compressed.pcd").string(), xyz), "xyz_compressed.pcd");
  for (const auto& in : test::hostilePCDs())
    if (in.content.size() <= 16384) writeFile(dir / ("hostile_" + in.name + ".pcd"), in.content);
}

// A box face 100 mm in front of the reference plane (z 450 mm, x -70..30, y -60..60) on the
// plane, lit by the rig's projector (with the box's shadow), 3 x 3 rays a pixel, noise of 2 gl.
std::vector<cv::Mat> render(const StereoMoireRig& rig, bool box, bool sixteen) {
  const ProjectorModel& proj = rig.projector();
  const Eigen::Vector3d C = proj.centre();
  auto inBox = [&](const Eigen::Vector3d& P) { return box && P.x() > -70 && P.x() < 30 && std::abs(P.y()) < 60; };
  auto radiance = [&](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    Eigen::Vector3d P = o + (450.0 - o.z()) / d.z() * d;
    double albedo = 0.7;
    if (!inBox(P)) {
      P = o + (550.0 - o.z()) / d.z() * d;
      albedo = 0.8;
      if (inBox(P + (450.0 - P.z()) / (C.z() - P.z()) * (C - P))) return 20.0;  // in the box's shadow
    }
    Eigen::Vector2d uv;
    if (!proj.project(P, uv) || !proj.contains(uv)) return 20.0;
    return 20.0 + 200.0 * albedo * proj.pattern().value(uv.x(), 0.4);
  };
  std::uint32_t seed = 12345;
  auto noise = [&] {  // about uniform in [-2, 2] (sigma 1.2)
    seed = seed * 1664525u + 1013904223u;
    return 4.0 * (seed >> 8) / double(1u << 24) - 2.0;
  };
  std::vector<cv::Mat> images;
  for (int cam = 0; cam < 2; ++cam) {
    const CameraModel& model = cam == 0 ? rig.left() : rig.right();
    const Eigen::Matrix3d Rt = cam == 0 ? Eigen::Matrix3d::Identity() : Eigen::Matrix3d(rig.R().transpose());
    const Eigen::Vector3d o = cam == 0 ? Eigen::Vector3d::Zero() : rig.rightCentre();
    cv::Mat img(fuzz::kImageHeight, fuzz::kImageWidth, sixteen ? CV_16UC1 : CV_8UC1);
    for (int v = 0; v < img.rows; ++v)
      for (int u = 0; u < img.cols; ++u) {
        double sum = 0;
        for (int s = 0; s < 9; ++s) {
          const Eigen::Vector2d px(u + (s % 3 - 1) / 3.0, v + (s / 3 - 1) / 3.0);
          sum += radiance(o, Rt * model.backproject(px));
        }
        const double gl = std::clamp(sum / 9 + noise(), 0.0, 255.0);
        if (sixteen) img.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::lround(gl * 256));
        else img.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::lround(gl));
      }
    images.push_back(img);
  }
  return images;
}

void reconstructionSeeds(const fs::path& dir) {
  // The input layout of fuzz_reconstruction.cpp: flags, two working-range bytes, the images.
  auto frame = [&](const std::string& name, std::uint8_t flags, bool box) {
    const bool sixteen = flags & 2, distorted = flags & 4;
    std::string bytes = {static_cast<char>(flags), 0, static_cast<char>(200)};  // 100..2520 mm
    for (const cv::Mat& img : render(fuzz::makeFuzzRig(true, distorted), box, sixteen))
      bytes.append(reinterpret_cast<const char*>(img.data), img.total() * img.elemSize());
    writeFile(dir / (name + ".bin"), bytes);
  };
  frame("plane", 0, false);
  frame("box", 0, true);
  frame("box_cameras_only", 1, true);
  frame("box_16bit", 2, true);
  frame("box_distorted", 4, true);
  frame("box_projector_depth", 8, true);
  frame("box_stereo_depth_unorganized", 16 | 32, true);
  frame("box_unordered", 64, true);
  std::string noise = {0, 0, static_cast<char>(200)};
  std::uint32_t seed = 99;
  for (int i = 0; i < 2 * fuzz::kImageWidth * fuzz::kImageHeight; ++i) {
    seed = seed * 1664525u + 1013904223u;
    noise += static_cast<char>(seed >> 24);
  }
  writeFile(dir / "noise.bin", noise);
  writeFile(dir / "empty.bin", "");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_seeds CORPUS_DIR   (writes CORPUS_DIR/{rig_file,pcd,reconstruction})\n";
    return 2;
  }
  try {
    const fs::path root(argv[1]);
    for (const char* t : {"rig_file", "pcd", "reconstruction"}) fs::create_directories(root / t);
    rigSeeds(root / "rig_file");
    pcdSeeds(root / "pcd");
    reconstructionSeeds(root / "reconstruction");
  } catch (const std::exception& e) {
    std::cerr << "fuzz_make_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
