// Robustness of the file I/O: atomic whole-file writes, unreadable clouds, layout patterns.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/io/atomic_file.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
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
