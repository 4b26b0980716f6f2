// Real stripe images the virtual rig did not make: ../shared/data/real/zzk-graycode-plane, a
// rectified 1280x720 pair of a projector throwing a 12-bit Gray code on a flat wall (~383 mm).
// Read its PROVENANCE.md. And ../shared/data/real/vase-spacetime: 32 frames of random-width
// stripes on a vase (a cropped rectified pair); ../shared/data/real/feiran-bag-graycode-crop: an
// uncalibrated, unrectified pair with a full Gray code of columns and rows. Skipped when a folder
// is absent; nothing of any is in the repository.
#include "moire_pcl/evaluation/disparity_comparison.h"
#include "moire_pcl/geometry/code_rectification.h"
#include "moire_pcl/io/dataset_layout.h"
#include "moire_pcl/io/image_io.h"
#include "moire_pcl/common/exceptions.h"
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
#include <iterator>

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
    const double coverage = visibleEdgeCoverage(ws.leftEdges(), ws.rightEdges(), ws.matches(), f.gray_disparity).ratio();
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
// almost every edge stays ambiguous (11 992 when it landed; lone candidates, StripeStereoParams::
// appearance_lone_ncc, then add 8 points), and nothing is guessed either way.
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
    // The coverage counts every left edge with a reference; the other real-data tests
    // count the edges whose reference partner is a right edge of the type (both cameras see it).
    const VisibleEdgeCoverage visible = visibleEdgeCoverage(le, ws.rightEdges(), ws.matches(), reference);
    std::printf("vase frame %-2s: %zu points, %zu compared, %.2f %% within 1 px, %zu > 3 px off; %zu of %zu left edges "
                "with a reference (%.1f %%); %.1f %% of %zu edges both cameras see\n",
                frame, ws.matches().size(), a.compared, 100 * a.withinRatio(), a.order_errors, found, with_ref,
                100.0 * found / std::max<size_t>(1, with_ref), 100 * visible.ratio(), visible.visible);
    EXPECT_LE(visible.visible, with_ref);  // edges both cameras see have a reference
    EXPECT_GT(found, with_ref / 12);
    EXPECT_GE(a.withinRatio(), 0.92);
    EXPECT_LE(a.order_errors, a.compared / 20);
  }
}

// feiran-bag-graycode-crop: no calibration at all. The layout rectifies the pair from its own
// Gray-code matches (geometry/code_rectification.h); a single column bit is then matched
// cameras-only against the Gray-code disparity decoded in the same rectified frame.
namespace {
const std::string kFeiran = std::string(MOIRE_SHARED_DATA_DIR) + "/feiran-bag-graycode-crop";
const std::string kFeiranLayout = std::string(MOIRE_SOURCE_DIR) + "/data/layouts/feiran-bag-graycode-crop.yml";
bool haveFeiran() { return fs::exists(kFeiran + "/left/45.png") && fs::exists(kFeiran + "/right/45.png"); }

// Both views' column and row codes, decoded again on the rectified images.
void rectifiedCodes(const DatasetLayout& layout, bool left, cv::Mat& columns, cv::Mat& rows) {
  const GrayCodeSequence cols = layout.grayCode(kFeiran, left), rs = layout.grayCodeRows(kFeiran, left);
  const GrayCodeDecoder dec;
  columns = dec.decode(cols.normal, cols.inverse, cols.white, cols.black);
  rows = dec.decode(rs.normal, rs.inverse, rs.white, rs.black);
}
}  // namespace

// The rectification, checked independently of its own figures: the codes decoded again on the
// warped images match along rows. Measured: 39 978 matches, 37 754 inliers, rows 0.31 px RMS
// apart; decoded again, 43 271 matches with median |y_L - y_R| 0.09 px (90th percentile 0.50).
TEST(RealData, FeiranRectifiedFromItsOwnGrayCodeMatches) {
  if (!haveFeiran()) GTEST_SKIP() << kFeiran << " is absent";
  const DatasetLayout layout = DatasetLayout::load(kFeiranLayout);
  ASSERT_TRUE(layout.rectifiesFromCodes());
  const UncalibratedRectification& r = layout.rectification(kFeiran);
  std::printf("%zu code matches, %zu inliers, rows %.3f px RMS apart, disparity %.1f .. %.1f px\n", r.matches(),
              r.inliers(), r.verticalRmsPx(), r.minDisparityPx(), r.maxDisparityPx());
  EXPECT_GT(r.matches(), 30000u);
  EXPECT_GT(r.inliers(), r.matches() * 9 / 10);
  EXPECT_LT(r.verticalRmsPx(), 0.6);
  EXPECT_NEAR(r.minDisparityPx(), 16.0, 1e-6);
  EXPECT_GT(r.maxDisparityPx(), r.minDisparityPx() + 4);  // a box and a bag: disparity varies
  EXPECT_EQ(&layout.rectification(kFeiran), &r);          // computed once per root
  cv::Mat cl, rl, cr, rr;
  rectifiedCodes(layout, true, cl, rl);
  rectifiedCodes(layout, false, cr, rr);
  const CodeCorrespondences m = matchCodeCentroids(cl, rl, cr, rr);
  ASSERT_GT(m.size(), 20000u);
  std::vector<double> dy(m.size()), dx(m.size());
  for (size_t i = 0; i < m.size(); ++i) {
    dy[i] = std::abs(m.left[i].y - m.right[i].y);
    dx[i] = m.left[i].x - m.right[i].x;
  }
  std::nth_element(dy.begin(), dy.begin() + dy.size() / 2, dy.end());
  const double median_dy = dy[dy.size() / 2];
  std::nth_element(dy.begin(), dy.begin() + dy.size() * 9 / 10, dy.end());
  std::nth_element(dx.begin(), dx.begin() + dx.size() / 100, dx.end());
  std::printf("re-decoded: %zu matches, median |dy| %.3f px, 90th percentile %.3f px, 1st percentile disparity %.2f px\n",
              m.size(), median_dy, dy[dy.size() * 9 / 10], dx[dx.size() / 100]);
  EXPECT_LT(median_dy, 0.2);
  EXPECT_LT(dy[dy.size() * 9 / 10], 0.75);
  EXPECT_GT(dx[dx.size() / 100], 12.0);  // positive disparities, as the layout asked (16 px)
}

// Issue 10 asks bits 6-9 for >= 85 % coverage with <= 0.5 % wrong. Window 8-40 px of disparity
// (the matches span 16-24 px): half a period of bit 6, four of bit 9. Measured: bit 6 86.5 %,
// bit 7 87.5 %, bit 8 75.6 %, bit 9 32.7 % of the visible edges; whole-stripe errors 0 / 0 / 0
// and 0.17 % of bit 9's compared points (86.8 / 87.8 / 76.1 / 33.0 % before region links needed
// alike edges). Without lone candidates (appearance_lone_ncc: the window of bits 6 and 7 holds
// no alias, and the images around a lone candidate confirm it): 77.3 / 82.5 / 75.6 / 32.7 %; before curve breaks were told from a curve's own rows
// (decideRun): 64.9 / 73.1 / 69.3 / 28.8 %. Bits 8 and 9 miss the target (docs/real-data.md);
// this holds what is measured, so that a regression shows.
TEST(RealData, FeiranSingleShotBits6To9CamerasOnly) {
  if (!haveFeiran()) GTEST_SKIP() << kFeiran << " is absent";
  const DatasetLayout layout = DatasetLayout::load(kFeiranLayout);
  const GrayCodeStereo gray(layout.rig());
  const cv::Mat reference = gray.disparity(layout.grayCode(kFeiran, true), layout.grayCode(kFeiran, false));
  ASSERT_GT(cv::countNonZero(reference == reference), 150000);  // measured 178 792 pixels
  const double fb = layout.rig().left().K()(0, 0) * layout.rig().baseline();
  StripeStereoReconstructor::Params p;
  p.min_depth_mm = fb / 40.0;
  p.max_depth_mm = fb / 8.0;
  const StripeStereoReconstructor rec(layout.rig(), p);
  const struct {
    const char* shot;
    double min_coverage;
  } bits[] = {{"bit6", 0.85}, {"bit7", 0.85}, {"bit8", 0.73}, {"bit9", 0.30}};
  StripeStereoReconstructor::Params no_lone = p;
  no_lone.appearance_half_width = 0;
  const StripeStereoReconstructor without(layout.rig(), no_lone);
  for (const auto& b : bits) {
    SCOPED_TRACE(b.shot);
    StripeStereoReconstructor::Workspace ws;
    const StereoFrame shot = layout.shot(kFeiran, b.shot);
    rec.match(shot.left[0], shot.right[0], ws);
    StripeStereoReconstructor::Workspace ws0;
    without.match(shot.left[0], shot.right[0], ws0);
    const double without_coverage =
        visibleEdgeCoverage(ws0.leftEdges(), ws0.rightEdges(), ws0.matches(), reference).ratio();
    const DisparityAgreement a = compareWithDisparity(ws.matches(), reference);
    const VisibleEdgeCoverage c = visibleEdgeCoverage(ws.leftEdges(), ws.rightEdges(), ws.matches(), reference);
    std::printf("%s: %zu points, %.1f %% of %zu visible edges (%.1f %% without lone candidates), %.2f %% within 1 px, "
                "%zu whole-stripe errors of %zu\n",
                b.shot, ws.stats().matched, 100 * c.ratio(), c.visible, 100 * without_coverage, 100 * a.withinRatio(),
                a.order_errors, a.compared);
    EXPECT_GE(c.ratio(), without_coverage);
    EXPECT_GT(c.visible, 4000u);
    EXPECT_GE(c.ratio(), b.min_coverage);
    EXPECT_GE(a.withinRatio(), 0.95);
    EXPECT_LE(a.order_errors, a.compared / 200);  // <= 0.5 % whole stripes off
  }
}
