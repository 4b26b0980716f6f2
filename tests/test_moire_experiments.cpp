// moire_experiments --quick as CI runs it: the report and its files appear, and the numbers in
// its CSV files are checked against the tolerances and the physics they must show
// (Table I within 1 mm with fused depth, plain moire's 2-pi wrap, eq. (4)'s error growing with
// distance, widths inside their stripe-sampling bounds, "not found" where the radius is not
// determined).
#include "test_util.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace fs = std::filesystem;

namespace {

using Row = std::map<std::string, std::string>;

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') cur += '"', ++i;
      else if (c == '"') quoted = false;
      else cur += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      f.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}

std::vector<Row> readCsv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<Row> rows;
  if (!std::getline(in, line)) return rows;
  const std::vector<std::string> header = splitCsvLine(line);
  while (std::getline(in, line)) {
    const auto f = splitCsvLine(line);
    Row r;
    for (std::size_t i = 0; i < header.size() && i < f.size(); ++i) r[header[i]] = f[i];
    rows.push_back(r);
  }
  return rows;
}

double num(const Row& r, const std::string& key) {
  const auto it = r.find(key);
  return it == r.end() ? std::nan("") : std::stod(it->second);
}

struct QuickRun {
  int code = -1;
  std::string output;
  TempDir dir;
};

/// Runs the quick experiments once for all tests of this file.
const QuickRun& quickRun() {
  static QuickRun run;
  static bool done = false;
  if (!done) {
    const moire_pcl::test::CmdResult r = moire_pcl::test::runApp("moire_experiments --quick --out " + run.dir.file("exp.md"));
    run.code = r.code;
    run.output = r.output;
    done = true;
  }
  return run;
}

std::string asset(const std::string& f) { return (fs::path(quickRun().dir.path()) / "exp" / f).string(); }

const Row* find(const std::vector<Row>& rows, std::initializer_list<std::pair<const char*, std::string>> match) {
  for (const Row& r : rows) {
    bool ok = true;
    for (const auto& [k, v] : match) ok = ok && r.count(k) && r.at(k) == v;
    if (ok) return &r;
  }
  return nullptr;
}

}  // namespace

static void checkReportAndFiles() {
  const QuickRun& r = quickRun();
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("[table1]"), std::string::npos);  // progress is printed
  EXPECT_NE(r.output.find("[fig8]"), std::string::npos);
  for (const char* f : {"fig8.csv", "table1.csv", "table2.csv", "table3.csv"}) EXPECT_TRUE(fs::exists(asset(f))) << f;
  for (const char* f : {"fig8.png", "table2.png", "table3.png"}) {
    const cv::Mat img = cv::imread(asset(f));
    EXPECT_FALSE(img.empty()) << f;
    EXPECT_GT(img.cols, 800) << f;
  }
  std::ifstream md(r.dir.file("exp.md"));
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  for (const char* s : {"## Fig. 8", "## Table I", "## Table II", "## Table III", "](exp/fig8.png)", "| 50 | 54 | 55 |"})
    EXPECT_NE(text.find(s), std::string::npos) << s;
  // Nothing else, and no temporary file left behind.
  for (const auto& e : fs::recursive_directory_iterator(r.dir.path())) {
    const std::string ext = e.path().extension().string();
    EXPECT_TRUE(e.is_directory() || ext == ".md" || ext == ".csv" || ext == ".png") << e.path();
  }
}

static void checkTableOne() {
  const auto rows = readCsv(asset("table1.csv"));
  ASSERT_EQ(rows.size(), 9u);  // 3 dimensions x 3 methods
  for (const Row& r : rows) {
    const double real = num(r, "real_mm"), v = num(r, "value_mm");
    SCOPED_TRACE(r.at("quantity") + " / " + r.at("method"));
    if (r.at("method") == "fused") EXPECT_NEAR(v, real, 1.0);  // the target (the seed: 5, 4, 2 mm off)
    if (r.at("method") == "stereo") EXPECT_NEAR(v, real, 3.0);   // eq. (4): reported, loosely bounded
  }
  const Row* wrap = find(rows, {{"scene", "paper-env2"}, {"method", "moire"}});
  ASSERT_TRUE(wrap);
  EXPECT_NEAR(num(*wrap, "value_mm"), 38.0, 3.0);  // the 2-pi wrap: 140 read as ~38, like the seed
  const Row* thin = find(rows, {{"scene", "paper-env1"}, {"method", "moire"}});
  ASSERT_TRUE(thin);
  EXPECT_NEAR(num(*thin, "value_mm"), 50.0, 1.0);  // under half an order plain moire is right
  const Row* wrapped_cylinder = find(rows, {{"scene", "paper-env3"}, {"method", "moire"}});
  ASSERT_TRUE(wrapped_cylinder);
  const double r3 = num(*wrapped_cylinder, "value_mm");
  if (std::isfinite(r3)) EXPECT_GT(std::abs(r3 - 95.0), 3.0);  // whatever it reads, the wrap makes it wrong
  else EXPECT_FALSE(wrapped_cylinder->at("reason").empty());
}

static void checkFigEight() {
  const auto rows = readCsv(asset("fig8.csv"));
  ASSERT_GE(rows.size(), 6u);
  std::map<std::string, std::vector<std::pair<double, double>>> stdev;  // method -> (distance, std)
  for (const Row& r : rows) {
    const double z = num(r, "distance_mm"), mean = num(r, "mean_error_mm"), sd = num(r, "std_mm");
    SCOPED_TRACE(r.at("method") + " at " + std::to_string(z));
    EXPECT_GT(num(r, "points"), 4000);
    if (r.at("method") == "fused") {
      EXPECT_LT(std::abs(mean), 0.1);
      EXPECT_LT(sd, 0.5);
      EXPECT_LT(std::abs(num(r, "plane_error_mm")), 0.1);
    } else {
      // eq. (4): z^2 / (f T) times the disparity noise: 0.3..1 mm at 400 mm, growing.
      EXPECT_GT(sd, 0.3 * (z / 400) * (z / 400));
      EXPECT_LT(std::abs(mean), 0.1 * sd + 0.1);
    }
    stdev[r.at("method")].push_back({z, sd});
  }
  for (auto& [method, v] : stdev) {
    std::sort(v.begin(), v.end());
    // eq. (4) grows with z^2 everywhere; fused depth may be worse very close in, where the bright
    // plane saturates the camera, but the farthest plane is the least precise for both.
    for (std::size_t i = 0; i + 1 < v.size(); ++i) {
      EXPECT_GT(v.back().second, v[i].second) << method;
      if (method == "stereo") EXPECT_GT(v[i + 1].second, v[i].second) << "eq. (4) std must grow with distance";
    }
  }
  const Row* near = find(rows, {{"method", "fused"}, {"distance_mm", "400.0"}});
  ASSERT_TRUE(near);
  EXPECT_GT(num(*near, "saturated_fraction"), 0.0);  // the reason it is given in the report
  for (std::size_t i = 0; i < stdev["fused"].size(); ++i) EXPECT_GT(stdev["stereo"][i].second, 5 * stdev["fused"][i].second);
}

static void checkTableTwo() {
  const auto rows = readCsv(asset("table2.csv"));
  ASSERT_EQ(rows.size(), 6u * 4u);  // 5 stripe rows and object 1's dense row x 4 fringe widths
  for (const Row& r : rows) {
    const double real = num(r, "real_mm"), v = num(r, "value_mm"), s = num(r, "interval_mm");
    SCOPED_TRACE(r.at("quantity") + " (" + r.at("how") + ") at " + r.at("fringe_width_mm") + " mm");
    if (r.at("how") == "span across X") {
      ASSERT_TRUE(std::isfinite(v)) << r.at("reason");
      EXPECT_LE(v, real + 0.5);  // a span of samples on the object cannot exceed it
      if (r.at("method") == "dense") {
        // A pixel every s: the ends lie half way across the depth edge's gap (or half a pixel out
        // where a shadow follows), so the estimate is not span + s; issue 11 asks within 2 mm.
        EXPECT_LE(v + s, real + 0.5);
        EXPECT_GT(num(r, "estimate_mm"), v + s);
        // The cylinder's far side lies in the projector's shadow: its diameter is the fit's.
        if (r.at("scene") != "paper-cylinder") EXPECT_NEAR(num(r, "estimate_mm"), real, 2.0);
      } else if (std::isfinite(s)) {
        EXPECT_GT(s, 0.0);
        if (r.at("scene") != "paper-cylinder") EXPECT_GE(v + 2 * s, real - 0.5);  // [span, span + 2s] holds the width
        EXPECT_NEAR(num(r, "estimate_mm"), v + s, 1e-3);
      }
    }
  }
  // The sampling interval grows with the fringe width (object 1, where two edges are seen).
  const Row* w40 = find(rows, {{"scene", "paper-env1"}, {"method", "fused"}, {"fringe_width_mm", "40.0"}});
  const Row* w70 = find(rows, {{"scene", "paper-env1"}, {"method", "fused"}, {"fringe_width_mm", "70.0"}});
  ASSERT_TRUE(w40 && w70);
  EXPECT_NEAR(num(*w70, "interval_mm") / num(*w40, "interval_mm"), 70.0 / 40.0, 0.05);
  // Dense mode: a point per pixel, so the span does not follow the fringe width; it is short only
  // by the pixels left out at the edges: within 3.5 mm of 80 at every width (stripes: 25 mm short
  // at 40 mm fringes, nothing at 100 and 130), the estimate within 2 mm (above).
  std::vector<double> dense_spacing;
  for (const Row& r : rows) {
    if (r.at("method") != "dense") continue;
    SCOPED_TRACE("dense at " + r.at("fringe_width_mm") + " mm");
    EXPECT_EQ(r.at("scene"), "paper-env1");
    EXPECT_NEAR(num(r, "value_mm"), 80.0 - 1.75, 1.75);
    dense_spacing.push_back(num(r, "interval_mm"));
  }
  ASSERT_EQ(dense_spacing.size(), 4u);
  for (double s : dense_spacing) EXPECT_NEAR(s, dense_spacing.front(), 0.05) << "the dense spacing must not follow the fringes";
  EXPECT_LT(dense_spacing.front(), 2.0);
  // 2r by cylinder fit: right where three or more stripes lie on the cylinder, else not found.
  for (const char* fw : {"40.0", "70.0"}) {
    const Row* f = find(rows, {{"scene", "paper-cylinder"}, {"how", "cylinder fit"}, {"fringe_width_mm", fw}});
    ASSERT_TRUE(f);
    EXPECT_NEAR(num(*f, "value_mm"), 70.0, 1.0) << fw << ": " << f->at("reason");
  }
  const Row* f130 = find(rows, {{"scene", "paper-cylinder"}, {"how", "cylinder fit"}, {"fringe_width_mm", "130.0"}});
  ASSERT_TRUE(f130);
  EXPECT_FALSE(std::isfinite(num(*f130, "value_mm")));
  EXPECT_FALSE(f130->at("reason").empty());
}

static void checkTableThree() {
  const auto rows = readCsv(asset("table3.csv"));
  ASSERT_EQ(rows.size(), 10u * 4u);  // 5 rows x 2 methods x 4 baselines
  for (const Row& r : rows) {
    const double real = num(r, "real_mm"), v = num(r, "value_mm");
    SCOPED_TRACE(r.at("quantity") + " (" + r.at("how") + ", " + r.at("method") + ") at " + r.at("baseline_mm") + " mm");
    if (r.at("how") == "parallel planes" || r.at("scene") == "paper-env3") {
      ASSERT_TRUE(std::isfinite(v)) << r.at("reason");
      EXPECT_NEAR(v, real, r.at("method") == "fused" ? 0.5 : 3.0);
    } else if (r.at("how") == "cylinder fit") {
      // Found or not (two stripes do not fix a radius), never a wild number.
      if (std::isfinite(v)) EXPECT_NEAR(v, real, r.at("method") == "fused" ? 1.5 : 6.0);
      else EXPECT_FALSE(r.at("reason").empty());
    } else {
      EXPECT_LE(v, real);  // span across X
    }
  }
}

// One test: ctest runs each test in its own process, and the run takes most of a minute.
TEST(MoireExperimentsQuick, RunsInCiAndItsNumbersHold) {
  const QuickRun& r = quickRun();
  ASSERT_EQ(r.code, 0) << r.output;
  {
    SCOPED_TRACE("report and files");
    checkReportAndFiles();
  }
  {
    SCOPED_TRACE("Fig. 8");
    checkFigEight();
  }
  {
    SCOPED_TRACE("Table I");
    checkTableOne();
  }
  {
    SCOPED_TRACE("Table II");
    checkTableTwo();
  }
  {
    SCOPED_TRACE("Table III");
    checkTableThree();
  }
}
