// Speed of the stripe reconstruction beside general stereo matchers on the same images, in the
// same process, one core (cv::setNumThreads(1); pin the process with `taskset -c 0`). Each
// benchmark reports, next to its time, how many of its correspondences are right by the virtual
// rig's ground truth (GroundTruthEvaluator::correspondenceOf, the judge the family uses):
// general matchers lock onto the wrong stripe on periodic patterns, so a time alone says little.
//
// Names are what a reader greps for: BM_<method>/<width>x<height>[/<fringe mm>].
//   ./build/bin/bench_reconstruction                       # all, one run each
//   bash scripts/benchmarks.sh                             # medians of 5, writes docs/benchmarks.md
// The *2Cores benchmarks and BM_Grabber are meant to run unpinned (the script does so).
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/fringe/stripe_edge_detector.h"
#include "moire_pcl/grabber/stereo_moire_grabber.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"
#include "moire_pcl/simulation/paper_scenes.h"
#include "moire_pcl/simulation/random_scenes.h"

#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include <pcl/point_types.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <utility>

using namespace moire_pcl;

namespace {

// Environment 2 of the seed paper (box 140 mm before the reference plane) at a given size; the
// focal length scales with the width so that the field of view, and so the stripe count, stays.
struct Scene {
  SimulatedSetup setup;
  StereoFrame frame;          // as the cameras give it
  cv::Mat left_rect, right_rect;  // rectified, for the general matchers
  std::unique_ptr<VirtualRig> vr;
  StereoRectification rect;
  std::unique_ptr<GroundTruthEvaluator> truth;
};

// steps > 0: the sinusoid form (N-step phase shifting) of the same scene.
const Scene& scene(int width, int height, double fringe_mm = 70.0, int steps = 0) {
  static std::map<std::tuple<int, int, double, int>, std::unique_ptr<Scene>> cache;
  static std::mutex m;
  std::lock_guard<std::mutex> lock(m);
  auto& s = cache[{width, height, fringe_mm, steps}];
  if (s) return *s;
  cv::setNumThreads(1);  // one core for everyone
  s = std::make_unique<Scene>();
  PaperSceneParams p;
  p.rig.image_width = width;
  p.rig.image_height = height;
  p.rig.focal_px = 800.0 * width / 640.0;
  p.rig.fringe_width_mm = fringe_mm;
  if (steps > 0) {
    p.rig.pattern = PatternType::Sinusoid;
    p.rig.steps = steps;
  }
  s->setup = makePaperScene("paper-env2", p);
  s->vr = std::make_unique<VirtualRig>(s->setup.rig, s->setup.scene, s->setup.imaging);
  s->frame = s->vr->render(0);
  const auto rec = StereoReconstructor::create(s->setup.rig);
  s->rect = rec->rectification();
  s->rect.rectifyLeft(s->frame.left[0], s->left_rect);
  s->rect.rectifyRight(s->frame.right[0], s->right_rect);
  s->truth = std::make_unique<GroundTruthEvaluator>(*s->vr, s->rect);
  return *s;
}

// Share of correspondences the ground truth confirms, and how many were judged.
void reportAccuracy(benchmark::State& state, const Scene& s, const std::vector<EdgeMatch>& matches) {
  size_t right = 0;
  for (const EdgeMatch& m : matches) right += !s.truth->correspondenceOf(m).wrong;
  state.counters["points"] = static_cast<double>(matches.size());
  state.counters["correct"] = matches.empty() ? 0.0 : static_cast<double>(right) / matches.size();
}

// A dense disparity map (left image, x_right = x_left - d) as correspondences, every 4th pixel
// of every 4th row: what the truth judges.
std::vector<EdgeMatch> sampledMatches(const cv::Mat& disparity_px) {
  std::vector<EdgeMatch> out;
  for (int v = 0; v < disparity_px.rows; v += 4)
    for (int u = 0; u < disparity_px.cols; u += 4) {
      const float d = disparity_px.at<float>(v, u);
      if (!(d > 0)) continue;
      EdgeMatch m;
      m.row = v;
      m.x_left = static_cast<float>(u);
      m.x_right = static_cast<float>(u) - d;
      out.push_back(m);
    }
  return out;
}

void setLabel(benchmark::State& state, const Scene& s) {
  state.SetLabel(std::to_string(s.frame.left[0].cols) + "x" + std::to_string(s.frame.left[0].rows));
}

// The memory floor: reading both input images once.
void BM_ReadImages(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const cv::Mat* im : {&s.frame.left[0], &s.frame.right[0]}) {
      const cv::Mat& m = *im;
      for (int v = 0; v < m.rows; ++v) {
        const std::uint8_t* p = m.ptr<std::uint8_t>(v);
        for (size_t k = 0; k < m.cols * m.elemSize(); ++k) sum += p[k];
      }
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetBytesProcessed(state.iterations() * 2 * s.frame.left[0].total() * s.frame.left[0].elemSize());
}

void BM_EdgeDetection(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  StripeEdgeDetector det;
  StripeEdges edges;
  for (auto _ : state) {
    det.detect(s.frame.left[0], edges);
    benchmark::DoNotOptimize(edges.total());
  }
  state.counters["edges"] = static_cast<double>(edges.total());
}

// Frame in memory -> organized XYZI cloud, through the one interface (StereoReconstructor::create
// picks the method from the rig; cameras-only is the same rig without its projector model).
void runStripes(benchmark::State& state, const Scene& s, const StereoMoireRig& rig) {
  const auto rec = StereoReconstructor::create(rig);
  const auto ws = rec->createWorkspace();
  pcl::PointCloud<pcl::PointXYZI> cloud;
  // The first frame sizes the workspace and the cloud (at 1280x1024 ~0.5 s of page faults);
  // every later frame reuses them, as the grabbers do.
  rec->reconstruct(s.frame, cloud, *ws);
  for (auto _ : state) {
    rec->reconstruct(s.frame, cloud, *ws);
    benchmark::DoNotOptimize(cloud.points.data());
  }
  reportAccuracy(state, s, ws->matches());
  setLabel(state, s);
}

void BM_Stripes(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  runStripes(state, s, s.setup.rig);
}

void BM_StripesCamerasOnly(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  runStripes(state, s, camerasOnly(s.setup.rig));
}

// Rows split across two cores (cv::parallel_for_ inside): run this one unpinned.
void BM_Stripes2Cores(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  cv::setNumThreads(2);
  runStripes(state, s, s.setup.rig);
  cv::setNumThreads(1);
}

// Time against stripe count: the same 640x480 view with fringes 35, 70 and 140 mm wide.
void BM_StripesFringe(benchmark::State& state, int fringe_mm) {
  const Scene& s = scene(640, 480, fringe_mm);
  runStripes(state, s, s.setup.rig);
}

// Dense: N phase-shift images per camera -> organized XYZI cloud, a point per pixel. The paper's
// environment 2 with 20 mm fringes (22 periods across the view), working range 350-900 mm (the
// box and the plane with room to spare). Accuracy: wrong fringe orders and RMS against the truth.
void BM_PhaseShift(benchmark::State& state, int w, int h, int steps) {
  const Scene& s = scene(w, h, 20.0, steps);
  StereoReconstructor::Params p;
  p.min_depth_mm = 350;
  p.max_depth_mm = 900;
  const auto rec = StereoReconstructor::create(s.setup.rig, p);
  const auto ws = rec->createWorkspace();
  pcl::PointCloud<pcl::PointXYZI> cloud;
  rec->reconstruct(s.frame, cloud, *ws);  // sizes the workspace (see runStripes)
  for (auto _ : state) {
    rec->reconstruct(s.frame, cloud, *ws);
    benchmark::DoNotOptimize(cloud.points.data());
  }
  const DenseReport r = s.truth->evaluateDense(ws->matches());
  state.counters["points"] = static_cast<double>(r.points);
  state.counters["correct"] = r.points ? 1.0 - r.wrongOrderRatio() : 0.0;
  state.counters["rms_mm"] = r.rms_mm;
  setLabel(state, s);
}

// PCL's pcl::BlockBasedStereoMatching is not a peer here: in Debian's PCL 1.13 its compute()
// dies with SIGSEGV inside libpcl_stereo on this 640x480 8-bit pair (radius 7, 64 disparities).

// OpenCV's matchers on the rectified pair, 64 disparities (paper-env2 spans 19-25 px at 640x480;
// scaled with the width).
int disparities(const Scene& s) { return 64 * ((s.left_rect.cols + 639) / 640); }

void BM_OpenCV_StereoBM(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  auto bm = cv::StereoBM::create(disparities(s), 15);
  cv::Mat disp;
  for (auto _ : state) {
    bm->compute(s.left_rect, s.right_rect, disp);
    benchmark::DoNotOptimize(disp.data);
  }
  cv::Mat d;
  disp.convertTo(d, CV_32F, 1.0 / 16);
  reportAccuracy(state, s, sampledMatches(d));
  setLabel(state, s);
}

void BM_OpenCV_StereoSGBM(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  auto sgbm = cv::StereoSGBM::create(0, disparities(s), 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 1,
                                     cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat disp;
  for (auto _ : state) {
    sgbm->compute(s.left_rect, s.right_rect, disp);
    benchmark::DoNotOptimize(disp.data);
  }
  cv::Mat d;
  disp.convertTo(d, CV_32F, 1.0 / 16);
  reportAccuracy(state, s, sampledMatches(d));
  setLabel(state, s);
}


// The grabber end to end: frames from memory (a recorded source: none dropped, the capture thread
// waits for the reconstruction) -> clouds delivered to a slot. Latency: from the source handing
// out a frame to the slot receiving its cloud, after the first frames (warm_up_max_ms: their
// worst). Run unpinned (capture and reconstruction threads).
class MemorySource : public FrameSource {
 public:
  MemorySource(const Scene& s, std::size_t frames) : s_(s), frames_(frames), handed_(frames) {}
  bool grab(StereoFrame& frame) override {
    if (next_ >= frames_) return false;
    frame.left = s_.frame.left;  // shares the pixels, as a driver's buffer would
    frame.right = s_.frame.right;
    frame.seq = static_cast<std::uint32_t>(next_);
    handed_[next_++] = std::chrono::steady_clock::now();
    return true;
  }
  const StereoMoireRig& rig() const override { return s_.setup.rig; }
  std::string name() const override { return "memory"; }
  std::size_t size() const override { return frames_; }
  bool isRecorded() const override { return true; }
  std::chrono::steady_clock::time_point handed(std::uint32_t seq) const { return handed_[seq]; }

 private:
  const Scene& s_;
  std::size_t frames_, next_ = 0;
  std::vector<std::chrono::steady_clock::time_point> handed_;
};

void BM_Grabber(benchmark::State& state, int w, int h, int workers) {
  const Scene& s = scene(w, h);
  constexpr std::size_t kFrames = 300, kWarmUp = 10;
  std::vector<double> latency_ms, warm_up_ms;
  double clouds = 0, seconds = 0, dropped = 0;
  for (auto _ : state) {
    auto source = std::make_shared<MemorySource>(s, kFrames);
    StereoMoireGrabber::Params gp;
    gp.workers = static_cast<std::size_t>(workers);
    StereoMoireGrabber grabber(source, gp);
    std::mutex m;
    std::condition_variable done;
    std::size_t n = 0;
    std::vector<double> lat;
    lat.reserve(kFrames);
    grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud_i>(
        [&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) {
          const auto now = std::chrono::steady_clock::now();
          std::lock_guard<std::mutex> lock(m);
          lat.push_back(std::chrono::duration<double, std::milli>(now - source->handed(c->header.seq)).count());
          if (++n == kFrames) done.notify_one();
        });
    const auto t0 = std::chrono::steady_clock::now();
    grabber.start();
    {
      std::unique_lock<std::mutex> lock(m);
      done.wait_for(lock, std::chrono::seconds(60), [&] { return n == kFrames; });
    }
    const auto t1 = std::chrono::steady_clock::now();
    grabber.stop();
    clouds += static_cast<double>(n);
    seconds += std::chrono::duration<double>(t1 - t0).count();
    dropped += static_cast<double>(grabber.getDroppedFrameCount());
    // Steady state: the first kWarmUp frames (workspaces and cloud pools allocating, the thread
    // pool starting) are reported apart, as the worst of them.
    for (std::size_t i = 0; i < lat.size(); ++i)
      (i < kWarmUp ? warm_up_ms : latency_ms).push_back(lat[i]);
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  auto q = [&](double f) { return latency_ms.empty() ? 0.0 : latency_ms[static_cast<size_t>(f * (latency_ms.size() - 1))]; };
  state.counters["clouds_per_s"] = clouds / seconds;
  state.counters["latency_p50_ms"] = q(0.5);
  state.counters["latency_p99_ms"] = q(0.99);
  state.counters["warm_up_max_ms"] = warm_up_ms.empty() ? 0.0 : *std::max_element(warm_up_ms.begin(), warm_up_ms.end());
  state.counters["dropped"] = dropped;
  setLabel(state, s);
}

// The virtual rig rendering one stereo frame of a static scene: after the first frame only the
// noise is drawn (VirtualRig caches the noise-free images).
void BM_VirtualRigRender(benchmark::State& state, int w, int h) {
  const Scene& s = scene(w, h);
  std::uint64_t k = 1;
  for (auto _ : state) benchmark::DoNotOptimize(s.vr->render(k++).left[0].data);
}

// A moving rig: every pose is a new scene for the renderer (rays, shadows, shading, blur); with
// full supersampling, and adaptive (ImagingParams::adaptive_tolerance_gl 0.25, as the mapping
// demo renders).
void BM_VirtualRigRenderMoving(benchmark::State& state, int w, int h, double tolerance_gl, int threads) {
  const Scene& s = scene(w, h);
  ImagingParams imaging = s.setup.imaging;
  imaging.adaptive_tolerance_gl = tolerance_gl;
  std::uint64_t k = 1;
  cv::setNumThreads(threads);
  for (auto _ : state)
    benchmark::DoNotOptimize(VirtualRig(s.setup.rig, s.setup.scene, imaging).render(k++).left[0].data);
  cv::setNumThreads(1);
}

}  // namespace

int main(int argc, char** argv) {
  using benchmark::RegisterBenchmark;
  const std::pair<int, int> sizes[] = {{640, 480}, {1280, 1024}};
  for (auto [w, h] : sizes) {
    const std::string r = "/" + std::to_string(w) + "x" + std::to_string(h);
    RegisterBenchmark(("BM_ReadImages" + r).c_str(), BM_ReadImages, w, h)->Unit(benchmark::kMicrosecond);
    RegisterBenchmark(("BM_EdgeDetection" + r).c_str(), BM_EdgeDetection, w, h)->Unit(benchmark::kMicrosecond);
    RegisterBenchmark(("BM_Stripes" + r).c_str(), BM_Stripes, w, h)->Unit(benchmark::kMicrosecond);
    RegisterBenchmark(("BM_StripesCamerasOnly" + r).c_str(), BM_StripesCamerasOnly, w, h)
        ->Unit(benchmark::kMicrosecond);
  }
  for (int steps : {3, 4})
    for (auto [w, h] : {std::pair{640, 480}, std::pair{1280, 1024}}) {
      const std::string name = "BM_PhaseShift" + std::to_string(steps) + "/" + std::to_string(w) + "x" + std::to_string(h);
      RegisterBenchmark(name.c_str(), BM_PhaseShift, w, h, steps)->Unit(benchmark::kMillisecond);
    }
  RegisterBenchmark("BM_Stripes2Cores/640x480", BM_Stripes2Cores, 640, 480)->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("BM_Grabber/640x480", BM_Grabber, 640, 480, 1)->Unit(benchmark::kMillisecond)->Iterations(1);
  // Two reconstruction workers (StereoMoireGrabber::Params::workers): frames side by side.
  RegisterBenchmark("BM_Grabber2Workers/640x480", BM_Grabber, 640, 480, 2)->Unit(benchmark::kMillisecond)->Iterations(1);
  for (int mm : {35, 70, 140})
    RegisterBenchmark(("BM_StripesFringe/640x480/" + std::to_string(mm) + "mm").c_str(), BM_StripesFringe, mm)
        ->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("BM_OpenCV_StereoBM/640x480", BM_OpenCV_StereoBM, 640, 480)->Unit(benchmark::kMicrosecond);
  RegisterBenchmark("BM_OpenCV_StereoSGBM/640x480", BM_OpenCV_StereoSGBM, 640, 480)->Unit(benchmark::kMillisecond);
  RegisterBenchmark("BM_VirtualRigRender/640x480", BM_VirtualRigRender, 640, 480)->Unit(benchmark::kMillisecond);
  RegisterBenchmark("BM_VirtualRigRenderMoving/640x480", BM_VirtualRigRenderMoving, 640, 480, 0.0, 1)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(3);
  RegisterBenchmark("BM_VirtualRigRenderMovingAdaptive/640x480", BM_VirtualRigRenderMoving, 640, 480, 0.25, 1)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5);
  // Issue 12's live-rig target is for two cores: rows in parallel (run unpinned).
  RegisterBenchmark("BM_VirtualRigRenderMovingAdaptive2Cores/640x480", BM_VirtualRigRenderMoving, 640, 480, 0.25, 2)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
