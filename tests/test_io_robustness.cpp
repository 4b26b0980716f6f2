// Robustness of the file I/O: atomic whole-file writes, unreadable and hostile clouds, cloud
// formats by extension, layout patterns.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/io/dataset_layout.h"
#include "moire_pcl/io/image_io.h"
#include "hostile_inputs.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {
std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

TEST(AtomicFile, WritesTheWholeTextAndLeavesNoTemporary) {
  TempDir d;
  const std::string path = d.file("report.txt");
  std::string text = "first line\n";
  for (int i = 0; i < 10000; ++i) text += std::to_string(i) + (i % 10 ? " " : "\n");  // larger than one buffer
  text.push_back('\0');                                                               // binary-safe
  text += "tail";
  writeTextFileAtomic(path, text);
  EXPECT_EQ(slurp(path), text);
  EXPECT_FALSE(fs::exists(temporaryPathFor(path)));
  // Replacing an existing file.
  writeTextFileAtomic(path, "short\n");
  EXPECT_EQ(slurp(path), "short\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(d.path()), fs::directory_iterator()), 1);
}

TEST(AtomicFile, MissingDirectoryThrowsIoErrorNamingThePathAndLeavesNothing) {
  TempDir d;
  const std::string path = d.file("no/such/dir/report.txt");
  try {
    writeTextFileAtomic(path, "text");
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(temporaryPathFor(path)));
  EXPECT_TRUE(fs::is_empty(d.path()));
}

TEST(AtomicFile, FailedRenameKeepsTheOldTargetAndRemovesTheTemporary) {
  TempDir d;
  // A non-empty directory in the way: the temporary file is written, the rename over it fails.
  const std::string path = d.file("target");
  fs::create_directories(fs::path(path) / "child");
  EXPECT_THROW(writeTextFileAtomic(path, "text"), IoError);
  EXPECT_TRUE(fs::is_directory(fs::path(path) / "child"));
  EXPECT_FALSE(fs::exists(temporaryPathFor(path)));
}

// ---------------------------------------------------------------------------------------------
// Clouds that are not clouds

namespace {
void writeFile(const std::string& path, const std::string& content) {
  std::ofstream f(path, std::ios::binary);
  f << content;
}
const char* kXyzHeader = "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";

// loadPCD must throw IoError whose message names the file and says `why`.
void expectUnreadable(const std::string& path, const std::string& why) {
  try {
    const auto c = loadPCD<pcl::PointXYZ>(path);
    FAIL() << path << ": expected IoError, got a cloud of " << c->size() << " points";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path), std::string::npos) << m;
    EXPECT_NE(m.find(why), std::string::npos) << m;
  }
}
}  // namespace

TEST(LoadPCD, ZeroByteFileIsAnIoError) {
  TempDir d;
  writeFile(d.file("empty.pcd"), "");
  expectUnreadable(d.file("empty.pcd"), "empty");
}

TEST(LoadPCD, TextFileIsAnIoError) {
  TempDir d;
  writeFile(d.file("notes.pcd"), "these are my notes, not a point cloud\nsecond line\n");
  expectUnreadable(d.file("notes.pcd"), "not a PCD");
  std::string noise(64, '\0');
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<char>(i * 37 + 11);
  writeFile(d.file("noise.pcd"), noise);
  expectUnreadable(d.file("noise.pcd"), "not a PCD");
}

TEST(LoadPCD, CloudWithoutPointsIsAnIoError) {
  TempDir d;
  writeFile(d.file("zero.pcd"), std::string(kXyzHeader) + "WIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA ascii\n");
  expectUnreadable(d.file("zero.pcd"), "no points");
}

TEST(LoadPCD, CloudWithoutXyzIsAnIoError) {
  TempDir d;
  writeFile(d.file("rgb.pcd"), "VERSION .7\nFIELDS rgb\nSIZE 4\nTYPE F\nCOUNT 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1\n2\n");
  expectUnreadable(d.file("rgb.pcd"), "x, y, z");
}

TEST(LoadPCD, TruncatedBinaryCloudIsAnIoError) {
  TempDir d;
  writeFile(d.file("cut.pcd"), std::string(kXyzHeader) + "WIDTH 1000\nHEIGHT 1\nPOINTS 1000\nDATA binary\n" +
                                   std::string(12 * 10, '\0'));
  expectUnreadable(d.file("cut.pcd"), "cannot read");
}

TEST(LoadPCD, DirectoryAndMissingFileAreIoErrors) {
  TempDir d;
  fs::create_directories(d.file("folder.pcd"));
  expectUnreadable(d.file("folder.pcd"), "not a file");
  expectUnreadable(d.file("missing.pcd"), "cannot open");
}

TEST(LoadPCD, AValidCloudStillLoads) {
  TempDir d;
  pcl::PointCloud<pcl::PointXYZ> c;
  for (int i = 0; i < 5; ++i) c.push_back(pcl::PointXYZ(0.1f * i, 0.2f, 0.5f));
  savePCDAtomic(d.file("ok.pcd"), c);
  const auto back = loadPCD<pcl::PointXYZ>(d.file("ok.pcd"));
  ASSERT_EQ(back->size(), 5u);
  EXPECT_FLOAT_EQ((*back)[3].x, 0.3f);
  // An ASCII cloud with the intensity field read as XYZ, and XYZ read as XYZI, both work.
  writeFile(d.file("ascii.pcd"), std::string(kXyzHeader) + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n");
  const auto a = loadPCD<pcl::PointXYZI>(d.file("ascii.pcd"));
  ASSERT_EQ(a->size(), 2u);
  EXPECT_FLOAT_EQ((*a)[1].z, 6.0f);
}

// ---------------------------------------------------------------------------------------------
// Hostile clouds (issue 13): each crashed PCL's reader, made it allocate for a size the file does
// not hold, or was read as points of zeros, before loadPCD checked every header field. The
// binary's CTest TIMEOUT bounds each case's time.

class HostilePCD : public ::testing::TestWithParam<test::HostileInput> {};

TEST_P(HostilePCD, IsRefusedWithAnIoErrorNamingTheProblem) {
  const test::HostileInput& in = GetParam();
  TempDir d;
  const std::string path = d.file(in.name + ".pcd");
  writeFile(path, in.content);
  try {
    const std::size_t n = in.xyzi ? loadPCD<pcl::PointXYZI>(path)->size() : loadPCD<pcl::PointXYZ>(path)->size();
    FAIL() << in.name << ": expected IoError, got a cloud of " << n << " points";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(path), std::string::npos) << m;
    EXPECT_NE(m.find(in.why), std::string::npos) << "expected '" << in.why << "' in: " << m;
  }
}

INSTANTIATE_TEST_SUITE_P(Battery, HostilePCD, ::testing::ValuesIn(test::hostilePCDs()),
                         [](const auto& info) {
                           std::string n = info.param.name;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

TEST(LoadPCD, EveryEncodingPCLWritesStillLoads) {
  // The strict header check must accept what PCL itself writes: organized, with NaN holes, in
  // all three encodings, and the XYZI layout read as either point type.
  TempDir d;
  pcl::PointCloud<pcl::PointXYZI> c(7, 3);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const float f = static_cast<float>(i);
    c[i] = pcl::PointXYZI(0.01f * f, -0.02f * f, 0.5f + 0.001f * f, f);
  }
  c[4].x = c[4].y = c[4].z = std::numeric_limits<float>::quiet_NaN();
  c.is_dense = false;
  pcl::PCDWriter w;
  ASSERT_EQ(w.writeASCII(d.file("a.pcd"), c), 0);
  ASSERT_EQ(w.writeBinary(d.file("b.pcd"), c), 0);
  ASSERT_EQ(w.writeBinaryCompressed(d.file("c.pcd"), c), 0);
  for (const char* name : {"a.pcd", "b.pcd", "c.pcd"}) {
    SCOPED_TRACE(name);
    const auto i = loadPCD<pcl::PointXYZI>(d.file(name));
    ASSERT_EQ(i->width, 7u);
    ASSERT_EQ(i->height, 3u);
    EXPECT_FLOAT_EQ((*i)[20].z, c[20].z);
    EXPECT_FLOAT_EQ((*i)[20].intensity, 20.0f);
    EXPECT_TRUE(std::isnan((*i)[4].z));
    const auto x = loadPCD<pcl::PointXYZ>(d.file(name));
    EXPECT_FLOAT_EQ((*x)[13].y, c[13].y);
  }
  // Hand-written ASCII: comments, CRLF line ends, "nan", signs, no COUNT or VIEWPOINT line.
  writeFile(d.file("hand.pcd"), "# a comment\r\nVERSION 0.7\r\nFIELDS x y z\r\nSIZE 4 4 4\r\nTYPE F F F\r\nWIDTH 2\r\n"
                                "HEIGHT 1\r\nPOINTS 2\r\nDATA ascii\r\n+1.5 -2e-3 3\r\nnan NaN 6\r\n\r\n");
  const auto h = loadPCD<pcl::PointXYZ>(d.file("hand.pcd"));
  ASSERT_EQ(h->size(), 2u);
  EXPECT_FLOAT_EQ((*h)[0].x, 1.5f);
  EXPECT_FLOAT_EQ((*h)[0].y, -2e-3f);
  EXPECT_TRUE(std::isnan((*h)[1].x));
  EXPECT_FLOAT_EQ((*h)[1].z, 6.0f);
}

// ---------------------------------------------------------------------------------------------
// Cloud formats by extension: PLY for .ply, PCD for .pcd, nothing for anything else

TEST(SaveCloud, PlyExtensionWritesRealPly) {
  TempDir d;
  pcl::PointCloud<pcl::PointXYZI> c;
  for (int i = 0; i < 6; ++i) c.push_back(pcl::PointXYZI(0.1f * i, 0.2f, 0.5f, static_cast<float>(i)));
  for (const bool binary : {true, false}) {
    const std::string path = d.file(binary ? "b.ply" : "a.PLY");
    saveCloudAtomic(path, c, binary);
    EXPECT_EQ(slurp(path).rfind("ply\n", 0), 0u) << "not a PLY file: " << slurp(path).substr(0, 20);
    pcl::PointCloud<pcl::PointXYZI> back;
    ASSERT_EQ(pcl::io::loadPLYFile(path, back), 0);
    ASSERT_EQ(back.size(), c.size());
    EXPECT_FLOAT_EQ(back[3].x, c[3].x);
    EXPECT_FLOAT_EQ(back[5].intensity, 5.0f);
    EXPECT_FALSE(fs::exists(temporaryPathFor(path, ".ply")));
  }
  // .pcd (any case) is PCD.
  saveCloudAtomic(d.file("c.Pcd"), c);
  EXPECT_EQ(slurp(d.file("c.Pcd")).rfind("# .PCD", 0), 0u);
  EXPECT_EQ(loadPCD<pcl::PointXYZI>(d.file("c.Pcd"))->size(), c.size());
}

TEST(SaveCloud, UnknownExtensionIsAParameterErrorAndWritesNothing) {
  TempDir d;
  pcl::PointCloud<pcl::PointXYZ> c;
  c.push_back(pcl::PointXYZ(0, 0, 1));
  for (const std::string name : {"x.xyz", "x", "x.ply.txt", "x.pcd.bak", "x.las"}) {
    try {
      saveCloudAtomic(d.file(name), c);
      ADD_FAILURE() << name << " was written";
    } catch (const ParameterError& e) {
      EXPECT_NE(std::string(e.what()).find(d.file(name)), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(".pcd"), std::string::npos) << e.what();
    }
    EXPECT_THROW(cloudFormatFor(name), ParameterError);
  }
  EXPECT_TRUE(fs::is_empty(d.path()));
  EXPECT_EQ(cloudFormatFor("dir.v2/cloud.PLY"), CloudFormat::PLY);
  EXPECT_EQ(cloudFormatFor("cloud.pcd"), CloudFormat::PCD);
}

// ---------------------------------------------------------------------------------------------
// Dataset layout file patterns

namespace {
// A minimal layout (inline cameras) whose left pattern is `left`.
std::string writeLayout(const TempDir& d, const std::string& left, const std::string& right = "r_%d.png") {
  const std::string path = d.file("layout.yml");
  cv::FileStorage f(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  f << "name" << "test" << "left" << left << "right" << right;
  f << "image_width" << 64 << "image_height" << 48 << "fx" << 50.0 << "fy" << 50.0 << "cx" << 32.0 << "cy" << 24.0
    << "baseline_mm" << 10.0;
  f.release();
  return path;
}
}  // namespace

TEST(DatasetLayoutPattern, ValidPatternsFormatLikePrintf) {
  TempDir d;
  for (const std::string pattern : {"frames/%02d-left.png", "%d.png", "img_%5d.tif", "img%06d", "100%%/%d%%.png",
                                    "%%d_%03d.png", "cam%12d.png"}) {
    const DatasetLayout l = DatasetLayout::load(writeLayout(d, pattern));
    for (int frame : {0, 7, 42, 123456}) {
      char expect[256];
      std::snprintf(expect, sizeof expect, pattern.c_str(), frame);  // the patterns here are known to be safe
      EXPECT_EQ(l.leftPath("root", frame), (fs::path("root") / expect).string()) << pattern << " " << frame;
    }
  }
  EXPECT_EQ(DatasetLayout::load(writeLayout(d, "f/%03d-l.png")).leftPath("R", 5), (fs::path("R") / "f/005-l.png").string());
  EXPECT_EQ(DatasetLayout::load(writeLayout(d, "%4d")).rightPath("R", 5), (fs::path("R") / "r_5.png").string());
}

TEST(DatasetLayoutPattern, InvalidPatternsThrowNamingThePattern) {
  TempDir d;
  for (const std::string pattern : {"frames/left.png", "%s.png", "%d_%d.png", "%x.png", "%n", "%ld.png", "%-3d.png",
                                    "%+d.png", "%.3d.png", "%1$d.png", "img%", "%d%", "%d%s", "%123d.png", "%99d.png",
                                    "%p%d", "%%", "%0d.png"}) {
    try {
      DatasetLayout::load(writeLayout(d, pattern));
      ADD_FAILURE() << "pattern '" << pattern << "' was accepted";
    } catch (const IoError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("'" + pattern + "'"), std::string::npos) << m;
      EXPECT_NE(m.find("'left'"), std::string::npos) << m;
    }
  }
  // The right pattern is checked as well.
  EXPECT_THROW(DatasetLayout::load(writeLayout(d, "l_%d.png", "r_%s.png")), IoError);
}

TEST(DatasetLayoutPattern, NegativeFrameNumbersAreNotShots) {
  TempDir d;
  const DatasetLayout l = DatasetLayout::load(writeLayout(d, "l_%d.png"));
  EXPECT_THROW(l.shot(d.path(), "-3"), ParameterError);
}

// Cropped rectified pairs: the right camera's own cx, narrower right files padded on the right
// by repeating their last column, and a frame sequence for space-time stereo.
TEST(DatasetLayoutPattern, CroppedPairsArePaddedAndKeepTheirPrincipalPoints) {
  TempDir d;
  const std::string path = d.file("crop.yml");
  {
    cv::FileStorage f(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    f << "name" << "crop" << "left" << "l_%d.png" << "right" << "r_%d.png";
    f << "image_width" << 64 << "image_height" << 48 << "fx" << 50.0 << "fy" << 50.0 << "cx" << -20.0 << "cx_right" << 12.5
      << "cy" << 24.0 << "baseline_mm" << 10.0 << "right_image_width" << 40;
    f << "sequence" << "[" << 0 << 1 << 2 << "]";
    f.release();
  }
  const DatasetLayout l = DatasetLayout::load(path);
  EXPECT_DOUBLE_EQ(l.rig().left().cx(), -20.0);
  EXPECT_DOUBLE_EQ(l.rig().right().cx(), 12.5);
  ASSERT_TRUE(l.hasSequence());
  for (int k = 0; k < 3; ++k) {
    cv::Mat left(48, 64, CV_8U, cv::Scalar(10 + k)), right(48, 40, CV_8U, cv::Scalar(0));
    right.colRange(20, 40).setTo(100 + k);  // a bright last column: the padding repeats it
    cv::imwrite(d.file("l_" + std::to_string(k) + ".png"), left);
    cv::imwrite(d.file("r_" + std::to_string(k) + ".png"), right);
  }
  const StereoFrame f = l.shot(d.path(), "1");
  ASSERT_EQ(f.right[0].size(), cv::Size(64, 48));
  EXPECT_EQ(f.right[0].at<std::uint8_t>(5, 39), 101);
  EXPECT_EQ(f.right[0].at<std::uint8_t>(5, 63), 101);  // padded, no step at the crop's end
  EXPECT_EQ(f.right[0].at<std::uint8_t>(5, 0), 0);     // no pixel moved
  const std::vector<cv::Mat> seq = l.sequence(d.path(), false);
  ASSERT_EQ(seq.size(), 3u);
  EXPECT_EQ(seq[2].at<std::uint8_t>(0, 50), 102);
  // A right file of another width than the layout says is refused, naming the file.
  cv::imwrite(d.file("r_1.png"), cv::Mat(48, 41, CV_8U, cv::Scalar(0)));
  try {
    l.shot(d.path(), "1");
    ADD_FAILURE() << "a 41 px wide file was accepted";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("r_1.png"), std::string::npos) << e.what();
  }
  // Widths beyond the cameras', and sequences too short to correlate, are refused at load.
  for (const std::string bad : {"right_image_width: 65", "right_image_width: 0", "left_image_width: 12.5"}) {
    std::ofstream(d.file("bad.yml")) << "%YAML:1.0\n---\nleft: \"l_%d.png\"\nright: \"r_%d.png\"\nimage_width: 64\n"
                                        "image_height: 48\nfx: 50\nfy: 50\ncx: 32\ncy: 24\nbaseline_mm: 10\n"
                                     << bad << "\n";
    EXPECT_THROW(DatasetLayout::load(d.file("bad.yml")), RigError) << bad;
  }
  std::ofstream(d.file("short.yml")) << "%YAML:1.0\n---\nleft: \"l_%d.png\"\nright: \"r_%d.png\"\nimage_width: 64\n"
                                        "image_height: 48\nfx: 50\nfy: 50\ncx: 32\ncy: 24\nbaseline_mm: 10\n"
                                        "sequence: [ 0, 1 ]\n";
  EXPECT_THROW(DatasetLayout::load(d.file("short.yml")), IoError);
}

// ---------------------------------------------------------------------------------------------
// All-or-none outputs of one run

TEST(OutputFiles, RemovesWhatWasWrittenUnlessCommitted) {
  TempDir d;
  {
    OutputFiles out;
    writeTextFileAtomic(d.file("a.txt"), "a");
    out.add(d.file("a.txt"));
    writeTextFileAtomic(d.file("b.txt"), "b");
    out.add(d.file("b.txt"));
    EXPECT_TRUE(fs::exists(d.file("b.txt")));
  }  // as when an exception leaves the run
  EXPECT_FALSE(fs::exists(d.file("a.txt")));
  EXPECT_FALSE(fs::exists(d.file("b.txt")));
  {
    OutputFiles out;
    writeTextFileAtomic(d.file("c.txt"), "c");
    out.add(d.file("c.txt"));
    out.commit();
  }
  EXPECT_EQ(slurp(d.file("c.txt")), "c");
  // Files written by nobody's run are never touched.
  writeTextFileAtomic(d.file("other.txt"), "mine");
  {
    OutputFiles out;
    out.add(d.file("c.txt"));
  }
  EXPECT_FALSE(fs::exists(d.file("c.txt")));
  EXPECT_EQ(slurp(d.file("other.txt")), "mine");
}

// 'rectify: gray_code' needs both codes and inline (nominal) cameras; anything else is refused at
// load, naming what is missing.
TEST(DatasetLayoutPattern, RectifyFromCodesIsCheckedAtLoad) {
  TempDir d;
  const std::string base = "%YAML:1.0\n---\nleft: \"l_%d.png\"\nright: \"r_%d.png\"\nimage_width: 64\n"
                           "image_height: 48\nfx: 50\nfy: 50\ncx: 32\ncy: 24\nbaseline_mm: 10\n"
                           "gray_normal: [ 0, 2 ]\ngray_inverse: [ 1, 3 ]\n";
  const std::string rows = "gray_rows_normal: [ 4, 6 ]\ngray_rows_inverse: [ 5, 7 ]\n";
  std::ofstream(d.file("ok.yml")) << base << rows << "rectify: gray_code\n";
  const DatasetLayout ok = DatasetLayout::load(d.file("ok.yml"));
  EXPECT_TRUE(ok.rectifiesFromCodes());
  std::ofstream(d.file("plain.yml")) << base;
  EXPECT_FALSE(DatasetLayout::load(d.file("plain.yml")).rectifiesFromCodes());
  EXPECT_THROW(DatasetLayout::load(d.file("plain.yml")).rectification(d.path()), ParameterError);
  EXPECT_TRUE(ok.hasGrayCodeRows());
  EXPECT_FALSE(DatasetLayout::load(d.file("plain.yml")).hasGrayCodeRows());
  EXPECT_THROW(DatasetLayout::load(d.file("plain.yml")).grayCodeRows(d.path(), true), ParameterError);
  const std::pair<std::string, std::string> bad[] = {
      {base + "rectify: gray_code\n", "gray_rows_normal"},
      {base + rows + "rectify: calibrated\n", "gray_code"},
      {base + "gray_rows_normal: [ 4, 6 ]\ngray_rows_inverse: [ 5 ]\n", "same length"},
  };
  for (const auto& [text, says] : bad) {
    std::ofstream(d.file("bad.yml")) << text;
    try {
      DatasetLayout::load(d.file("bad.yml"));
      ADD_FAILURE() << "loaded: " << text;
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  }
  // No images at the root: the rectification reports the missing file, not a crash.
  EXPECT_THROW(ok.rectification(d.path()), ImageError);
}

// ------------------------------------------------------------------------------ depth preview

TEST(ColorizeDepth, BlackWithoutAPointColouredWithOneAndTypedErrorsOtherwise) {
  cv::Mat z(4, 6, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  z.at<float>(1, 2) = 0.5f;
  z.at<float>(2, 4) = 0.9f;
  const cv::Mat c = colorizeDepth(z, 0.4, 1.0, 0);
  ASSERT_EQ(c.type(), CV_8UC3);
  ASSERT_EQ(c.size(), z.size());
  EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0)) << "no point: black";
  EXPECT_NE(c.at<cv::Vec3b>(1, 2), cv::Vec3b(0, 0, 0));
  EXPECT_NE(c.at<cv::Vec3b>(1, 2), c.at<cv::Vec3b>(2, 4)) << "two depths, two colours";
  cv::Mat z8;
  z.convertTo(z8, CV_8U);
  EXPECT_THROW(colorizeDepth(z8), ImageError);
  EXPECT_THROW(colorizeDepth(cv::Mat()), ImageError);
  EXPECT_THROW(colorizeDepth(z, 0, 0, -1), ParameterError);
}
