#include "moire_pcl/common/atomic_file.h"

#include "moire_pcl/common/exceptions.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace moire_pcl {

namespace {
std::string reason(int err) { return err ? std::string(": ") + std::strerror(err) : std::string(); }
}  // namespace

std::string temporaryPathFor(const std::string& path, const std::string& suffix) { return path + ".tmp" + suffix; }

void commitTemporaryFile(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw IoError("cannot write '" + path + "'" + reason(err));
  }
}

void writeTextFileAtomic(const std::string& path, const std::string& text) {
  const std::string tmp = temporaryPathFor(path);
  // stdio rather than ofstream: fclose reports a failed final flush (a full disk), which an
  // ofstream destructor would swallow.
  errno = 0;
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw IoError("cannot write '" + path + "'" + reason(errno));
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  int err = written ? 0 : errno;
  if (std::fclose(f) != 0 && !err) err = errno ? errno : EIO;
  if (!written || err) {
    std::remove(tmp.c_str());
    throw IoError("cannot write '" + path + "'" + reason(err ? err : EIO));
  }
  commitTemporaryFile(tmp, path);
}

void OutputFiles::rollback() {
  for (auto it = files_.rbegin(); it != files_.rend(); ++it) std::remove(it->c_str());
  files_.clear();
}

}  // namespace moire_pcl
