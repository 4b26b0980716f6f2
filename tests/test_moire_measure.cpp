// moire_measure as a user runs it: synthetic clouds with known dimensions written to PCD, text
// and JSON reports in mm, a given reference plane (mm, or from a rig file), and bad input that
// must end in a clear message, a non-zero exit and no output file.
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {

struct CmdResult {
  int code;
  std::string out, err;
};

CmdResult measure(const std::string& args) {
  static TempDir errdir;
  const std::string errfile = errdir.file("stderr.txt");
  const test::CmdResult r = test::runCommand(std::string(MOIRE_BIN_DIR) + "/moire_measure " + args + " 2>" + errfile);
  std::ifstream e(errfile);
  std::string err((std::istreambuf_iterator<char>(e)), std::istreambuf_iterator<char>());
  return {r.code, r.output, err};
}

/// The number after "key": in a JSON text (first occurrence after `after`, if given).
double jsonNumber(const std::string& json, const std::string& key, const std::string& after = "") {
  const std::size_t from = after.empty() ? 0 : json.find("\"" + after + "\"");
  if (from == std::string::npos) return std::nan("");
  std::smatch m;
  const std::string rest = json.substr(from);
  if (!std::regex_search(rest, m, std::regex("\"" + key + "\": (-?[0-9.]+|null)"))) return std::nan("");
  return m[1] == "null" ? std::nan("") : std::stod(m[1]);
}

/// Reference plane z = 550 mm and a face `height_mm` in front of it (metres in the cloud),
/// `n_plane` / `n_face` points, 0.2 mm noise, some NaN holes.
pcl::PointCloud<pcl::PointXYZI> planeAndFace(double height_mm, int n_plane, int n_face) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.2e-3);
  std::uniform_real_distribution<double> u(0, 1);
  pcl::PointCloud<pcl::PointXYZI> c;
  auto add = [&](double x, double y, double z) {
    pcl::PointXYZI p;
    p.x = static_cast<float>(x), p.y = static_cast<float>(y), p.z = static_cast<float>(z + noise(rng)), p.intensity = 100;
    c.push_back(p);
  };
  for (int i = 0; i < n_plane;) {
    const double x = -0.2 + 0.4 * u(rng), y = -0.15 + 0.3 * u(rng);
    if (std::abs(x) < 0.05 && std::abs(y) < 0.1) continue;
    add(x, y, 0.55);
    ++i;
  }
  for (int i = 0; i < n_face; ++i) add(-0.05 + 0.1 * u(rng), -0.1 + 0.2 * u(rng), 0.55 - height_mm * 1e-3);
  pcl::PointXYZI nan;
  nan.x = nan.y = nan.z = std::nanf("");
  for (int i = 0; i < 10; ++i) c.push_back(nan);
  c.width = static_cast<std::uint32_t>(c.size());
  c.height = 1;
  c.is_dense = false;
  return c;
}

}  // namespace

TEST(MoireMeasure, ThicknessInJsonAndText) {
  TempDir dir;
  savePCDAtomic(dir.file("box.pcd"), planeAndFace(50, 3000, 1500));
  const CmdResult j = measure(dir.file("box.pcd") + " --thickness --json");
  ASSERT_EQ(j.code, 0) << j.out << j.err;
  EXPECT_TRUE(j.err.empty()) << j.err;  // PCL's own chatter stays off without --verbose
  EXPECT_NEAR(jsonNumber(j.out, "distance_mm", "thickness"), 50.0, 0.1) << j.out;
  EXPECT_NEAR(jsonNumber(j.out, "d_mm", "reference_plane"), 550.0, 0.05);
  EXPECT_NEAR(jsonNumber(j.out, "rms_mm", "reference_plane"), 0.2, 0.04);  // the noise put in, in mm
  const CmdResult t = measure(dir.file("box.pcd") + " --thickness");
  ASSERT_EQ(t.code, 0);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(t.out, m, std::regex("thickness \\(face to reference plane\\): ([0-9.]+) mm"))) << t.out;
  EXPECT_NEAR(std::stod(m[1]), 50.0, 0.1);
}

TEST(MoireMeasure, GivenReferencePlaneInMillimetresOrFromARigFile) {
  // The face holds more points than the visible reference plane (the seed's environment 2).
  TempDir dir;
  savePCDAtomic(dir.file("env2.pcd"), planeAndFace(140, 800, 4000));
  const CmdResult dominant = measure(dir.file("env2.pcd") + " --thickness --json");
  EXPECT_NEAR(jsonNumber(dominant.out, "d_mm", "reference_plane"), 410.0, 0.1);  // the face is the largest plane
  const CmdResult given = measure(dir.file("env2.pcd") + " --thickness --json --reference-plane 0,0,-1,550");
  ASSERT_EQ(given.code, 0) << given.err;
  EXPECT_NEAR(jsonNumber(given.out, "distance_mm", "thickness"), 140.0, 0.1);
  // Not normalised on input: (0, 0, -2, 1100) is the same plane.
  const CmdResult scaled = measure(dir.file("env2.pcd") + " --thickness --json --reference-plane 0,0,-2,1100");
  EXPECT_NEAR(jsonNumber(scaled.out, "distance_mm", "thickness"), 140.0, 0.1);
  makeSeedRig().save(dir.file("rig.yml"));  // carries reference_plane 0 0 -1 550
  const CmdResult rig = measure(dir.file("env2.pcd") + " --thickness --json --rig " + dir.file("rig.yml"));
  ASSERT_EQ(rig.code, 0) << rig.err;
  EXPECT_NEAR(jsonNumber(rig.out, "distance_mm", "thickness"), 140.0, 0.1);
}

TEST(MoireMeasure, NothingToMeasureIsReportedWithExitCode3) {
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZ> nans(50, 40, pcl::PointXYZ(std::nanf(""), std::nanf(""), std::nanf("")));
  nans.is_dense = false;
  savePCDAtomic(dir.file("nan.pcd"), nans);
  pcl::PointCloud<pcl::PointXYZ> volume;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0, 0.3f);
  for (int i = 0; i < 2000; ++i) volume.push_back(pcl::PointXYZ(u(rng), u(rng), 0.3f + u(rng)));
  savePCDAtomic(dir.file("volume.pcd"), volume);
  for (const char* f : {"nan.pcd", "volume.pcd"}) {
    const CmdResult t = measure(dir.file(f));
    EXPECT_EQ(t.code, 3) << f << "\n" << t.out << t.err;
    EXPECT_NE(t.out.find("reference plane (dominant plane): not found (no plane"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("thickness: not found"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("cylinder: not found"), std::string::npos) << t.out;
    const CmdResult j = measure(dir.file(f) + " --json");
    EXPECT_EQ(j.code, 3);
    EXPECT_NE(j.out.find("\"found\": false"), std::string::npos);
    EXPECT_NE(j.out.find("\"distance_mm\": null"), std::string::npos) << j.out;
  }
}

TEST(MoireMeasure, NonsensicalReferencePlanesAreBadOptions) {
  // 0,0,-1,1e30 once exited 0 with a 1e30 mm thickness and a "found" cylinder; a plane behind
  // the cameras was measured against as well.
  TempDir dir;
  savePCDAtomic(dir.file("box.pcd"), planeAndFace(50, 1000, 500));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"0,0,-1,1e30", "lies 1e+30 mm from the camera, more than 1e+06 mm"},
      {"0,0,-1,-1e7", "lies 1e+07 mm from the camera"},
      {"0,0,1,550", "lies behind the cameras"},
      {"0,0,-2,-1100", "lies behind the cameras"},
      {"0,0,-1,0", "is not in front of the cameras"},
      {"1,0,0,550", "is not in front of the cameras"},
  };
  for (const auto& [plane, message] : cases) {
    const CmdResult r = measure(dir.file("box.pcd") + " --reference-plane " + plane + " --out " + dir.file("r.txt"));
    EXPECT_EQ(r.code, 2) << plane << "\n" << r.err;
    EXPECT_NE(r.err.find("--reference-plane " + plane + ": the plane " + message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.file("r.txt"))) << plane;
  }
  // The same plane given in front of the cameras, either sign, is measured.
  EXPECT_EQ(measure(dir.file("box.pcd") + " --thickness --reference-plane 0,0,1,-550").code, 0);
}

TEST(MoireMeasure, ErrorsAreClearAndLeaveNoFile) {
  TempDir dir;
  savePCDAtomic(dir.file("box.pcd"), planeAndFace(50, 1000, 500));
  std::ofstream(dir.file("empty.pcd")).close();  // zero bytes: crashed PCL's reader
  std::ofstream(dir.file("notes.pcd")) << "notes, not a cloud\n";
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"", 2, "a cloud is required"},
      {dir.file("missing.pcd"), 1, "cannot open cloud"},
      {dir.file("empty.pcd"), 1, "is empty (0 bytes)"},
      {dir.file("notes.pcd"), 1, "is not a PCD file"},
      {dir.file("box.pcd") + " --reference-plane 1,2", 2, "--reference-plane needs 4"},
      {dir.file("box.pcd") + " --reference-plane 0,0,0,550", 2, "must not be zero"},
      {dir.file("box.pcd") + " --reference-plane a,b,c,d", 2, "is not a number"},
      {dir.file("box.pcd") + " --reference-plane 0,0,-1,550 --rig " + dir.file("rig.yml"), 2, "not both"},
      {dir.file("box.pcd") + " --normals magic", 2, "--normals must be"},
      {dir.file("box.pcd") + " --plane-threshold 0", 2, "positive"},
      {dir.file("box.pcd") + " --no-such-option", 2, "unrecognised option"},
      {dir.file("box.pcd") + " --out " + dir.file("no/such/dir/report.txt"), 1, "cannot write"},
  };
  for (const Case& c : cases) {
    const CmdResult r = measure(c.args);
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("moire_measure: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  EXPECT_FALSE(fs::exists(dir.file("no/such/dir/report.txt")));
  // --out writes the report there, whole, and nothing to stdout.
  const CmdResult ok = measure(dir.file("box.pcd") + " --thickness --json --out " + dir.file("report.json"));
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(ok.out.empty());
  std::ifstream f(dir.file("report.json"));
  const std::string json((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NEAR(jsonNumber(json, "distance_mm", "thickness"), 50.0, 0.1);
  EXPECT_FALSE(fs::exists(dir.file("report.json.tmp")));
  const CmdResult help = measure("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--reference-plane"), std::string::npos);
}
