// Writes the hostile-input battery (hostile_inputs.h) to a folder for the command-line cases in
// CMakeLists.txt: DIR/<name>.pcd, DIR/<name>.yml, and a valid cloud DIR/box.pcd to measure.
#include "moire_pcl/io/cloud_io.h"
#include "hostile_inputs.h"

#include <pcl/point_types.h>

#include <filesystem>
#include <fstream>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_hostile_inputs DIR\n";
    return 2;
  }
  namespace fs = std::filesystem;
  const fs::path dir(argv[1]);
  fs::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream f(dir / name, std::ios::binary);
    f << content;
    if (!f) throw std::runtime_error("cannot write " + (dir / name).string());
  };
  try {
    for (const auto& in : moire_pcl::test::hostilePCDs()) write(in.name + ".pcd", in.content);
    for (const auto& r : moire_pcl::test::hostileRigs()) write(r.name + ".yml", r.text());
    for (const auto& r : moire_pcl::test::hostileRigTexts()) write(r.name + ".yml", r.text);
    // A reference plane at z = 550 mm with a 50 mm high box face on it (metres).
    pcl::PointCloud<pcl::PointXYZ> box;
    for (int i = 0; i < 60; ++i)
      for (int j = 0; j < 60; ++j) {
        const float x = -0.15f + 0.005f * i, y = -0.15f + 0.005f * j;
        const bool face = std::abs(x) < 0.05f && std::abs(y) < 0.05f;
        box.push_back(pcl::PointXYZ(x, y, face ? 0.5f : 0.55f));
      }
    moire_pcl::savePCDAtomic((dir / "box.pcd").string(), box);
  } catch (const std::exception& e) {
    std::cerr << "make_hostile_inputs: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
