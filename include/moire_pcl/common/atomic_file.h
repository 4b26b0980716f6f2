#pragma once
/// \file Whole-file writes that never leave a partial file behind: the content goes to a
/// temporary file in the same directory, which is then renamed over the target (a rename within
/// one file system is atomic, so readers see either the old file or the complete new one).
#include <string>
#include <vector>

namespace moire_pcl {

/// The temporary name used for `path` while it is written: `path + ".tmp" + suffix`, in the same
/// directory so that the final rename does not cross file systems. `suffix` keeps an extension
/// that a writer needs to pick the format (".png", ".pcd").
std::string temporaryPathFor(const std::string& path, const std::string& suffix = "");

/// Renames the finished temporary file `tmp` to `path`; on failure removes `tmp` and throws
/// IoError naming `path`.
void commitTemporaryFile(const std::string& tmp, const std::string& path);

/// Writes `text` to `path` through a temporary file and a rename. Throws IoError naming `path`
/// (with the system's reason) when the file cannot be written; the temporary file is removed
/// then, and an existing `path` is left as it was.
void writeTextFileAtomic(const std::string& path, const std::string& text);

/// The files one run writes, all or none: each is written atomically on its own; add() each one
/// after it is written, and commit() when the whole run succeeded. Destroyed without commit()
/// (an exception on the way), it removes the files added, so a failed run leaves no outputs of
/// which only some are new.
class OutputFiles {
 public:
  OutputFiles() = default;
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;
  ~OutputFiles() { rollback(); }

  void add(const std::string& path) { files_.push_back(path); }
  void commit() { files_.clear(); }
  /// Removes the files added since the last commit().
  void rollback();
  const std::vector<std::string>& files() const { return files_; }

 private:
  std::vector<std::string> files_;
};

}  // namespace moire_pcl
