// The pcl::Grabber contract of StereoMoireGrabber and StereoMoireFileGrabber, and the frame
// sources (simulated with motion, recorded datasets, video files). No fixed sleeps: waits are on
// conditions with timeouts.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/io/dataset.h"
#include "moire_pcl/simulation/simulated_source.h"
#include "moire_pcl/grabber/stereo_moire_file_grabber.h"
#include "moire_pcl/grabber/stereo_moire_grabber.h"
#include "moire_pcl/io/video_capture_source.h"
#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/videoio.hpp>
#include <pcl/common/transforms.h>

#include <chrono>
#include <cmath>
#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

using namespace moire_pcl;
using namespace std::chrono_literals;

namespace {

// OpenCV's worker threads (TBB here) synchronise where ThreadSanitizer cannot see it, as TBB is
// not instrumented: scripts/sanitize.sh sets MOIRE_OPENCV_THREADS=1 so that OpenCV runs serially.
[[maybe_unused]] const bool opencv_threads_set = [] {
  if (const char* n = std::getenv("MOIRE_OPENCV_THREADS")) cv::setNumThreads(std::atoi(n));
  return true;
}();

// Frames from memory: fast, optionally endless (cycling), optionally failing at frame `fail_at`.
class MemorySource : public FrameSource {
 public:
  MemorySource(std::vector<StereoFrame> frames, StereoMoireRig rig, bool endless = false, bool recorded = true,
               long fail_at = -1)
      : frames_(std::move(frames)), rig_(std::move(rig)), endless_(endless), recorded_(recorded), fail_at_(fail_at) {}
  bool grab(StereoFrame& f) override {
    if (fail_at_ >= 0 && static_cast<long>(i_) == fail_at_) throw IoError("camera unplugged");
    if (!endless_ && i_ >= frames_.size()) return false;
    f = frames_[i_ % frames_.size()];
    f.seq = static_cast<std::uint32_t>(i_);
    f.stamp_us = 1000 * i_;
    ++i_;
    return true;
  }
  const StereoMoireRig& rig() const override { return rig_; }
  std::string name() const override { return "MemorySource"; }
  std::size_t size() const override { return endless_ ? 0 : frames_.size(); }
  bool rewind() override {
    i_ = 0;
    return true;
  }
  bool isRecorded() const override { return recorded_; }

 private:
  std::vector<StereoFrame> frames_;
  StereoMoireRig rig_;
  bool endless_, recorded_;
  long fail_at_;
  std::size_t i_ = 0;
};

std::shared_ptr<MemorySource> memorySource(std::size_t n, bool endless = false, bool recorded = true, long fail_at = -1) {
  const auto& a = test::rendered("paper-env1");
  const auto& b = test::rendered("paper-env2");
  std::vector<StereoFrame> frames;
  for (std::size_t i = 0; i < n; ++i) frames.push_back(i % 2 ? b.frame : a.frame);
  return std::make_shared<MemorySource>(frames, a.setup.rig, endless, recorded, fail_at);
}

// Counts callbacks and lets a test wait for a condition on them.
struct Counter {
  std::mutex m;
  std::condition_variable cv;
  std::size_t n = 0;
  std::vector<std::uint32_t> seqs;
  std::vector<std::string> errors;
  void hit(std::uint32_t seq) {
    std::lock_guard<std::mutex> l(m);
    ++n;
    seqs.push_back(seq);
    cv.notify_all();
  }
  void error(const std::string& e) {
    std::lock_guard<std::mutex> l(m);
    errors.push_back(e);
    cv.notify_all();
  }
  template <typename P>
  bool waitFor(P pred, std::chrono::milliseconds timeout = 20000ms) {
    std::unique_lock<std::mutex> l(m);
    return cv.wait_for(l, timeout, pred);
  }
};

bool waitUntilStopped(const pcl::Grabber& g, std::chrono::milliseconds timeout = 20000ms) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (g.isRunning() && std::chrono::steady_clock::now() < end) std::this_thread::yield();
  return !g.isRunning();
}

using G = StereoMoireGrabber;

// Runs a grabber until it stops on an error; the error as the typed signal gave it (once).
template <typename Grabber>
std::exception_ptr runUntilError(Grabber& g) {
  Counter errors;
  std::exception_ptr got;
  const boost::signals2::scoped_connection c =
      g.template connect<GrabberBase::sig_cb_moire_exception>([&](const std::exception_ptr& e) {
        got = e;
        errors.error("typed");
      });
  g.start();
  EXPECT_TRUE(errors.waitFor([&] { return !errors.errors.empty(); }));
  EXPECT_TRUE(waitUntilStopped(g));
  g.stop();
  EXPECT_EQ(errors.errors.size(), 1u);
  return got;
}

}  // namespace

TEST(StereoMoireGrabber, FollowsThePclGrabberInterface) {
  G g(memorySource(2));
  EXPECT_EQ(g.getName(), "StereoMoireGrabber");
  EXPECT_TRUE(g.providesCallback<G::sig_cb_moire_point_cloud>());
  EXPECT_TRUE(g.providesCallback<G::sig_cb_moire_point_cloud_i>());
  EXPECT_TRUE(g.providesCallback<G::sig_cb_moire_images>());
  EXPECT_TRUE(g.providesCallback<G::sig_cb_moire_point_cloud_images>());
  EXPECT_TRUE(g.providesCallback<G::sig_cb_moire_error>());
  EXPECT_FALSE(g.providesCallback<void(int)>());
  EXPECT_THROW(g.registerCallback<void(int)>(std::function<void(int)>([](int) {})), pcl::IOException);
  EXPECT_FALSE(g.isRunning());
  EXPECT_EQ(g.getFramesPerSecond(), 0.0f);
  EXPECT_THROW(G(nullptr), ParameterError);
}

TEST(StereoMoireGrabber, TriggerIsSynchronousAndCarriesTheHeader) {
  G g(memorySource(3));
  Counter c;
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr last;
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cloud) {
    last = cloud;
    c.hit(cloud->header.seq);
  });
  for (std::size_t i = 0; i < 3; ++i) {
    ASSERT_TRUE(g.trigger());
    EXPECT_EQ(c.n, i + 1) << "the slot ran before trigger() returned";
    EXPECT_EQ(last->header.seq, i);
    EXPECT_EQ(last->header.stamp, 1000 * i);
    EXPECT_EQ(last->header.frame_id, "moire_left");
    EXPECT_EQ(last->width, 640u);
  }
  EXPECT_FALSE(g.trigger());  // end of the stream
  EXPECT_EQ(g.getFramesPerSecond(), 0.0f);
  pcl::PointCloud<pcl::PointXYZI> cloud;
  EXPECT_FALSE(g.grabSingleCloud(cloud));
}

TEST(StereoMoireGrabber, CallbackCountEqualsFramesProducedOnEverySignal) {
  G g(memorySource(6));
  Counter xyz, xyzi, images, both;
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& c) { xyz.hit(c->header.seq); });
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) { xyzi.hit(c->header.seq); });
  g.connect<G::sig_cb_moire_images>([&](const G::FrameConstPtr& f) { images.hit(f->seq); });
  g.connect<G::sig_cb_moire_point_cloud_images>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c, const G::FrameConstPtr& f) {
    EXPECT_EQ(c->header.seq, f->seq);
    both.hit(f->seq);
  });
  g.start();
  ASSERT_TRUE(waitUntilStopped(g)) << "a finite source must end the run";
  g.stop();
  EXPECT_EQ(g.framesCaptured(), 6u);
  EXPECT_EQ(g.framesPublished(), 6u);
  EXPECT_EQ(g.getDroppedFrameCount(), 0u);  // recorded source: nothing dropped
  for (Counter* c : {&xyz, &xyzi, &images, &both}) {
    EXPECT_EQ(c->n, 6u);
    EXPECT_EQ(c->seqs, (std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5}));
  }
}

TEST(StereoMoireGrabber, StartStopHundredTimesWithSlotsConnected) {
  G g(memorySource(2, /*endless=*/true, /*recorded=*/false));
  Counter c;
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cl) { c.hit(cl->header.seq); });
  for (int i = 0; i < 100; ++i) {
    const std::size_t before = c.n;
    g.start();
    EXPECT_TRUE(g.isRunning());
    if (i % 10 == 0) ASSERT_TRUE(c.waitFor([&] { return c.n > before; })) << "no cloud on run " << i;
    g.stop();
    EXPECT_FALSE(g.isRunning());
  }
  EXPECT_GE(c.n, 10u);
}

TEST(StereoMoireGrabber, MeasuresFpsAndCountsDropsOfALiveSource) {
  G g(memorySource(2, true, /*recorded=*/false));
  Counter c;
  // A slow consumer: the live source keeps producing, the queue keeps the newest frames.
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cl) {
    std::this_thread::sleep_for(5ms);
    c.hit(cl->header.seq);
  });
  g.start();
  ASSERT_TRUE(c.waitFor([&] { return c.n >= 8; }));
  EXPECT_GT(g.getFramesPerSecond(), 1.0f);
  g.stop();
  EXPECT_EQ(g.getFramesPerSecond(), 0.0f);
  EXPECT_GT(g.getDroppedFrameCount(), 0u);
  // Every captured frame was either published, dropped, or still queued at stop (<= capacity + 1).
  EXPECT_LE(g.framesPublished() + g.getDroppedFrameCount(), g.framesCaptured());
  EXPECT_GE(g.framesPublished() + g.getDroppedFrameCount() + 3, g.framesCaptured());
}

TEST(StereoMoireGrabber, SourceThatThrowsEndsInTheErrorSignal) {
  G g(memorySource(5, false, true, /*fail_at=*/3));
  Counter clouds, errors;
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cl) { clouds.hit(cl->header.seq); });
  g.connect<G::sig_cb_moire_error>([&](const std::string& e) { errors.error(e); });
  std::size_t clouds_before_error = 99;
  g.connect<G::sig_cb_moire_error>([&](const std::string&) {
    std::lock_guard<std::mutex> l(clouds.m);
    clouds_before_error = clouds.n;
  });
  g.start();
  ASSERT_TRUE(errors.waitFor([&] { return !errors.errors.empty(); }));
  EXPECT_NE(errors.errors[0].find("camera unplugged"), std::string::npos) << errors.errors[0];
  ASSERT_TRUE(waitUntilStopped(g));
  g.stop();
  // The three frames captured before the failure were published first, then the error came,
  // once, on the same (reconstruction) thread.
  EXPECT_EQ(clouds.n, 3u);
  EXPECT_EQ(clouds_before_error, 3u);
  EXPECT_EQ(errors.errors.size(), 1u);
}

// An error slot that throws itself does not take the process down with it.
TEST(StereoMoireGrabber, AThrowingErrorSlotDoesNotTerminate) {
  G g(memorySource(3, false, true, /*fail_at=*/1));
  Counter errors;
  g.connect<G::sig_cb_moire_error>([&](const std::string& e) {
    errors.error(e);
    throw std::runtime_error("slot failed too");
  });
  g.start();
  ASSERT_TRUE(errors.waitFor([&] { return !errors.errors.empty(); }));
  ASSERT_TRUE(waitUntilStopped(g));
  g.stop();
  EXPECT_EQ(errors.errors.size(), 1u);
}

// A reconstruction error (here a frame with two images per camera) reaches the error signal too.
TEST(StereoMoireGrabber, ReconstructionErrorEndsInTheErrorSignal) {
  const auto& a = test::rendered("paper-env1");
  StereoFrame two = a.frame;
  two.left.push_back(a.frame.left[0]);
  two.right.push_back(a.frame.right[0]);
  G g(std::make_shared<MemorySource>(std::vector<StereoFrame>{a.frame, two, a.frame}, a.setup.rig));
  Counter clouds, errors;
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cl) { clouds.hit(cl->header.seq); });
  g.connect<G::sig_cb_moire_error>([&](const std::string& e) { errors.error(e); });
  g.start();
  ASSERT_TRUE(errors.waitFor([&] { return !errors.errors.empty(); }));
  EXPECT_NE(errors.errors[0].find("one image per camera"), std::string::npos) << errors.errors[0];
  ASSERT_TRUE(waitUntilStopped(g));
  g.stop();
  EXPECT_EQ(clouds.n, 1u);
}

// Clouds are pooled and refilled incrementally: what every slot receives must still equal a
// fresh reconstruction of its frame, point for point (NaN where there is none).
TEST(StereoMoireGrabber, ReusedCloudsEqualFreshReconstructions) {
  auto src = memorySource(8);  // env1, env2, env1, ...: the point sets differ frame to frame
  G g(src);
  const auto& a = test::rendered("paper-env1");
  const auto& b = test::rendered("paper-env2");
  const auto fresh = StereoReconstructor::create(a.setup.rig);
  std::vector<pcl::PointCloud<pcl::PointXYZI>> want(2);
  std::vector<pcl::PointCloud<pcl::PointXYZ>> want_xyz(2);
  for (int k = 0; k < 2; ++k) {
    const auto ws = fresh->createWorkspace();
    fresh->reconstruct(k ? b.frame : a.frame, want[k], *ws);
    fresh->reconstruct(k ? b.frame : a.frame, want_xyz[k], *ws);
  }
  auto same = [](const auto& got, const auto& ref) {
    if (got.size() != ref.size() || got.width != ref.width) return false;
    for (size_t i = 0; i < got.size(); ++i) {
      const bool f = std::isfinite(got[i].z);
      if (f != std::isfinite(ref[i].z)) return false;
      if (f && (got[i].x != ref[i].x || got[i].z != ref[i].z)) return false;
    }
    return true;
  };
  std::size_t good = 0, good_xyz = 0, seen = 0;
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr kept;  // one cloud a slot holds on to
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) {
    good += same(*c, want[c->header.seq % 2]);
    if (c->header.seq == 2) kept = c;
    ++seen;
  });
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& c) {
    good_xyz += same(*c, want_xyz[c->header.seq % 2]);
  });
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(g.trigger());
  EXPECT_EQ(seen, 8u);
  EXPECT_EQ(good, 8u);
  EXPECT_EQ(good_xyz, 8u);
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->header.seq, 2u) << "a cloud a slot still holds is never refilled";
  EXPECT_TRUE(same(*kept, want[0]));
}

// Two reconstruction workers: frames reconstructed side by side are still published in frame
// order, one slot call at a time, each cloud the frame's own; an error still ends the run.
TEST(StereoMoireGrabber, WorkersPublishInFrameOrderOneAtATime) {
  const auto& a = test::rendered("paper-env1");
  const auto& b = test::rendered("paper-env2");
  const auto fresh = StereoReconstructor::create(a.setup.rig);
  std::vector<std::size_t> want(2);
  for (int k = 0; k < 2; ++k) {
    const auto ws = fresh->createWorkspace();
    fresh->compute(k ? b.frame : a.frame, *ws);
    want[k] = ws->matches().size();
  }
  ASSERT_NE(want[0], want[1]);
  G::Params p;
  p.workers = 2;
  G g(memorySource(40), p);
  Counter count;
  std::atomic<int> inside{0}, overlap{0};
  std::size_t right = 0, images = 0;
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) {
    if (inside.fetch_add(1) != 0) ++overlap;
    std::size_t finite = 0;
    for (const auto& q : *c) finite += std::isfinite(q.z);
    right += finite == want[c->header.seq % 2];
    std::this_thread::sleep_for(200us);  // widen the window for an overlap
    inside.fetch_sub(1);
    count.hit(c->header.seq);
  });
  g.connect<G::sig_cb_moire_images>([&](const G::FrameConstPtr&) { ++images; });
  g.start();
  ASSERT_TRUE(count.waitFor([&] { return count.n == 40; }));
  EXPECT_TRUE(waitUntilStopped(g));
  g.stop();
  EXPECT_EQ(overlap.load(), 0);
  EXPECT_EQ(right, 40u);
  EXPECT_EQ(images, 40u);
  EXPECT_EQ(g.framesPublished(), 40u);
  for (std::uint32_t i = 0; i < 40; ++i) EXPECT_EQ(count.seqs[i], i);
  // A source that fails at frame 7: the frames before it are published, then the error.
  G f(memorySource(20, false, true, 7), p);
  Counter before;
  f.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) { before.hit(c->header.seq); });
  EXPECT_TRUE(runUntilError(f));
  EXPECT_EQ(before.n, 7u);
  // stop() from a slot at frame 10: nothing after it is published, though the other worker may
  // have reconstructed frame 11; start() again goes on with the next frames, in order.
  G h(memorySource(40), p);
  Counter seen;
  h.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) {
    seen.hit(c->header.seq);
    if (c->header.seq == 10) h.stop();
  });
  h.start();
  EXPECT_TRUE(waitUntilStopped(h));
  h.stop();
  ASSERT_EQ(seen.n, 11u);
  h.start();
  EXPECT_TRUE(waitUntilStopped(h));
  h.stop();
  ASSERT_GE(seen.n, 12u);
  for (std::size_t i = 1; i < seen.n; ++i) EXPECT_LT(seen.seqs[i - 1], seen.seqs[i]) << i;
  EXPECT_EQ(seen.seqs.back(), 39u);
  p.workers = 0;
  EXPECT_THROW(G(memorySource(1), p), ParameterError);
  p.workers = 9;
  EXPECT_THROW(G(memorySource(1), p), ParameterError);
}

// A rig file without a calibrated projector still gives clouds: cameras-only stripe stereo.
TEST(StereoMoireGrabber, CamerasOnlyRigUsesStripeStereo) {
  const auto& a = test::rendered("paper-env1");
  StereoMoireRig cams = a.setup.rig;
  cams.clearProjector();
  G g(std::make_shared<MemorySource>(std::vector<StereoFrame>{a.frame}, cams));
  EXPECT_NE(dynamic_cast<const StripeStereoReconstructor*>(&g.reconstructor()), nullptr);
  EXPECT_EQ(g.reconstructor().methodName(), "stripe stereo (eq. 4 depth)");
  std::size_t points = 0;
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& c) {
    for (const auto& p : *c) points += std::isfinite(p.z);
  });
  ASSERT_TRUE(g.trigger());
  EXPECT_GT(points, 1000u);
}

TEST(StereoMoireGrabber, TriggerFromItsOwnSlotIsAnErrorNotAHang) {
  G g(memorySource(3));
  int thrown = 0;
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&) {
    try {
      g.trigger();
    } catch (const StateError&) {
      ++thrown;
    }
  });
  ASSERT_TRUE(g.trigger());
  EXPECT_EQ(thrown, 1);
  ASSERT_TRUE(g.trigger());  // and the grabber still works
  EXPECT_EQ(thrown, 2);
}

TEST(StereoMoireGrabber, DestructorJoinsWhileRunningWithSlotsConnected) {
  Counter c;
  {
    G g(memorySource(2, true, false));
    g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cl) { c.hit(cl->header.seq); });
    g.start();
    ASSERT_TRUE(c.waitFor([&] { return c.n >= 2; }));
  }  // ~StereoMoireGrabber stops and joins here; a hang would time the test out
  SUCCEED();
}

TEST(StereoMoireGrabber, StopFromInsideACallbackDoesNotDeadlock) {
  G g(memorySource(2, true, false));
  Counter c;
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cl) {
    g.stop();
    c.hit(cl->header.seq);
  });
  g.start();
  ASSERT_TRUE(c.waitFor([&] { return c.n >= 1; }));
  ASSERT_TRUE(waitUntilStopped(g));
  g.stop();  // joins what is left
}

// stop() from a slot only asks the threads to end; start() right after it (from outside) must
// still start a new run rather than see "already running" and do nothing.
TEST(StereoMoireGrabber, StartAfterStopFromASlotRestarts) {
  G g(memorySource(2, true, false));
  Counter c;
  std::atomic<bool> stop_in_slot{true};
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cl) {
    if (stop_in_slot.exchange(false)) g.stop();
    c.hit(cl->header.seq);
  });
  g.start();
  ASSERT_TRUE(c.waitFor([&] { return c.n >= 1; }));
  g.start();  // may come before the threads have ended
  EXPECT_TRUE(g.isRunning());
  ASSERT_TRUE(c.waitFor([&] { return c.n >= 3; })) << "the second run produced nothing";
  g.stop();
  EXPECT_FALSE(g.isRunning());
}

// Every public entry point at once, from several threads: connect() and registerCallback()
// (pcl::Grabber's registration is not thread-safe: concurrent calls corrupted its containers),
// trigger() and start()/stop(). Slots of one grabber never run on two threads at once (trigger()
// used to test running_ before taking the lifecycle lock, so a concurrent start() published beside
// it).
TEST(StereoMoireGrabber, StormOfConnectTriggerStartStopFromManyThreads) {
  G g(memorySource(2, /*endless=*/true, /*recorded=*/false));
  std::atomic<int> inside{0}, overlaps{0};
  std::atomic<std::size_t> delivered{0};
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&) {
    if (inside.fetch_add(1) != 0) ++overlaps;
    std::this_thread::sleep_for(500us);  // widens the window in which a second publisher would overlap
    inside.fetch_sub(1);
    ++delivered;
  });
  std::atomic<bool> go{false};
  std::atomic<int> trigger_errors{0};
  std::atomic<std::size_t> triggered{0};  // trigger() calls that published (false while running)
  std::vector<std::thread> threads;
  for (int t = 0; t < 2; ++t)
    threads.emplace_back([&] {
      while (!go) std::this_thread::yield();
      for (int i = 0; i < 20000; ++i) {
        auto c = i % 2 ? g.connect<G::sig_cb_moire_images>([](const G::FrameConstPtr&) {})
                       : g.registerCallback<G::sig_cb_moire_error>(std::function<G::sig_cb_moire_error>([](const std::string&) {}));
        c.disconnect();
      }
    });
  threads.emplace_back([&] {
    while (!go) std::this_thread::yield();
    for (int i = 0; i < 300; ++i) {
      try {
        triggered += g.trigger();
      } catch (...) {
        ++trigger_errors;
      }
    }
  });
  threads.emplace_back([&] {
    while (!go) std::this_thread::yield();
    for (int i = 0; i < 40; ++i) {
      g.start();
      std::this_thread::sleep_for(2ms);  // lets the run publish beside a trigger() (not a timing assert)
      g.stop();
    }
  });
  go = true;
  for (auto& t : threads) t.join();
  g.stop();
  EXPECT_EQ(overlaps.load(), 0) << "slots ran on two threads at once";
  EXPECT_EQ(trigger_errors.load(), 0);
  // Every trigger() that published called the slot before returning (the runs add theirs). How
  // many found the grabber stopped depends on the scheduling (under ASan on a loaded machine,
  // possibly none), so after the storm one more must still publish.
  EXPECT_GE(delivered.load(), triggered.load());
  EXPECT_FALSE(g.isRunning());
  const std::size_t before = delivered.load();
  EXPECT_TRUE(g.trigger());
  EXPECT_EQ(delivered.load(), before + 1) << "the storm left the grabber unable to publish";
}

// trigger() used to test running_ before taking the lifecycle lock: a start() from another thread
// while a trigger() slot ran then published beside it. Now start() waits until trigger() returns.
TEST(StereoMoireGrabber, StartWaitsForATriggerInProgress) {
  G g(memorySource(2, true, false));
  const auto trigger_thread = std::this_thread::get_id();
  std::mutex m;
  std::condition_variable cv;
  bool run_published = false, run_published_during_trigger = false;
  std::thread starter;
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&) {
    std::unique_lock<std::mutex> l(m);
    if (std::this_thread::get_id() != trigger_thread) {  // a cloud of the run
      run_published = true;
      cv.notify_all();
      return;
    }
    starter = std::thread([&] { g.start(); });
    // A bounded wait for what must not happen: a cloud of the run while this slot runs.
    run_published_during_trigger = cv.wait_for(l, 1500ms, [&] { return run_published; });
  });
  ASSERT_TRUE(g.trigger());
  starter.join();
  EXPECT_FALSE(run_published_during_trigger) << "the run published while trigger() was publishing";
  {
    std::unique_lock<std::mutex> l(m);
    EXPECT_TRUE(cv.wait_for(l, 20s, [&] { return run_published; })) << "start() did not start after trigger()";
  }
  g.stop();
}

// Pooled clouds go back to the pool through their deleter: once no slot holds a cloud, a weak_ptr
// to it has expired (it used to lock the pool's cloud while a later frame was written into it),
// and the next frame reuses the released cloud's memory.
TEST(StereoMoireGrabber, WeakPointersToReleasedCloudsExpire) {
  G g(memorySource(4));
  using ConstCloud = pcl::PointCloud<pcl::PointXYZI>::ConstPtr;
  std::vector<std::weak_ptr<const pcl::PointCloud<pcl::PointXYZI>>> weak;
  std::vector<const void*> address;
  std::vector<std::uint32_t> locked;  // seqs seen through an old weak_ptr: must stay empty
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const ConstCloud& c) {
    for (auto& w : weak)
      if (auto s = w.lock()) locked.push_back(s->header.seq);
    weak.push_back(c);
    address.push_back(c.get());
  });
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(g.trigger());
  EXPECT_TRUE(locked.empty()) << "an old weak_ptr locked a cloud now holding frame " << locked.front();
  for (auto& w : weak) EXPECT_TRUE(w.expired());
  ASSERT_EQ(address.size(), 4u);
  EXPECT_EQ(address[1], address[0]) << "a released cloud is reused for the next frame";
}

// A cloud a slot keeps may outlive the grabber and its pool (the deleter then frees it).
TEST(StereoMoireGrabber, AKeptCloudOutlivesTheGrabber) {
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr kept;
  {
    G g(memorySource(2));
    g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) { kept = c; });
    ASSERT_TRUE(g.trigger());
    ASSERT_TRUE(g.trigger());
  }
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->header.seq, 1u);
  EXPECT_EQ(kept->width, 640u);
  kept.reset();  // the pool is gone: the deleter frees the cloud
}

// The error signal's typed twin: slots get the exception itself, the library's type intact.
TEST(StereoMoireGrabber, ExceptionSignalCarriesTheTypedException) {
  G g(memorySource(3, false, true, /*fail_at=*/1));
  std::string message;
  g.connect<G::sig_cb_moire_error>([&](const std::string& e) { message = e; });
  const std::exception_ptr got = runUntilError(g);
  ASSERT_TRUE(got);
  try {
    std::rethrow_exception(got);
  } catch (const IoError& e) {
    EXPECT_STREQ(e.what(), "camera unplugged");
  } catch (...) {
    ADD_FAILURE() << "not the source's IoError";
  }
  EXPECT_EQ(message, "MemorySource: camera unplugged");  // the string signal is unchanged
}

// A slot of trigger() runs while trigger() holds the lifecycle lock: start() from it is refused
// (it would publish beside the trigger), stop() from it has nothing to stop and returns.
TEST(StereoMoireGrabber, StartFromATriggerSlotIsAnErrorAndStopReturns) {
  G g(memorySource(3));
  int refused = 0;
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&) {
    g.stop();
    try {
      g.start();
    } catch (const StateError&) {
      ++refused;
    }
  });
  ASSERT_TRUE(g.trigger());
  EXPECT_EQ(refused, 1);
  EXPECT_FALSE(g.isRunning());
  pcl::PointCloud<pcl::PointXYZI> cloud;
  EXPECT_TRUE(g.grabSingleCloud(cloud));  // and the grabber still works
}

// Slots may connect more slots while the grabber runs (on its own thread): no deadlock, and the
// new slot sees later frames.
TEST(StereoMoireGrabber, ConnectFromASlotWhileRunning) {
  G g(memorySource(2, true, false));
  Counter later;
  std::atomic<bool> connected{false};
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&) {
    if (!connected.exchange(true))
      g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) { later.hit(c->header.seq); });
  });
  g.start();
  ASSERT_TRUE(later.waitFor([&] { return later.n >= 2; }));
  g.stop();
}

TEST(SimulatedSource, MovingRigFramesLandOnTheWorld) {
  const MappingDemo demo = makeMappingDemo(3);
  SimulatedSource::Params p;
  p.frames = 3;
  p.fps = 10;
  auto source = std::make_shared<SimulatedSource>(demo.rig, demo.world, demo.imaging, p);
  source->setRigPath(demo.path);
  G g(source);
  std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> clouds;
  g.connect<G::sig_cb_moire_point_cloud_i>([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) { clouds.push_back(c); });
  while (g.trigger()) {
  }
  ASSERT_EQ(clouds.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& c = *clouds[i];
    EXPECT_EQ(c.header.stamp, 100000u * i);  // 10 fps virtual clock
    // The sensor pose is the rig's path; with it the cloud lands on the world's surfaces.
    EXPECT_NEAR(c.sensor_origin_.x(), source->rigPose(i).translation().x() * 1e-3, 1e-6);
    Eigen::Affine3f T = Eigen::Translation3f(c.sensor_origin_.head<3>()) * c.sensor_orientation_;
    pcl::PointCloud<pcl::PointXYZI> world;
    pcl::transformPointCloud(c, world, T);
    double s2 = 0;
    std::size_t n = 0;
    for (const auto& q : world) {
      if (!std::isfinite(q.z)) continue;
      const double d = demo.world.distance(Eigen::Vector3d(q.x, q.y, q.z) * 1000.0);
      s2 += d * d;
      ++n;
    }
    EXPECT_GT(n, 2000u);
    EXPECT_LT(std::sqrt(s2 / n), 0.3) << "frame " << i;
  }
  // Moving objects move.
  SimulatedSource s2(demo.rig, demo.world, demo.imaging, p);
  s2.setObjectMotion("box_a", [](double t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation().x() = 100 * t;
    return T;
  });
  const Scene later = s2.worldAt(2);  // t = 0.2 s: box_a 20 mm to the right
  EXPECT_NEAR(later.distance(Eigen::Vector3d(-140, 40, 600)), 0.0, 1e-9);  // its old right face was at x = -160
  EXPECT_THROW(s2.setObjectMotion("nothing", nullptr), SceneError);
}

TEST(Dataset, WriteReadRoundTripAndErrors) {
  TempDir d;
  const auto& a = test::rendered("paper-env1");
  {
    DatasetWriter w(d.path(), a.setup.rig);
    StereoFrame f = a.frame;
    for (std::uint32_t i = 0; i < 3; ++i) {
      f.seq = i;
      f.stamp_us = 1700000000000000ull + 33333ull * i;
      f.sensor_origin = Eigen::Vector4f(0.01f * i, 0, 0, 1);
      w.write(f);
    }
  }
  ImageSequenceSource s(d.path());
  ASSERT_EQ(s.size(), 3u);
  EXPECT_TRUE(s.isRecorded());
  StereoFrame f;
  for (std::uint32_t i = 0; i < 3; ++i) {
    ASSERT_TRUE(s.grab(f));
    EXPECT_EQ(f.seq, i);
    EXPECT_EQ(f.stamp_us, 1700000000000000ull + 33333ull * i);
    EXPECT_NEAR(f.sensor_origin.x(), 0.01f * i, 1e-6);
    EXPECT_EQ(cv::norm(f.left[0], a.frame.left[0], cv::NORM_INF), 0.0);
  }
  EXPECT_FALSE(s.grab(f));
  EXPECT_THROW(s.load(3), IoError);
  EXPECT_THROW(ImageSequenceSource("/nonexistent"), IoError);
  std::filesystem::remove(s.path(s.entry(1).right[0]));
  EXPECT_THROW(s.load(1), ImageError);
}

TEST(StereoMoireFileGrabber, IndexedAccessEqualsWhatTheCallbackDelivered) {
  TempDir d;
  const auto& a = test::rendered("paper-env1");
  const auto& b = test::rendered("paper-env2");
  {
    DatasetWriter w(d.path(), a.setup.rig);
    StereoFrame f;
    for (std::uint32_t i = 0; i < 3; ++i) {
      f = i == 1 ? b.frame : a.frame;
      f.seq = i;
      f.stamp_us = 100 + 10 * i;
      w.write(f);
    }
  }
  using FG = StereoMoireFileGrabber<pcl::PointXYZI>;
  FG g(d.path());
  EXPECT_EQ(g.getName(), "StereoMoireFileGrabber");
  EXPECT_EQ(g.size(), 3u);
  EXPECT_EQ(g.numFrames(), 3u);
  EXPECT_TRUE(g.providesCallback<FG::sig_cb_moire_file_cloud>());
  EXPECT_TRUE(g.providesCallback<FG::sig_cb_moire_file_name>());
  std::vector<pcl::PointCloud<pcl::PointXYZI>::ConstPtr> got;
  std::vector<std::string> names;
  g.connect([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) { got.push_back(c); });
  g.registerCallback<FG::sig_cb_moire_file_name>(std::function<FG::sig_cb_moire_file_name>([&](const std::string& n) { names.push_back(n); }));
  // Trigger mode (fps = 0): synchronous, one frame per trigger() or start().
  EXPECT_TRUE(g.trigger());
  EXPECT_EQ(got.size(), 1u);
  g.start();
  EXPECT_EQ(got.size(), 2u);
  EXPECT_TRUE(g.trigger());
  EXPECT_FALSE(g.trigger());  // no repeat
  ASSERT_EQ(got.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto indexed = g[i];
    ASSERT_EQ(indexed->size(), got[i]->size());
    for (std::size_t k = 0; k < indexed->size(); ++k) {
      const float z0 = (*indexed)[k].z, z1 = (*got[i])[k].z;
      if (std::isfinite(z0)) EXPECT_EQ(z0, z1);
      else EXPECT_FALSE(std::isfinite(z1));
    }
    EXPECT_EQ(got[i]->header.stamp, 100u + 10 * i);
    EXPECT_EQ(g.getTimestampAtIndex(i), 100u + 10 * i);
    EXPECT_EQ(names[i], g.getLeftFileNameAtIndex(i));
  }
  EXPECT_THROW(g.at(3), pcl::IOException);
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  EXPECT_TRUE(g.getCloudAt(1, blob, origin, orientation));
  EXPECT_EQ(blob.width, 640u);
  EXPECT_FALSE(g.getCloudAt(5, blob, origin, orientation));
  g.rewind();
  EXPECT_TRUE(g.trigger());
  EXPECT_EQ(got.back()->header.stamp, 100u);
  // A slot may rewind (slots run without the grabber's lock held): no deadlock, and the next
  // trigger publishes the first frame again.
  {
    FG s(d.path());
    std::vector<std::uint64_t> stamps;
    s.connect([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) {
      stamps.push_back(c->header.stamp);
      if (stamps.size() == 2) s.rewind();
    });
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(s.trigger());
    EXPECT_EQ(stamps, (std::vector<std::uint64_t>{100, 110, 100}));
  }
  // Repeat and timed playback: all frames then the first again, then stop.
  FG r(d.path(), 200.0f, true);
  std::size_t n = 0;
  std::mutex m;
  std::condition_variable cv;
  r.connect([&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr&) {
    std::lock_guard<std::mutex> l(m);
    ++n;
    cv.notify_all();
  });
  EXPECT_TRUE(r.isRepeatOn());
  r.start();
  {
    std::lock_guard<std::mutex> l(m);  // n is the playback thread's
    EXPECT_TRUE(r.isRunning() || n >= 4);
  }
  {
    std::unique_lock<std::mutex> l(m);
    ASSERT_TRUE(cv.wait_for(l, 20s, [&] { return n >= 4; }));
  }
  EXPECT_GT(r.getFramesPerSecond(), 0.0f);
  r.stop();
  EXPECT_FALSE(r.isRunning());
  EXPECT_EQ(r.getFramesPerSecond(), 0.0f);
}

// Playback errors reach both error signals, the exception typed; operator[] is re-entrant with
// its pooled workspaces (concurrent calls give what one call alone gives).
TEST(StereoMoireFileGrabber, PlaybackErrorIsTypedAndIndexedAccessIsReentrant) {
  TempDir d;
  const auto& a = test::rendered("paper-env1");
  const auto& b = test::rendered("paper-env2");
  {
    DatasetWriter w(d.path(), a.setup.rig);
    StereoFrame f;
    for (std::uint32_t i = 0; i < 4; ++i) {
      f = i % 2 ? b.frame : a.frame;
      f.seq = i;
      w.write(f);
    }
  }
  using FG = StereoMoireFileGrabber<pcl::PointXYZ>;
  {
    FG g(d.path());
    const auto want0 = g[0], want1 = g[1];
    std::atomic<int> mismatches{0};
    std::vector<std::thread> threads;
    for (int t = 0; t < 3; ++t)
      threads.emplace_back([&, t] {
        for (int i = 0; i < 4; ++i) {
          const std::size_t k = (i + t) % 2;
          const auto c = g[k];
          const auto& want = k ? *want1 : *want0;
          for (std::size_t p = 0; p < c->size(); ++p) {
            const float z0 = (*c)[p].z, z1 = want[p].z;
            if (std::isfinite(z0) != std::isfinite(z1) || (std::isfinite(z0) && z0 != z1)) {
              ++mismatches;
              break;
            }
          }
        }
      });
    for (auto& th : threads) th.join();
    EXPECT_EQ(mismatches.load(), 0);
  }
  ImageSequenceSource probe(d.path());
  std::filesystem::remove(probe.path(probe.entry(2).left[0]));
  FG g(d.path(), 500.0f);
  std::size_t clouds = 0;
  std::vector<std::string> names;  // file names only: the error has a signal of its own
  g.connect([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&) { ++clouds; });
  g.connect<FG::sig_cb_moire_file_name>([&](const std::string& n) { names.push_back(n); });
  const std::exception_ptr got = runUntilError(g);
  EXPECT_EQ(clouds, 2u);
  EXPECT_EQ(names.size(), 2u);
  EXPECT_THROW(std::rethrow_exception(got), ImageError);
}

TEST(VideoCaptureSource, PairsTwoVideoFilesByFrameIndex) {
  TempDir d;
  const auto& a = test::rendered("paper-env2");
  const cv::Size size(640, 480);
  for (const char* side : {"left", "right"}) {
    cv::VideoWriter w(d.file(std::string(side) + ".avi"), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, size, false);
    ASSERT_TRUE(w.isOpened());
    w.set(cv::VIDEOWRITER_PROP_QUALITY, 100);
    for (int i = 0; i < 4; ++i) w.write(std::string(side) == "left" ? a.frame.left[0] : a.frame.right[0]);
  }
  auto src = std::make_shared<VideoCaptureSource>(d.file("left.avi"), d.file("right.avi"), a.setup.rig);
  EXPECT_TRUE(src->isRecorded());
  StereoFrame f;
  ASSERT_TRUE(src->grab(f));
  ASSERT_EQ(f.left[0].type(), CV_8UC1);
  // MJPEG is lossy: close to the rendered frame, not equal.
  EXPECT_LT(cv::norm(f.left[0], a.frame.left[0], cv::NORM_L1) / (640.0 * 480.0), 2.0);
  EXPECT_LT(cv::norm(f.right[0], a.frame.right[0], cv::NORM_L1) / (640.0 * 480.0), 2.0);
  // Through the grabber, every frame reconstructs.
  ASSERT_TRUE(src->rewind());
  G g(src);
  std::size_t clouds = 0, points = 0;
  g.connect<G::sig_cb_moire_point_cloud>([&](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& c) {
    ++clouds;
    for (const auto& p : *c) points += std::isfinite(p.z);
  });
  while (g.trigger()) {
  }
  EXPECT_EQ(clouds, 4u);
  EXPECT_GT(points, 4u * 4000u);
  // Clear errors for what cannot be opened or does not fit the rig.
  try {
    VideoCaptureSource bad(d.file("left.avi"), d.file("missing.avi"), a.setup.rig);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.avi"), std::string::npos) << e.what();
  }
  {
    cv::VideoWriter w(d.file("small.avi"), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(320, 240), false);
    w.write(a.frame.left[0](cv::Rect(0, 0, 320, 240)).clone());
  }
  VideoCaptureSource small(d.file("small.avi"), d.file("small.avi"), a.setup.rig);
  EXPECT_THROW(small.grab(f), ImageError);
}
