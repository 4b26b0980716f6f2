#pragma once
// Helpers shared by the tests: temporary directories and cached renders of the virtual rig.
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/virtual_rig.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

namespace moire_pcl::test {

/// A fresh directory under the system temp dir, removed with its contents at scope exit.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "moire_test_XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return (std::filesystem::path(path_) / name).string(); }

 private:
  std::string path_;
};

/// Exit code (-1 when the process did not exit normally) and standard output of a command.
struct CmdResult {
  int code = -1;
  std::string output;
};

/// Runs a shell command line and collects its standard output (redirect stderr in `command`).
inline CmdResult runCommand(const std::string& command) {
  FILE* p = popen(command.c_str(), "r");
  if (!p) return {-1, "popen failed"};
  CmdResult r;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.output.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

#ifdef MOIRE_BIN_DIR
/// Runs one of the project's programs ("moire_scan --simulate ..."), stdout and stderr together.
inline CmdResult runApp(const std::string& app_and_args) {
  return runCommand(std::string(MOIRE_BIN_DIR) + "/" + app_and_args + " 2>&1");
}
#endif

/// A built-in scene with its virtual rig and one rendered frame.
struct RenderedScene {
  SimulatedSetup setup;
  std::unique_ptr<VirtualRig> rig;
  StereoFrame frame;
};

/// Renders a scene once per test binary (rendering dominates test time).
inline const RenderedScene& rendered(const std::string& name, const PaperSceneParams& params = {},
                                     const std::string& variant = "") {
  static std::map<std::string, std::unique_ptr<RenderedScene>> cache;
  auto& slot = cache[name + "|" + variant];
  if (!slot) {
    slot = std::make_unique<RenderedScene>();
    slot->setup = makePaperScene(name, params);
    slot->rig = std::make_unique<VirtualRig>(slot->setup.rig, slot->setup.scene, slot->setup.imaging);
    slot->frame = slot->rig->render(0);
  }
  return *slot;
}

}  // namespace moire_pcl::test

using moire_pcl::test::TempDir;
