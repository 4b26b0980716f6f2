// The grabber as users meet it: a program that registers a lambda (public headers only), the
// OctoMap mapping example, and moire_grab recording and replaying a dataset.
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/io/dataset.h"
#include "test_util.h"

#include <gtest/gtest.h>

#ifdef MOIRE_HAVE_OCTOMAP
#include <octomap/octomap.h>
#endif

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {
using test::CmdResult;
CmdResult run(const std::string& cmd) { return test::runApp(cmd); }
}  // namespace

TEST(GrabberLambdaExample, ReceivesCloudsThroughAPlainLambda) {
#ifndef MOIRE_HAVE_EXAMPLES
  GTEST_SKIP() << "examples not built (MOIRE_PCL_BUILD_EXAMPLES=OFF)";
#endif
  const CmdResult r = run("grabber_lambda");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("received 3 clouds"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame moire_left"), std::string::npos);
}

#ifdef MOIRE_HAVE_OCTOMAP
TEST(MappingExample, OccupiedWhereObjectsAreFreeWhereNot) {
  TempDir d;
  const CmdResult r = run("moire_mapping --frames 6 --out " + d.file("map.bt"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("occupied voxels"), std::string::npos);
  octomap::OcTree tree(d.file("map.bt"));
  auto occupied = [&](double x, double y, double z) {
    const octomap::OcTreeNode* n = tree.search(x, y, z);
    return n && tree.isNodeOccupied(n);
  };
  // Points lie along stripe edges (~35 mm apart on a frame, shifted from frame to frame as the
  // projector moves with the rig), so a surface shows as occupied voxels within a few voxels of
  // any point of it; z: the voxel just before or after the surface.
  const double res = tree.getResolution();
  auto surface = [&](double x, double y, double z) {
    for (int i = -3; i <= 3; ++i)
      for (int j = -3; j <= 3; ++j)
        if (occupied(x + i * res, y + j * res, z - 0.001) || occupied(x + i * res, y + j * res, z + 0.001)) return true;
    return false;
  };
  auto clear = [&](double x, double y, double z) {  // no occupied voxel in the 3x3x3 block
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        for (int k = -1; k <= 1; ++k)
          if (occupied(x + i * res, y + j * res, z + k * res)) return false;
    return true;
  };
  auto known_free = [&](double x, double y, double z) {
    const octomap::OcTreeNode* n = tree.search(x, y, z);
    return n && !tree.isNodeOccupied(n);
  };
  // Surfaces of the demo world (metres): front faces of both boxes, the wall, the pole.
  EXPECT_TRUE(surface(-0.22, 0.0, 0.55)) << "box_a front face";
  EXPECT_TRUE(surface(0.25, 0.0, 0.50)) << "box_b front face";
  EXPECT_TRUE(surface(0.40, -0.10, 0.70)) << "wall, right";
  EXPECT_TRUE(surface(-0.40, -0.10, 0.70)) << "wall, left";
  EXPECT_TRUE(surface(0.02, -0.10, 0.48)) << "pole, nearest side";
  // Free space the rays crossed (near the rig, where rays are dense): nothing there.
  for (auto p : {std::array<double, 3>{-0.22, 0.0, 0.40}, {0.25, 0.0, 0.35}, {0.0, -0.1, 0.30}, {-0.3, -0.1, 0.35}}) {
    EXPECT_TRUE(clear(p[0], p[1], p[2])) << p[0] << " " << p[1] << " " << p[2];
    EXPECT_TRUE(known_free(p[0], p[1], p[2])) << p[0] << " " << p[1] << " " << p[2];
  }
  // Inside a box and behind the wall: never seen, so never occupied.
  EXPECT_TRUE(clear(-0.22, 0.0, 0.60));
  EXPECT_TRUE(clear(0.0, 0.0, 0.80));
}
#endif

namespace {

// cloud_000000.pcd ... of two moire_grab output folders: the same points and stamps, each cloud
// with more than `min_finite` points.
void expectSameClouds(const std::string& a, const std::string& b, int frames, std::size_t min_finite) {
  for (int k = 0; k < frames; ++k) {
    const std::string name = "cloud_00000" + std::to_string(k) + ".pcd";
    const auto x = loadPCD<pcl::PointXYZI>((fs::path(a) / name).string());
    const auto y = loadPCD<pcl::PointXYZI>((fs::path(b) / name).string());
    ASSERT_EQ(x->size(), y->size()) << name;
    std::size_t finite = 0;
    for (std::size_t i = 0; i < x->size(); ++i)
      if (std::isfinite((*x)[i].z)) {
        ++finite;
        EXPECT_EQ((*x)[i].z, (*y)[i].z);
      }
    EXPECT_GT(finite, min_finite) << name;
    EXPECT_EQ(x->header.stamp, y->header.stamp) << name;
  }
}

}  // namespace

TEST(MoireGrab, RecordsADatasetAndReplaysItToTheSameClouds) {
  TempDir d;
  const CmdResult a = run("moire_grab --simulate paper-env1 --frames 3 --record " + d.file("ds") + " --out-dir " +
                          d.file("live"));
  ASSERT_EQ(a.code, 0) << a.output;
  EXPECT_NE(a.output.find("3 frames in"), std::string::npos) << a.output;
  EXPECT_NE(a.output.find("fps measured"), std::string::npos);
  EXPECT_EQ(ImageSequenceSource(d.file("ds")).size(), 3u);
  const CmdResult b = run("moire_grab --dataset " + d.file("ds") + " --out-dir " + d.file("replay"));
  ASSERT_EQ(b.code, 0) << b.output;
  expectSameClouds(d.file("live"), d.file("replay"), 3, 4000);
}

// Phase-shift frames through the grabber: the virtual rig's N images a frame are recorded as a
// dataset (N files per camera and frame) and replayed to the same dense clouds.
TEST(MoireGrab, PhaseShiftFramesAreRecordedAndReplayed) {
  TempDir d;
  const std::string range = " --min-depth 350 --max-depth 900";
  const CmdResult a = run("moire_grab --simulate paper-env2 --pattern sinusoid --steps 3 --fringe-width 20 --frames 2" +
                          range + " --record " + d.file("ds") + " --out-dir " + d.file("live"));
  ASSERT_EQ(a.code, 0) << a.output;
  EXPECT_TRUE(fs::exists(d.file("ds/frame_000001_right_2.png")));
  const CmdResult b = run("moire_grab --dataset " + d.file("ds") + range + " --out-dir " + d.file("replay"));
  ASSERT_EQ(b.code, 0) << b.output;
  expectSameClouds(d.file("live"), d.file("replay"), 2, 200000);  // dense: a point per lit pixel
}

TEST(MoireGrab, BadSourcesGiveClearErrors) {
  TempDir d;
  CmdResult r = run("moire_grab --out-dir " + d.file("o"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("exactly one source"), std::string::npos) << r.output;
  r = run("moire_grab --dataset " + d.file("none") + " --out-dir " + d.file("o"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("not a dataset folder"), std::string::npos) << r.output;
  r = run("moire_grab --video " + d.file("l.avi") + "," + d.file("r.avi") + " --rig " + d.file("rig.yml") + " --out-dir " + d.file("o"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("moire_grab: "), std::string::npos) << r.output;
  r = run("moire_grab --simulate paper-env1 --frames 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("nothing to write"), std::string::npos) << r.output;
}

TEST(MoireGrab, NegativeOrNonsensicalNumbersFailCleanly) {
  // `timeout`: "--frames -1" once wrapped around to SIZE_MAX frames, an endless run; a regression
  // shows as exit code 124 here instead of a test that hangs until ctest's limit.
  TempDir d;
  const std::string out = d.file("o");
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"--frames -1", "--frames must be >= 0, got -1"},
      {"--frames -5", "--frames must be >= 0, got -5"},
      {"--frames 2.5", "is invalid"},
      {"--frames many", "is invalid"},
      {"--fps -1", "--fps must be >= 0, got -1"},
      {"--fps nan", "--fps must be >= 0, got nan"},
      {"--noise -2", "--noise must be >= 0, got -2"},
  };
  for (const Case& c : cases) {
    FILE* p = popen(("timeout 60 " + std::string(MOIRE_BIN_DIR) + "/moire_grab --simulate paper-env1 " + c.args +
                     " --out-dir " + out + " 2>&1")
                        .c_str(),
                    "r");
    ASSERT_NE(p, nullptr);
    std::string output;
    char buf[4096];
    while (size_t n = fread(buf, 1, sizeof buf, p)) output.append(buf, n);
    const int status = pclose(p);
    ASSERT_TRUE(WIFEXITED(status)) << c.args;
    EXPECT_EQ(WEXITSTATUS(status), 2) << c.args << "\n" << output;
    EXPECT_EQ(output.rfind("moire_grab: ", 0), 0u) << output;
    EXPECT_NE(output.find(c.message), std::string::npos) << c.args << ": " << output;
    EXPECT_FALSE(fs::exists(out)) << c.args << ": nothing is written for a bad option";
  }
}
