// libFuzzer target: one frame of reconstruction (StereoReconstructor::create + compute + toCloud)
// on the small fixed rig of fuzz_common.h. Input layout (fuzz/README.md):
//   byte 0   flags: bit 0 cameras only (stripe stereo) instead of the stripe projector
//                   (stereo-moire), bit 1 16-bit images, bit 2 distorted rig (rectification),
//                   bits 3-4 depth mode (fused, projector, stereo), bit 5 unorganized cloud,
//                   bit 6 enforce_ordering off, bit 7 the projector shows a 3-step sinusoid
//                   (dense phase-shift stereo; three images per camera follow)
//   byte 1   min_depth_mm = 100 + 2 b;  byte 2  max_depth_mm = min_depth_mm + 20 + 12 b
//   then     the left image, then the right one, row by row (64 x 48, 8-bit, or 16-bit
//            little-endian); pixels the input does not reach are 0.
// The same frame computed again in the same workspace must give the same cloud (workspaces are
// reused frame after frame).
#include "fuzz_common.h"

#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include <pcl/point_types.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>

using namespace moire_pcl;

namespace {

const StereoMoireRig& rig(int variant) {  // bit 0 cameras only, bit 1 distorted
  static const std::array<StereoMoireRig, 4> rigs = {fuzz::makeFuzzRig(true, false), fuzz::makeFuzzRig(false, false),
                                                     fuzz::makeFuzzRig(true, true), fuzz::makeFuzzRig(false, true)};
  return rigs[variant];
}

// The stripe rig with its projector showing a 3-step sinusoid instead (distorted or not).
const StereoMoireRig& phaseRig(bool distorted) {
  auto make = [](bool d) {
    StereoMoireRig r = fuzz::makeFuzzRig(true, d);
    ProjectorModel p = r.projector();
    FringePattern f = p.pattern();
    f.type = PatternType::Sinusoid;
    f.steps = 3;
    p.setPattern(f);
    r.setProjector(p);
    return r;
  };
  static const std::array<StereoMoireRig, 2> rigs = {make(false), make(true)};
  return rigs[distorted ? 1 : 0];
}

bool sameCloud(const pcl::PointCloud<pcl::PointXYZI>& a, const pcl::PointCloud<pcl::PointXYZI>& b) {
  if (a.size() != b.size() || a.width != b.width || a.height != b.height) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto &p = a[i], &q = b[i];
    for (const auto [x, y] : {std::pair{p.x, q.x}, {p.y, q.y}, {p.z, q.z}, {p.intensity, q.intensity}})
      if (!(x == y || (std::isnan(x) && std::isnan(y)))) return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  constexpr int W = fuzz::kImageWidth, H = fuzz::kImageHeight;
  const uint8_t flags = size > 0 ? data[0] : 0;
  const uint8_t b1 = size > 1 ? data[1] : 0, b2 = size > 2 ? data[2] : 0;
  const bool sixteen = flags & 2;
  const uint8_t* pixels = size > 3 ? data + 3 : nullptr;
  std::size_t remaining = size > 3 ? size - 3 : 0;

  const bool phase = flags & 128;
  StereoFrame frame;
  for (int img_index = 0; img_index < (phase ? 6 : 2); ++img_index) {
    const int cam = phase ? img_index / 3 : img_index;
    cv::Mat img = cv::Mat::zeros(H, W, sixteen ? CV_16UC1 : CV_8UC1);
    const std::size_t n = std::min<std::size_t>(remaining, img.total() * img.elemSize());
    if (n > 0) {  // zeros() is continuous; 16-bit pixels as stored (little-endian here)
      std::memcpy(img.data, pixels, n);
      pixels += n;
    }
    remaining -= n;
    (cam == 0 ? frame.left : frame.right).push_back(img);
  }
  frame.seq = 7;

  StereoReconstructor::Params params;
  params.min_depth_mm = 100.0 + 2.0 * b1;
  params.max_depth_mm = params.min_depth_mm + 20.0 + 12.0 * b2;
  params.stereo_moire.depth = static_cast<DepthMode>(std::min((flags >> 3) & 3, 2));
  params.organized = !(flags & 32);
  params.stereo_moire.enforce_ordering = !(flags & 64);
  params.phase.depth = params.stereo_moire.depth;
  params.phase.enforce_ordering = params.stereo_moire.enforce_ordering;

  fuzz::expectOnlyLibraryErrors([&] {
    const auto rec = StereoReconstructor::create(phase ? phaseRig(flags & 4) : rig((flags & 1) | ((flags >> 1) & 2)), params);
    auto ws = rec->createWorkspace();
    pcl::PointCloud<pcl::PointXYZI> cloud, again;
    rec->reconstruct(frame, cloud, *ws);
    if (phase)
      fuzz::require(ws->stats().matched <= static_cast<std::size_t>(W) * H, "more points than pixels");
    else
      fuzz::require(ws->stats().matched <= ws->rightEdges().total(), "more points than right edges");
    if (rec->organized())
      fuzz::require(static_cast<int>(cloud.width) == rec->outputSize().width &&
                        static_cast<int>(cloud.height) == rec->outputSize().height,
                    "organized cloud not of the output size");
    for (const auto& p : cloud)
      fuzz::require(std::isnan(p.z) || (std::isfinite(p.x) && std::isfinite(p.y) && p.z > 0),
                    "a point that is neither NaN nor finite and in front of the camera");
    if (fuzz::verbose())
      std::fprintf(stderr, "fuzz: %s: %s; %zu points\n", rec->methodName().c_str(), rec->summary(*ws).c_str(),
                   static_cast<std::size_t>(ws->stats().matched));
    rec->reconstruct(frame, again, *ws);
    fuzz::require(sameCloud(cloud, again), "the same frame in the same workspace gave another cloud");
  });
  return 0;
}
