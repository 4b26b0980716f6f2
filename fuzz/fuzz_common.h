#pragma once
// Shared by the libFuzzer targets (fuzz/README.md): what counts as a finding, a per-process
// scratch file for the readers that only take a path, and the small fixed rig of the
// reconstruction target.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

namespace moire_pcl::fuzz {

/// MOIRE_FUZZ_VERBOSE=1 in the environment: say what happened to each input (for looking at a
/// seed or a finding; the fuzzing itself runs quiet).
inline bool verbose() {
  static const bool v = std::getenv("MOIRE_FUZZ_VERBOSE") != nullptr;
  return v;
}

/// The library promises typed errors (moire_pcl::Error) for bad input: those are the expected
/// outcome. Anything else escaping it (cv::Exception, std::out_of_range, ...) breaks that
/// promise, so it aborts and libFuzzer keeps the input, like a crash.
template <typename F>
void expectOnlyLibraryErrors(F&& f) {
  try {
    f();
  } catch (const moire_pcl::Error& e) {
    if (verbose()) std::fprintf(stderr, "fuzz: refused: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: an exception that is not a moire_pcl::Error escaped: %s\n", e.what());
    std::abort();
  }
}

/// A check on what the library returned; a failure is a finding.
inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz: broken guarantee: %s\n", what);
    std::abort();
  }
}

/// A file of this process's own (libFuzzer -fork/-jobs run several at once), in /dev/shm when
/// there is one so that each input costs no disk I/O; removed at exit.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& suffix) {
    const std::string dir = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path().string();
    path_ = dir + "/moire_fuzz_" + std::to_string(::getpid()) + suffix;
  }
  ~ScratchFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }
  void write(const uint8_t* data, size_t size) const {
    std::ofstream f(path_, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!f) {
      std::fprintf(stderr, "fuzz: cannot write %s\n", path_.c_str());
      std::abort();
    }
  }

 private:
  std::string path_;
};

// The reconstruction target's rig: the seed rig's layout (simulation/paper_scenes.cpp, makeSeedRig)
// on a 64 x 48 image so that a frame takes milliseconds under the sanitizers, with a 60 mm
// baseline and 110 mm fringes so that so few pixels still tell the fringe orders apart (with the
// seed's 13 mm and 70 mm every edge of the seed frames was ambiguous). Built here from the
// geometry classes because makeSeedRig's file also holds the scene renderer, the slowest code to
// compile under the sanitizers.
constexpr int kImageWidth = 64, kImageHeight = 48;

/// `projector`: a pinhole stripe projector (stereo-moire), else cameras only (stripe stereo);
/// `distorted`: a little radial distortion, so that the frame goes through rectification.
inline StereoMoireRig makeFuzzRig(bool projector, bool distorted) {
  const double f = 80.0, baseline = 60.0, z_ref = 550.0, fringe_mm = 110.0, proj_x = 262.0;
  const int pw = 128, ph = 96;
  const double pf = 87.5;
  Eigen::Matrix3d K;
  K << f, 0, (kImageWidth - 1) / 2.0, 0, f, (kImageHeight - 1) / 2.0, 0, 0, 1;
  const cv::Size size(kImageWidth, kImageHeight);
  const std::vector<double> dist = distorted ? std::vector<double>{0.02, 0, 0, 0, 0} : std::vector<double>{};
  StereoMoireRig rig(CameraModel(K, dist, size), CameraModel(K, dist, size), Eigen::Matrix3d::Identity(),
                     Eigen::Vector3d(-baseline, 0, 0));
  if (projector) {
    // Axis parallel to the cameras', principal point shifted so that the image is centred on the
    // reference plane in front of the cameras (as makeSeedRig does).
    const Eigen::Vector3d C(proj_x, 0, 0), A(0.5 * baseline, 0, z_ref);
    Eigen::Matrix3d Kp;
    Kp << pf, 0, (pw - 1) / 2.0 - pf * (A.x() - C.x()) / A.z(), 0, pf, (ph - 1) / 2.0, 0, 0, 1;
    FringePattern pattern;
    pattern.period_px = fringe_mm * pf / z_ref;  // du/dX = pf / z on a plane parallel to the image
    pattern.offset_px = std::fmod(Kp(0, 2) + pf * (A.x() - C.x()) / A.z() + 0.7 * pattern.period_px, pattern.period_px);
    rig.setProjector(ProjectorModel(Kp, Eigen::Matrix3d::Identity(), -C, pw, ph, pattern));
  }
  rig.setReferencePlane(Eigen::Vector4d(0, 0, -1, z_ref));
  rig.validate();
  return rig;
}

}  // namespace moire_pcl::fuzz
