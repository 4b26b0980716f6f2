// Real stripe images the virtual rig did not make: ../shared/data/real/zzk-graycode-plane, a
// rectified 1280x720 pair of a projector throwing a 12-bit Gray code on a flat wall (~383 mm).
// Read its PROVENANCE.md. And ../shared/data/real/vase-spacetime: 32 frames of random-width
// stripes on a vase (a cropped rectified pair). Skipped when a folder is absent; nothing of either
// is in the repository.
#include "moire_pcl/evaluation/disparity_comparison.h"
#include "moire_pcl/io/dataset_layout.h"
#include "moire_pcl/measurement/plane_measurement.h"
#include "moire_pcl/reconstruction/gray_code_stereo.h"
#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"
#include "moire_pcl/reconstruction/temporal_correlation_stereo.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {

const std::string kRoot = std::string(MOIRE_SHARED_DATA_DIR) + "/zzk-graycode-plane";
const std::string kLayout = std::string(MOIRE_SOURCE_DIR) + "/data/layouts/zzk-graycode-plane.yml";

bool haveData() { return fs::exists(kRoot + "/frames/13-left.png") && fs::exists(kRoot + "/reference/disparity.npy"); }

// The author's disparity (numpy float32, 720 x 1280, C order; 0 = invalid).
cv::Mat loadReference() {
  std::ifstream f(kRoot + "/reference/disparity.npy", std::ios::binary);
  char magic[6];
  f.read(magic, 6);
  unsigned char ver[2];
  f.read(reinterpret_cast<char*>(ver), 2);
  std::uint16_t hlen = 0;
  f.read(reinterpret_cast<char*>(&hlen), 2);
  std::string header(hlen, ' ');
  f.read(&header[0], hlen);
  if (header.find("'<f4'") == std::string::npos || header.find("(720, 1280)") == std::string::npos) return cv::Mat();
  cv::Mat m(720, 1280, CV_32F);
  f.read(reinterpret_cast<char*>(m.data), 720 * 1280 * 4);
  return f ? m : cv::Mat();
}

struct Fixture {
  DatasetLayout layout = DatasetLayout::load(kLayout);
  cv::Mat gray_disparity;
  pcl::PointCloud<pcl::PointXYZ>::Ptr gray_cloud;
  PlaneResult gray_plane;
  Fixture() {
    const GrayCodeStereo gray(layout.rig());
    gray_disparity = gray.disparity(layout.grayCode(kRoot, true), layout.grayCode(kRoot, false));
    gray_cloud = gray.cloud(gray_disparity);
    gray_plane = fitPlane(gray_cloud);
  }
  static PlaneResult fitPlane(const pcl::PointCloud<pcl::PointXYZ>::Ptr& c) {
    PlaneMeasurement<pcl::PointXYZ>::Params p;
    p.distance_threshold_m = 3e-3;
    PlaneMeasurement<pcl::PointXYZ> m(p);
    m.setInputCloud(c);
    return m.compute();
  }
};

const Fixture& fixture() {
  static Fixture f;
  return f;
}

double angleDeg(const Eigen::Vector4f& a, const Eigen::Vector4f& b) {
  const Eigen::Vector3d u = a.head<3>().cast<double>().normalized(), v = b.head<3>().cast<double>().normalized();
  return std::atan2(u.cross(v).norm(), std::abs(u.dot(v))) * 180.0 / M_PI;
}

}  // namespace

TEST(RealData, GrayCodeDecoderAgreesWithTheAuthorsReference) {
  if (!haveData()) GTEST_SKIP() << kRoot << " is absent";
  const cv::Mat ref = loadReference();
  ASSERT_FALSE(ref.empty());
  const Fixture& f = fixture();
  // Decoded the way the reference was made (code centroids, 5x5 median): the same numbers.
  GrayCodeStereo::Params cp;
  cp.method = GrayCodeStereo::Params::Method::CodeCentroid;
  const cv::Mat centroid = GrayCodeStereo(f.layout.rig(), cp).disparity(f.layout.grayCode(kRoot, true),
                                                                          f.layout.grayCode(kRoot, false));
  auto compare = [&](const cv::Mat& d, double& median_abs, double& median_signed, size_t& both) {
    std::vector<float> a, s;
    size_t ref_valid = 0;
    for (int v = 0; v < ref.rows; ++v)
      for (int u = 0; u < ref.cols; ++u) {
        const float r = ref.at<float>(v, u), x = d.at<float>(v, u);
        ref_valid += r > 0;
        if (r > 0 && std::isfinite(x)) {
          a.push_back(std::abs(x - r));
          s.push_back(x - r);
        }
      }
    both = a.size();
    std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
    std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
    median_abs = a[a.size() / 2];
    median_signed = s[s.size() / 2];
    return ref_valid;
  };
  double mabs, msig;
  size_t both;
  const size_t ref_valid = compare(centroid, mabs, msig, both);
  EXPECT_LE(mabs, 0.1) << "median |difference| to the author's map";
  EXPECT_GE(both, ref_valid * 85 / 100);
  // The default, sub-pixel boundary decode: the same surface (no bias), three times less noise.
  compare(f.gray_disparity, mabs, msig, both);
  std::printf("boundary decode vs reference: median |diff| %.3f px, median diff %+.4f px, %zu pixels\n", mabs, msig, both);
  EXPECT_LE(std::abs(msig), 0.03);
  EXPECT_GE(both, ref_valid * 90 / 100);
  ASSERT_TRUE(f.gray_plane.success);
  // PROVENANCE.md: the wall is ~383 mm away, normal (-0.197, 0.126, 0.972).
  EXPECT_LT(angleDeg(f.gray_plane.coefficients, Eigen::Vector4f(-0.197f, 0.126f, 0.972f, 0)), 1.0);
  EXPECT_NEAR(std::abs(f.gray_plane.coefficients[3]), 0.383, 0.01);
}

namespace {
// Of the edges the Gray code shows in both views (a left edge whose Gray-code partner is a right
// edge of its type within 1 px), the share a single shot matched.
double visibleEdgeCoverage(const StereoReconstructor::Workspace& ws, const cv::Mat& gray) {
  const StripeEdges& le = ws.leftEdges();
  const StripeEdges& re = ws.rightEdges();
  std::vector<std::vector<float>> matched(re.rows());
  for (const EdgeMatch& m : ws.matches()) matched[m.row].push_back(m.x_right);
  size_t visible = 0, found = 0;
  for (int v = 0; v < le.rows(); ++v)
    for (int i = 0; i < le.count(v); ++i) {
      const StripeEdge& el = le.row(v)[i];
      const int x = static_cast<int>(std::lround(el.x));
      if (x < 0 || x >= gray.cols || !std::isfinite(gray.at<float>(v, x))) continue;
      for (int j = 0; j < re.count(v); ++j) {
        const StripeEdge& er = re.row(v)[j];
        if (er.type != el.type || std::abs(el.x - gray.at<float>(v, x) - er.x) >= 1.0f) continue;
        ++visible;
        found += std::any_of(matched[v].begin(), matched[v].end(), [&](float q) { return std::abs(q - er.x) < 0.01f; });
        break;
      }
    }
  return visible ? double(found) / visible : 0.0;
}
}  // namespace

// Issue 10's real-data target: Gray bits 5, 6 and 7 as single shots, cameras only, at a working
// range a user would give (250-800 mm: a 40-128 px window, four periods of bit 5, two of bit 6),
// each >= 90 % of the visible edges with <= 0.1 % wrong. Measured: bit5 95.8 %, bit5-inverse
// 94.4 %, bit6 98.9 %, bit6-inverse 99.8 %, bit7 and bit7-inverse 99.7 %, no stripe error; before
// the neighbourhood check bit 6 gave 3575 points (bit 5 was not tried).
TEST(RealData, SingleShotBits5To7CamerasOnly) {
  if (!haveData()) GTEST_SKIP() << kRoot << " is absent";
  const Fixture& f = fixture();
  ASSERT_TRUE(f.gray_plane.success);
  StripeStereoReconstructor::Params p;
  p.min_depth_mm = 250;  // a working range wider than one stripe period of disparity
  p.max_depth_mm = 800;
  const StripeStereoReconstructor rec(f.layout.rig(), p);
  ASSERT_GT(rec.maxDisparity() - rec.minDisparity(), 43.0) << "the window must be ambiguous for bit 6";
  for (const char* shot : {"bit5", "bit5-inverse", "bit6", "bit6-inverse", "bit7", "bit7-inverse"}) {
    SCOPED_TRACE(shot);
    StripeStereoReconstructor::Workspace ws;
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    rec.reconstruct(f.layout.shot(kRoot, shot), *cloud, ws);
    const DisparityAgreement a = compareWithDisparity(ws.matches(), f.gray_disparity);
    const PlaneResult plane = Fixture::fitPlane(cloud);
    const double coverage = visibleEdgeCoverage(ws, f.gray_disparity);
    std::printf("%-13s %5zu points, %.1f %% of the visible edges, %.2f %% within 1 px of the Gray code, %zu stripe "
                "errors, plane RMS %.3f mm, normal %.3f deg off\n",
                shot, ws.stats().matched, 100 * coverage, 100 * a.withinRatio(), a.order_errors, 1e3 * plane.rms_m,
                angleDeg(plane.coefficients, f.gray_plane.coefficients));
    EXPECT_GE(coverage, 0.90);
    EXPECT_GT(a.compared, ws.stats().matched * 8 / 10);
    EXPECT_GE(a.withinRatio(), 0.99);
    EXPECT_LE(a.order_errors, a.compared / 1000);
    ASSERT_TRUE(plane.success);
    EXPECT_LE(plane.rms_m, 1.5e-3);
    EXPECT_LT(angleDeg(plane.coefficients, f.gray_plane.coefficients), 1.0);
  }
}

// Six stripe periods of window (120 mm - 5 m): every edge has five or six same-type candidates.
// Where the lit field ends, the neighbourhood check (the row's next edges at the same distances
// in the other image) keeps the true partner alone; the row propagation and the region test carry
// that over the wall. Measured: 11 848 of 12 004 right edges, all within 1 px. Without the check
// almost every edge stays ambiguous (11 992 when it landed), and nothing is guessed either way.
TEST(RealData, WideWindowIsResolvedFromWhereThePatternEndsAndNeverGuessed) {
  if (!haveData()) GTEST_SKIP() << kRoot << " is absent";
  const Fixture& f = fixture();
  const StereoFrame frame = f.layout.shot(kRoot, "bit6");
  for (int edges : {3, 0}) {
    SCOPED_TRACE(edges);
    StripeStereoReconstructor::Params p;
    p.min_depth_mm = 120;  // disparity 6 .. 267 px
    p.max_depth_mm = 5000;
    p.neighbourhood_edges = edges;
    const StripeStereoReconstructor rec(f.layout.rig(), p);
    StripeStereoReconstructor::Workspace ws;
    rec.match(frame.left[0], frame.right[0], ws);
    const DisparityAgreement a = compareWithDisparity(ws.matches(), f.gray_disparity);
    std::printf("window %.0f..%.0f px, neighbourhood %d: %zu points, %zu ambiguous of %zu right edges, %zu stripe "
                "errors\n",
                rec.minDisparity(), rec.maxDisparity(), edges, ws.stats().matched, ws.stats().ambiguous,
                ws.stats().right_edges, a.order_errors);
    EXPECT_EQ(a.order_errors, 0u);
    if (ws.stats().matched > 0) EXPECT_GE(a.withinRatio(), 0.99);
    if (edges > 0) EXPECT_GT(ws.stats().matched, ws.stats().right_edges * 9 / 10);
    else EXPECT_GT(ws.stats().ambiguous, ws.stats().right_edges / 2);
  }
}

TEST(RealData, NormalisedShotWorksToo) {
  if (!haveData()) GTEST_SKIP() << kRoot << " is absent";
  const Fixture& f = fixture();
  StripeStereoReconstructor::Params p;
  p.min_depth_mm = 250;
  p.max_depth_mm = 800;
  const StripeStereoReconstructor rec(f.layout.rig(), p);
  StripeStereoReconstructor::Workspace ws;
  const StereoFrame frame = f.layout.shot(kRoot, "bit6", /*normalize=*/true);
  rec.match(frame.left[0], frame.right[0], ws);
  const DisparityAgreement a = compareWithDisparity(ws.matches(), f.gray_disparity);
  EXPECT_GT(ws.stats().matched, 3000u);
  EXPECT_GE(a.withinRatio(), 0.95);
  EXPECT_EQ(a.order_errors, 0u);
}

TEST(RealData, MoireDatasetAFailedLaterWriteRemovesTheCloud) {
  if (!haveData()) GTEST_SKIP() << kRoot << " is absent";
  // The cloud is written first, then the depth image, which cannot be: nothing may remain.
  TempDir d;
  const std::string base = std::string(MOIRE_BIN_DIR) + "/moire_dataset --layout " + kLayout + " --root " + kRoot +
                           " --shot bit6 --out " + d.file("bit6.pcd");
  auto run = [](const std::string& cmd, std::string& out) {
    const test::CmdResult r = test::runCommand(cmd + " 2>&1");
    out += r.output;
    return r.code;
  };
  std::string out;
  EXPECT_EQ(run(base + " --depth-png " + d.file("no/such/dir/depth.png"), out), 1) << out;
  EXPECT_NE(out.find("cannot write"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d.file("bit6.pcd")));
  EXPECT_TRUE(fs::is_empty(d.path()));
  out.clear();
  ASSERT_EQ(run(base + " --depth-png " + d.file("depth.png"), out), 0) << out;
  EXPECT_TRUE(fs::exists(d.file("bit6.pcd")));
  EXPECT_TRUE(fs::exists(d.file("depth.png")));
}

// The vase: one frame of random-width stripes, cameras only, working range 600-1000 mm (a
// 340 px disparity window), against the space-time stereo of all 32 frames.
namespace {
const std::string kVase = std::string(MOIRE_SHARED_DATA_DIR) + "/vase-spacetime";
}  // namespace

TEST(RealData, VaseSingleFrameAgainstSpaceTimeStereo) {
  if (!fs::exists(kVase + "/L_00.png") || !fs::exists(kVase + "/R_31.png")) GTEST_SKIP() << kVase << " is absent";
  const DatasetLayout layout = DatasetLayout::load(std::string(MOIRE_SOURCE_DIR) + "/data/layouts/vase-spacetime.yml");
  TemporalCorrelationStereo::Params tp;
  tp.min_depth_mm = 600;
  tp.max_depth_mm = 1000;
  const cv::Mat reference =
      TemporalCorrelationStereo(layout.rig(), tp).disparity(layout.sequence(kVase, true), layout.sequence(kVase, false));
  const int valid = cv::countNonZero(reference == reference);
  ASSERT_GT(valid, 30000);  // measured 41 630 pixels of the vase
  StripeStereoReconstructor::Params p;
  p.min_depth_mm = 600;
  p.max_depth_mm = 1000;
  const StripeStereoReconstructor rec(layout.rig(), p);
  for (const char* frame : {"0", "12", "24"}) {
    SCOPED_TRACE(frame);
    StripeStereoReconstructor::Workspace ws;
    const StereoFrame shot = layout.shot(kVase, frame);
    rec.match(shot.left[0], shot.right[0], ws);
    const DisparityAgreement a = compareWithDisparity(ws.matches(), reference, 3.0);
    // Coverage: left edges with a reference, matched within 1 px of it.
    size_t with_ref = 0, found = 0;
    std::vector<std::vector<float>> good(reference.rows);
    for (const EdgeMatch& m : ws.matches()) {
      const int x = static_cast<int>(std::lround(m.x_left));
      if (x < 0 || x >= reference.cols) continue;
      const float d = reference.at<float>(m.row, x);
      if (std::isfinite(d) && std::abs(m.x_left - m.x_right - d) <= 1.0f) good[m.row].push_back(m.x_left);
    }
    const StripeEdges& le = ws.leftEdges();
    for (int v = 0; v < le.rows(); ++v)
      for (int i = 0; i < le.count(v); ++i) {
        const int x = static_cast<int>(std::lround(le.row(v)[i].x));
        if (x < 0 || x >= reference.cols || !std::isfinite(reference.at<float>(v, x))) continue;
        ++with_ref;
        found += std::any_of(good[v].begin(), good[v].end(), [&](float q) { return std::abs(q - le.row(v)[i].x) < 0.5f; });
      }
    std::printf("vase frame %-2s: %zu points, %zu compared, %.2f %% within 1 px, %zu > 3 px off; %zu of %zu left edges "
                "with a reference (%.1f %%)\n",
                frame, ws.matches().size(), a.compared, 100 * a.withinRatio(), a.order_errors, found, with_ref,
                100.0 * found / std::max<size_t>(1, with_ref));
    EXPECT_GT(found, with_ref / 12);
    EXPECT_GE(a.withinRatio(), 0.92);
    EXPECT_LE(a.order_errors, a.compared / 20);
  }
}
