// Speed of the single-shot stripe reconstruction on one core, beside OpenCV's block matchers on
// the same 640x480 images in the same process. Run: ./build/bin/bench_reconstruction
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/random_scenes.h"

#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include <pcl/point_types.h>

using namespace moire_pcl;

namespace {

struct Fixture {
  SimulatedSetup setup = makePaperScene("paper-env2");
  StereoFrame frame;
  Fixture() {
    cv::setNumThreads(1);  // one core for everyone
    frame = VirtualRig(setup.rig, setup.scene, setup.imaging).render(0);
  }
};

const Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_EdgeDetection(benchmark::State& state) {
  const auto& f = fixture();
  StripeEdgeDetector det;
  StripeEdges edges;
  for (auto _ : state) {
    det.detect(f.frame.left[0], edges);
    benchmark::DoNotOptimize(edges.total());
  }
  state.SetItemsProcessed(state.iterations());
}

// Through the one interface (StereoReconstructor::create): the rig picks the method, so the
// cameras-only variant is the same rig without its projector.
void BM_StereoMoireMatch(benchmark::State& state) {
  const auto& f = fixture();
  const auto rec = StereoReconstructor::create(f.setup.rig);
  const auto ws = rec->createWorkspace();
  for (auto _ : state) {
    rec->compute(f.frame, *ws);
    benchmark::DoNotOptimize(ws->matches().size());
  }
  state.counters["points"] = static_cast<double>(ws->matches().size());
  state.SetItemsProcessed(state.iterations());
}

void BM_StripeStereoMatch(benchmark::State& state) {
  const auto& f = fixture();
  const auto rec = StereoReconstructor::create(camerasOnly(f.setup.rig));
  const auto ws = rec->createWorkspace();
  for (auto _ : state) {
    rec->compute(f.frame, *ws);
    benchmark::DoNotOptimize(ws->matches().size());
  }
  state.counters["points"] = static_cast<double>(ws->matches().size());
  state.SetItemsProcessed(state.iterations());
}

// An organized cloud rewritten every frame, as reconstruct() does (XYZ: 16 bytes a point, XYZI: 32).
template <typename PointT>
void BM_StereoMoireOrganizedCloud(benchmark::State& state) {
  const auto& f = fixture();
  const auto rec = StereoReconstructor::create(f.setup.rig);
  const auto ws = rec->createWorkspace();
  pcl::PointCloud<PointT> cloud;
  for (auto _ : state) {
    rec->reconstruct(f.frame, cloud, *ws);
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.SetItemsProcessed(state.iterations());
}

// What the grabber does with its pooled clouds: the organized XYZI cloud is refilled
// incrementally (the previous frame's points reset, the new ones written), not rewritten.
void BM_StereoMoireOrganizedCloudReused(benchmark::State& state) {
  const auto& f = fixture();
  const auto rec = StereoReconstructor::create(f.setup.rig);
  const auto ws = rec->createWorkspace();
  pcl::PointCloud<pcl::PointXYZI> cloud;
  std::vector<int> written;
  for (auto _ : state) {
    rec->compute(f.frame, *ws);
    updateOrganizedCloud(ws->matches(), rec->outputSize(), cloud, written);
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_StereoMoireUnorganizedCloud(benchmark::State& state) {
  const auto& f = fixture();
  StereoReconstructor::Params p;
  p.organized = false;
  const auto rec = StereoReconstructor::create(f.setup.rig, p);
  const auto ws = rec->createWorkspace();
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (auto _ : state) {
    rec->reconstruct(f.frame, cloud, *ws);
    benchmark::DoNotOptimize(cloud.points.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_OpenCV_StereoBM(benchmark::State& state) {
  const auto& f = fixture();
  auto bm = cv::StereoBM::create(static_cast<int>(state.range(0)), 15);
  cv::Mat disp;
  for (auto _ : state) {
    bm->compute(f.frame.left[0], f.frame.right[0], disp);
    benchmark::DoNotOptimize(disp.data);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_OpenCV_StereoSGBM(benchmark::State& state) {
  const auto& f = fixture();
  auto sgbm = cv::StereoSGBM::create(0, static_cast<int>(state.range(0)), 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 1,
                                     cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat disp;
  for (auto _ : state) {
    sgbm->compute(f.frame.left[0], f.frame.right[0], disp);
    benchmark::DoNotOptimize(disp.data);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK(BM_EdgeDetection)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StereoMoireMatch)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StripeStereoMatch)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_StereoMoireOrganizedCloud, pcl::PointXYZ)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_StereoMoireOrganizedCloud, pcl::PointXYZI)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StereoMoireOrganizedCloudReused)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StereoMoireUnorganizedCloud)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OpenCV_StereoBM)->Arg(64)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OpenCV_StereoSGBM)->Arg(64)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
