// moire_scan as a user runs it: the virtual rig, the same frame from files on disk, and bad
// input that must end in a clear message, a non-zero exit and no output file.
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <pcl/io/ply_io.h>

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {

using test::CmdResult;

CmdResult scan(const std::string& args) { return test::runApp("moire_scan " + args); }

// The simulated env2 frame saved to disk once: left.png, right.png, reference_*.png, rig.yml.
const std::string& savedFrame() {
  static TempDir dir;
  static bool done = false;
  if (!done) {
    const CmdResult r = scan("--simulate paper-env2 -q --save-images " + dir.path() + " --out " + dir.file("sim.pcd"));
    if (r.code != 0) throw std::runtime_error("simulation failed: " + r.output);
    done = true;
  }
  return dir.path();
}

std::string in(const std::string& name) { return (fs::path(savedFrame()) / name).string(); }

// RMS distance of a cloud's points to the true surfaces of paper-env2, mm.
double rmsToTruth(const pcl::PointCloud<pcl::PointXYZI>& cloud, size_t* n = nullptr) {
  const SimulatedSetup s = makePaperScene("paper-env2");
  double s2 = 0;
  size_t k = 0;
  for (const auto& p : cloud) {
    if (!std::isfinite(p.z)) continue;
    const double d = s.scene.distance(Eigen::Vector3d(p.x, p.y, p.z) * 1000.0);
    s2 += d * d;
    ++k;
  }
  if (n) *n = k;
  return k ? std::sqrt(s2 / k) : 1e9;
}

void expectFailure(const std::string& args, const std::string& out_file, const std::string& fragment) {
  const CmdResult r = scan(args + " --out " + out_file);
  EXPECT_NE(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(fragment), std::string::npos) << "message was: " << r.output;
  EXPECT_NE(r.output.find("moire_scan: "), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out_file)) << "a failed run left " << out_file;
  EXPECT_FALSE(fs::exists(out_file + ".tmp.pcd"));
}

}  // namespace

TEST(MoireScan, HelpAndUsageErrors) {
  const CmdResult h = scan("--help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.output.find("--simulate"), std::string::npos);
  EXPECT_NE(h.output.find("paper-env2"), std::string::npos);
  const CmdResult u = scan("--frobnicate");
  EXPECT_EQ(u.code, 2);
  EXPECT_NE(u.output.find("frobnicate"), std::string::npos);
  EXPECT_EQ(scan("--simulate paper-env2").code, 2);  // no --out
}

TEST(MoireScan, SimulateWritesAnOrganizedBinaryCloudAndReportsAccuracy) {
  TempDir d;
  const CmdResult r = scan("--simulate paper-env2 --out " + d.file("env2.pcd") + " --depth-png " + d.file("depth.png") +
                           " --preview " + d.file("preview.png"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("vs ground truth"), std::string::npos);
  const auto cloud = loadPCD<pcl::PointXYZI>(d.file("env2.pcd"));
  EXPECT_EQ(cloud->width, 640u);
  EXPECT_EQ(cloud->height, 480u);
  EXPECT_FALSE(cloud->is_dense);
  size_t n = 0;
  EXPECT_LT(rmsToTruth(*cloud, &n), 0.5);
  EXPECT_GT(n, 4000u);
  std::ifstream pcd(d.file("env2.pcd"));
  std::string line;
  bool binary = false;
  while (std::getline(pcd, line))
    if (line.rfind("DATA", 0) == 0) {
      binary = line == "DATA binary";
      break;
    }
  EXPECT_TRUE(binary);
  const cv::Mat png = cv::imread(d.file("depth.png"));
  EXPECT_EQ(png.cols, 640);
  EXPECT_EQ(png.type(), CV_8UC3);
  const cv::Mat preview = cv::imread(d.file("preview.png"));
  EXPECT_EQ(preview.cols, 3 * 640);
  EXPECT_EQ(preview.rows, 480);
}

TEST(MoireScan, SameFrameFromFilesAsAUserWould) {
  TempDir d;
  const CmdResult r = scan("--rig " + in("rig.yml") + " --left " + in("left.png") + " --right " + in("right.png") +
                     " --out " + d.file("files.pcd"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto from_files = loadPCD<pcl::PointXYZI>(d.file("files.pcd"));
  const auto from_sim = loadPCD<pcl::PointXYZI>(in("sim.pcd"));
  size_t n = 0;
  EXPECT_LT(rmsToTruth(*from_files, &n), 0.5);
  EXPECT_GT(n, 4000u);
  // The very same images through the very same code: the very same cloud.
  ASSERT_EQ(from_files->size(), from_sim->size());
  for (size_t i = 0; i < from_sim->size(); ++i) {
    if (std::isfinite((*from_sim)[i].z)) EXPECT_FLOAT_EQ((*from_files)[i].z, (*from_sim)[i].z);
    else EXPECT_FALSE(std::isfinite((*from_files)[i].z));
  }
}

TEST(MoireScan, PlyOutputIsRealPlyOfTheSameCloud) {
  // --out x.ply once wrote PCD bytes into x.ply; now it is PLY (pcl::io::savePLYFile), and any
  // extension other than .pcd or .ply is refused before any work (the cli.* cases).
  TempDir d;
  for (const bool ascii : {false, true}) {
    const std::string out = d.file(ascii ? "a.ply" : "b.ply");
    const CmdResult r = scan("--rig " + in("rig.yml") + " --left " + in("left.png") + " --right " + in("right.png") +
                             " -q --out " + out + (ascii ? " --ascii" : ""));
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream f(out, std::ios::binary);
    std::string magic(4, '\0'), format;
    f.read(&magic[0], 4);
    std::getline(f >> std::ws, format);
    EXPECT_EQ(magic, "ply\n");
    EXPECT_EQ(format, ascii ? "format ascii 1.0" : "format binary_little_endian 1.0");
    pcl::PointCloud<pcl::PointXYZI> ply;
    ASSERT_EQ(pcl::io::loadPLYFile(out, ply), 0);
    const auto pcd = loadPCD<pcl::PointXYZI>(in("sim.pcd"));
    ASSERT_EQ(ply.size(), pcd->size());
    EXPECT_EQ(ply.width, pcd->width);  // organized, as the PCD
    for (size_t i = 0; i < pcd->size(); ++i) {
      if (std::isfinite((*pcd)[i].z)) EXPECT_NEAR(ply[i].z, (*pcd)[i].z, ascii ? 1e-6 : 0.0) << i;
      else EXPECT_FALSE(std::isfinite(ply[i].z)) << i;
    }
  }
}

TEST(MoireScan, ColourAnd16BitImagesWork) {
  TempDir d;
  const cv::Mat l = cv::imread(in("left.png"), cv::IMREAD_UNCHANGED), r = cv::imread(in("right.png"), cv::IMREAD_UNCHANGED);
  cv::Mat lc, rc, l16, r16;
  cv::cvtColor(l, lc, cv::COLOR_GRAY2BGR);
  cv::cvtColor(r, rc, cv::COLOR_GRAY2BGR);
  l.convertTo(l16, CV_16U, 257);
  r.convertTo(r16, CV_16U, 257);
  cv::imwrite(d.file("lc.png"), lc);
  cv::imwrite(d.file("rc.png"), rc);
  cv::imwrite(d.file("l16.png"), l16);
  cv::imwrite(d.file("r16.png"), r16);
  const std::string rig = " --rig " + in("rig.yml");
  const CmdResult c = scan(rig + " --left " + d.file("lc.png") + " --right " + d.file("rc.png") + " --out " + d.file("c.pcd"));
  ASSERT_EQ(c.code, 0) << c.output;
  const CmdResult w = scan(rig + " --left " + d.file("l16.png") + " --right " + d.file("r16.png") + " --out " + d.file("w.pcd"));
  ASSERT_EQ(w.code, 0) << w.output;
  size_t nc = 0, nw = 0;
  EXPECT_LT(rmsToTruth(*loadPCD<pcl::PointXYZI>(d.file("c.pcd")), &nc), 0.5);
  EXPECT_LT(rmsToTruth(*loadPCD<pcl::PointXYZI>(d.file("w.pcd")), &nw), 0.5);
  EXPECT_GT(nc, 4000u);
  EXPECT_GT(nw, 4000u);
}

TEST(MoireScan, PlainMoireFromFilesNeedsAReference) {
  TempDir d;
  const std::string base = "--rig " + in("rig.yml") + " --left " + in("left.png") + " --right " + in("right.png") +
                           " --method moire";
  expectFailure(base, d.file("m.pcd"), "--reference");
  const CmdResult ok = scan(base + " --reference " + in("reference_left.png") + " --out " + d.file("m.pcd"));
  EXPECT_EQ(ok.code, 0) << ok.output;
}

TEST(MoireScan, BadInputGivesAClearErrorAndNoOutput) {
  TempDir d;
  const std::string out = d.file("out.pcd");
  const std::string rig = "--rig " + in("rig.yml");
  const std::string L = " --left " + in("left.png"), R = " --right " + in("right.png");

  expectFailure(rig + " --left " + d.file("missing.png") + R, out, "missing.png");
  expectFailure("--rig " + d.file("missing.yml") + L + R, out, "missing.yml");

  std::ofstream(d.file("empty.png")).close();
  expectFailure(rig + " --left " + d.file("empty.png") + R, out, "empty");

  std::ofstream(d.file("text.png")) << "this is not an image";
  expectFailure(rig + " --left " + d.file("text.png") + R, out, "cannot decode");

  const cv::Mat l = cv::imread(in("left.png"), cv::IMREAD_UNCHANGED);
  cv::imwrite(d.file("small.png"), l(cv::Rect(0, 0, 320, 240)).clone());
  expectFailure(rig + " --left " + d.file("small.png") + R, out, "320x240");
  expectFailure(rig + " --left " + d.file("small.png") + " --right " + d.file("small.png"), out, "rig file says 640x480");

  cv::Mat l16;
  l.convertTo(l16, CV_16U, 257);
  cv::imwrite(d.file("l16.png"), l16);
  expectFailure(rig + " --left " + d.file("l16.png") + R, out, "bit depth");

  expectFailure(rig + L + " --right " + in("right.png") + "," + in("right.png"), out, "same number");

  std::ofstream(d.file("bad_rig.yml")) << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n";
  expectFailure("--rig " + d.file("bad_rig.yml") + L + R, out, "'M1': missing");

  expectFailure(rig + L + R + " --depth sideways", out, "depth mode");
  expectFailure("--simulate paper-env9", out, "unknown scene");

  // Output into a directory that does not exist: error, nothing half-written anywhere.
  const CmdResult r = scan(rig + L + R + " --out " + d.file("no/such/dir/out.pcd"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("cannot write"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d.file("no")));
}

TEST(MoireScan, AFailedLaterWriteRemovesTheEarlierOutputsOfTheRun) {
  // --save-images, the cloud and the depth image are written in this order; the depth image
  // cannot be (no such folder), so the run fails and must take the others with it.
  TempDir d;
  const CmdResult r = scan("--simulate paper-plane -q --save-images " + d.file("frame") + " --out " + d.file("c.pcd") +
                           " --depth-png " + d.file("no/such/dir/depth.png"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("cannot write"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("depth.png"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d.file("c.pcd")));
  EXPECT_FALSE(fs::exists(d.file("c.pcd.tmp.pcd")));
  ASSERT_TRUE(fs::is_directory(d.file("frame")));
  EXPECT_TRUE(fs::is_empty(d.file("frame"))) << "left " << fs::directory_iterator(d.file("frame"))->path();
  // The same run with a writable depth image keeps everything.
  const CmdResult ok = scan("--simulate paper-plane -q --save-images " + d.file("frame") + " --out " + d.file("c.pcd") +
                            " --depth-png " + d.file("depth.png"));
  ASSERT_EQ(ok.code, 0) << ok.output;
  for (const char* f : {"c.pcd", "depth.png", "frame/left.png", "frame/right.png", "frame/reference_left.png",
                        "frame/reference_right.png", "frame/rig.yml"})
    EXPECT_TRUE(fs::exists(d.file(f))) << f;
}

TEST(MoireScan, UnorganizedWithDepthImageFailsBeforeAnyWork) {
  TempDir d;
  const CmdResult r = scan("--simulate paper-plane -q --unorganized --save-images " + d.file("frame") + " --out " +
                           d.file("c.pcd") + " --depth-png " + d.file("depth.png"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("need an organized cloud"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d.file("frame")));
  EXPECT_FALSE(fs::exists(d.file("c.pcd")));
}

// Phase shifting as a user would run it (CONVENTIONS.md): --save-images writes the N steps of each
// camera, and --left / --right take them back as comma-separated lists: the same dense cloud.
// A frame with the wrong number of steps is refused with a clear message and no output.
TEST(MoireScan, PhaseShiftFramesFromFilesAsAUserWould) {
  TempDir d;
  const std::string range = " --min-depth 350 --max-depth 900";
  CmdResult r = scan("--simulate paper-env2 --pattern sinusoid --steps 4 --fringe-width 20 -q" + range +
                     " --save-images " + d.file("f") + " --out " + d.file("sim.pcd"));
  ASSERT_EQ(r.code, 0) << r.output;
  std::string left, right;
  for (int k = 0; k < 4; ++k) {
    left += (k ? "," : "") + d.file("f/left_" + std::to_string(k) + ".png");
    right += (k ? "," : "") + d.file("f/right_" + std::to_string(k) + ".png");
  }
  r = scan("--rig " + d.file("f/rig.yml") + " --left " + left + " --right " + right + range + " --out " +
           d.file("files.pcd"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("phase-shift stereo, 4 steps"), std::string::npos) << r.output;
  const auto from_files = loadPCD<pcl::PointXYZI>(d.file("files.pcd"));
  const auto from_sim = loadPCD<pcl::PointXYZI>(d.file("sim.pcd"));
  ASSERT_EQ(from_files->size(), from_sim->size());
  size_t valid = 0;
  for (size_t i = 0; i < from_sim->size(); ++i) {
    if (!std::isfinite((*from_sim)[i].z)) continue;
    ++valid;
    EXPECT_FLOAT_EQ((*from_files)[i].z, (*from_sim)[i].z);
  }
  EXPECT_GT(valid, 200000u);  // a point per lit pixel, not per stripe edge
  EXPECT_LT(rmsToTruth(*from_files), 0.3);
  expectFailure("--rig " + d.file("f/rig.yml") + " --left " + d.file("f/left_0.png") + " --right " +
                    d.file("f/right_0.png"),
                d.file("one.pcd"), "needs 4 images per camera");
}
