#pragma once
/// \file Whole-file writes that never leave a partial file behind: the content goes to a
/// temporary file in the same directory, which is then renamed over the target (a rename within
/// one file system is atomic, so readers see either the old file or the complete new one).
#include <string>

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

}  // namespace moire_pcl
