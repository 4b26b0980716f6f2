#pragma once
// Helpers shared by the tests: temporary directories and cached renders of the virtual rig.
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/virtual_rig.h"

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
