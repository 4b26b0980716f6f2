// moire_grab: any frame source through the grabber to a PCD sequence (and/or a recorded
// dataset, and/or a ROS 1 bag when built with ROS), with a progress line and the measured rate at
// the end.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/io/dataset.h"
#include "moire_pcl/io/image_io.h"
#include "moire_pcl/simulation/simulated_source.h"
#include "moire_pcl/grabber/stereo_moire_grabber.h"
#include "moire_pcl/io/video_capture_source.h"
#include "moire_pcl/simulation/paper_scenes.h"
#ifdef MOIRE_PCL_HAVE_ROS
#include "moire_pcl/ros/ros1_bag_writer.h"
#endif

#include "option_checks.h"

#include <boost/program_options.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

namespace po = boost::program_options;
namespace fs = std::filesystem;
using namespace moire_pcl;

namespace {

struct Options {
  std::string simulate, dataset, video, rig, out_dir, record, rosbag, point_type = "xyzi";
  std::string rosbag_compression = "lz4", rosbag_world_frame;
  bool rosbag_no_images = false, rosbag_restamp = false;
  bool mapping_demo = false, quiet = false;
  long long frames = 0;  // signed: see option_checks.h
  long long workers = 1;
  double fps = 0;
  double min_depth = 150, max_depth = 3000, gamma = 0;
  std::string pattern = "stripes";
  PaperSceneParams scene;
};

FrameSource::Ptr makeSource(const Options& o) {
  const int kinds = !o.simulate.empty() + o.mapping_demo + !o.dataset.empty() + !o.video.empty();
  if (kinds != 1) throw ParameterError("give exactly one source: --simulate SCENE, --mapping-demo, --dataset DIR or --video L,R");
  SimulatedSource::Params sp;
  sp.frames = o.frames ? static_cast<std::size_t>(o.frames) : 10;  // simulated sources are endless otherwise
  if (o.fps > 0) sp.fps = o.fps;
  // A bag's stamps are times (ROS reads 0 as "no time"): simulated frames start now.
  if (!o.rosbag.empty())
    sp.start_stamp_us = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
  if (!o.simulate.empty()) {
    PaperSceneParams scene = o.scene;
    scene.rig.pattern = patternTypeFromString(o.pattern);
    const SimulatedSetup s = makePaperScene(o.simulate, scene);
    return std::make_shared<SimulatedSource>(s.rig, s.scene, s.imaging, sp);
  }
  if (o.mapping_demo) {
    const MappingDemo d = makeMappingDemo(sp.frames);
    auto src = std::make_shared<SimulatedSource>(d.rig, d.world, d.imaging, sp);
    src->setRigPath(d.path);
    return src;
  }
  if (!o.dataset.empty()) return std::make_shared<ImageSequenceSource>(o.dataset);
  const auto lr = splitList(o.video);
  if (lr.size() != 2) throw ParameterError("--video takes two inputs: LEFT,RIGHT (device indices or video files)");
  if (o.rig.empty()) throw ParameterError("--video needs --rig RIG.yml");
  return std::make_shared<VideoCaptureSource>(lr[0], lr[1], StereoMoireRig::load(o.rig));
}

int run(const Options& o) {
  if (o.point_type != "xyz" && o.point_type != "xyzi") throw ParameterError("--point-type must be 'xyz' or 'xyzi'");
  if (o.out_dir.empty() && o.record.empty() && o.rosbag.empty())
    throw ParameterError("nothing to write: give --out-dir DIR, --record DIR and/or --rosbag FILE.bag");
#ifndef MOIRE_PCL_HAVE_ROS
  if (!o.rosbag.empty())
    throw ParameterError("--rosbag: this moire_grab was built without ROS 1 (install the ROS packages and configure with "
                         "-DMOIRE_PCL_WITH_ROS=ON; docs/ros.md)");
#endif
  if (!o.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(o.out_dir, ec);
    if (ec || !fs::is_directory(o.out_dir)) throw IoError("cannot create output folder '" + o.out_dir + "'");
  }
  FrameSource::Ptr inner = makeSource(o);
  // Simulated frames count themselves; others are limited here. --fps paces recorded sources.
  const bool simulated = !o.simulate.empty() || o.mapping_demo;
  auto source = std::make_shared<ThrottledSource>(inner, simulated ? 0 : static_cast<std::size_t>(o.frames), simulated ? 0.0 : o.fps);
  std::unique_ptr<DatasetWriter> writer;
  if (!o.record.empty()) writer = std::make_unique<DatasetWriter>(o.record, source->rig());
#ifdef MOIRE_PCL_HAVE_ROS
  // Opened before the run (a bad path fails before any work); renamed into place only after it.
  std::unique_ptr<ros1::BagWriter> bag;
  if (!o.rosbag.empty()) {
    ros1::BagWriter::Params bp;
    bp.intensity = o.point_type == "xyzi";
    bp.images = !o.rosbag_no_images;
    bp.compression = o.rosbag_compression;
    bp.frames.world = o.rosbag_world_frame;
    bp.restamp = o.rosbag_restamp;
    bag = std::make_unique<ros1::BagWriter>(o.rosbag, source->rig(), bp);
  }
#endif

  StereoMoireGrabber::Params gp;
  gp.reconstruction.min_depth_mm = o.min_depth;
  gp.reconstruction.max_depth_mm = o.max_depth;
  gp.reconstruction.phase.decoder.gamma = o.gamma;
  gp.drop = StereoMoireGrabber::Params::Drop::Never;  // a recording run keeps every frame
  gp.workers = static_cast<std::size_t>(o.workers);
  StereoMoireGrabber grabber(source, gp);
  std::mutex m;
  std::string error;
  std::size_t written = 0, points = 0;
  const std::size_t total = source->size();
  const auto t0 = std::chrono::steady_clock::now();
  auto progress = [&](std::uint32_t seq, std::size_t n) {
    if (o.quiet) return;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "frame " << (seq + 1);
    if (total) std::cout << "/" << total;
    std::cout << ": " << n << " points, " << std::fixed << std::setprecision(1) << (written / std::max(s, 1e-9)) << " fps"
              << std::endl;
  };
  // One delivered cloud: its finite points counted, the progress line printed.
  auto count = [&](const auto& cloud) {
    std::size_t n = 0;
    for (const auto& p : cloud) n += std::isfinite(p.z);
    std::lock_guard<std::mutex> l(m);
    ++written;
    points += n;
    progress(cloud.header.seq, n);
  };
  auto pcdName = [&](std::uint32_t seq) {
    std::ostringstream s;
    s << "cloud_" << std::setw(6) << std::setfill('0') << seq << ".pcd";
    return (fs::path(o.out_dir) / s.str()).string();
  };
  if (writer)
    grabber.connect<StereoMoireGrabber::sig_cb_moire_images>([&](const StereoMoireGrabber::FrameConstPtr& f) { writer->write(*f); });
#ifdef MOIRE_PCL_HAVE_ROS
  if (bag) {
    grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud_images>(
        [&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c, const StereoMoireGrabber::FrameConstPtr& f) {
          bag->write(*c, *f);
          if (o.out_dir.empty()) count(*c);  // else the PCD slot counts the frame
        });
  }
  const bool counted = bool(bag);
#else
  const bool counted = false;
#endif
  if (!o.out_dir.empty()) {
    // Either point type; the slots hold a copy (this block ends before the grabber runs).
    auto save = [&](const auto& c) {
      savePCDAtomic(pcdName(c->header.seq), *c);
      count(*c);
    };
    if (o.point_type == "xyzi")
      grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud_i>(
          [save](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c) { save(c); });
    else
      grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud>(
          [save](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& c) { save(c); });
  } else if (!counted) {
    grabber.connect<StereoMoireGrabber::sig_cb_moire_images>([&](const StereoMoireGrabber::FrameConstPtr& f) {
      std::lock_guard<std::mutex> l(m);
      ++written;
      progress(f->seq, 0);
    });
  }
  grabber.connect<StereoMoireGrabber::sig_cb_moire_error>([&](const std::string& e) {
    std::lock_guard<std::mutex> l(m);
    error = e;
  });
  grabber.start();
  while (grabber.isRunning()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  grabber.stop();
  if (writer) writer->close();
  if (!error.empty()) throw Error(error);  // a bag not closed is removed
#ifdef MOIRE_PCL_HAVE_ROS
  if (bag && grabber.framesPublished() > 0) bag->close();
#endif
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!o.quiet)
    std::cout << grabber.framesPublished() << " frames in " << std::fixed << std::setprecision(2) << secs << " s: "
              << std::setprecision(1) << grabber.framesPublished() / std::max(secs, 1e-9) << " fps measured, "
              << grabber.getDroppedFrameCount() << " dropped" << (o.out_dir.empty() ? "" : ", clouds in " + o.out_dir)
              << (o.record.empty() ? "" : ", dataset in " + o.record) << (o.rosbag.empty() ? "" : ", bag " + o.rosbag)
              << std::endl;
  return grabber.framesPublished() > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  po::options_description opts("moire_grab options");
  opts.add_options()
      ("help,h", "print this help")
      ("simulate", po::value(&o.simulate), "built-in virtual scene (see moire_scan --help)")
      ("mapping-demo", po::bool_switch(&o.mapping_demo), "the virtual rig sliding past a few objects")
      ("dataset", po::value(&o.dataset), "recorded dataset folder (dataset.yml, rig.yml, images)")
      ("video", po::value(&o.video), "two video inputs LEFT,RIGHT: device indices or video files")
      ("rig", po::value(&o.rig), "rig file (for --video)")
      ("frames", po::value(&o.frames)->default_value(0)->notifier(moire_cli::atLeast<long long>("frames", 0)), "frames to grab (0 = all; 10 for simulated sources)")
      ("workers", po::value(&o.workers)->default_value(o.workers)->notifier(moire_cli::between<long long>("workers", 1, 8)), "reconstruction threads (1-8): frames reconstructed side by side, published in order")
      ("fps", po::value(&o.fps)->default_value(0)->notifier(moire_cli::atLeast("fps", 0.0)), "virtual clock of simulated sources / playback pace of recorded ones (0 = as fast as possible)")
      ("out-dir", po::value(&o.out_dir), "write cloud_NNNNNN.pcd here")
      ("record", po::value(&o.record), "record the frames as a dataset folder")
      ("rosbag", po::value(&o.rosbag), "write a ROS 1 bag: clouds (metres), images, camera infos, the rig on /tf_static (needs a build with ROS; docs/ros.md)")
      ("rosbag-compression", po::value(&o.rosbag_compression)->default_value(o.rosbag_compression), "--rosbag: none | lz4 | bz2")
      ("rosbag-no-images", po::bool_switch(&o.rosbag_no_images), "--rosbag: clouds and /tf_static only")
      ("rosbag-restamp", po::bool_switch(&o.rosbag_restamp), "--rosbag: shift the stamps so that the first frame is now (recordings stamped from 0)")
      ("rosbag-world-frame", po::value(&o.rosbag_world_frame), "--rosbag: also each frame's sensor pose on /tf, as this frame -> the left camera (moving rigs: --mapping-demo)")
      ("point-type", po::value(&o.point_type)->default_value(o.point_type), "xyz | xyzi")
      ("pattern", po::value(&o.pattern)->default_value(o.pattern), "--simulate: stripes | sinusoid (phase shifting, --steps images a frame)")
      ("steps", po::value(&o.scene.rig.steps)->default_value(o.scene.rig.steps)->notifier(moire_cli::atLeast<int>("steps", 3)), "--simulate: phase steps N")
      ("fringe-width", po::value(&o.scene.rig.fringe_width_mm)->default_value(o.scene.rig.fringe_width_mm)->notifier(moire_cli::atLeast("fringe-width", 1.0)), "--simulate: fringe period on the reference plane, mm")
      ("gamma", po::value(&o.gamma)->default_value(o.gamma), "phase shifting: projector gamma to correct (0 = measure it, needs 4+ steps; 1 = linear)")
      ("projector-gamma", po::value(&o.scene.imaging.projector_gamma)->default_value(o.scene.imaging.projector_gamma), "--simulate: projector response gamma, 1-5 (sinusoid patterns)")
      ("min-depth", po::value(&o.min_depth)->default_value(o.min_depth), "working range, mm")
      ("max-depth", po::value(&o.max_depth)->default_value(o.max_depth), "working range, mm")
      ("noise", po::value(&o.scene.imaging.read_noise_gl)->default_value(o.scene.imaging.read_noise_gl)->notifier(moire_cli::atLeast("noise", 0.0)), "simulated read noise, grey levels")
      ("quiet,q", po::bool_switch(&o.quiet), "print nothing but errors");
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << "moire_grab: frames from a source through the stereo-moire grabber.\n\n"
                   "  moire_grab --mapping-demo --frames 12 --out-dir clouds\n"
                   "  moire_grab --simulate paper-env2 --frames 5 --record env2_dataset\n"
                   "  moire_grab --dataset env2_dataset --out-dir clouds\n"
                   "  moire_grab --video 0,1 --rig rig.yml --frames 100 --out-dir clouds\n"
                   "  moire_grab --simulate paper-env2 --frames 5 --rosbag env2.bag\n\n"
                << opts;
      return 0;
    }
    po::notify(vm);
    // The bag's options mean nothing without a bag: refused, not ignored.
    for (const char* k : {"rosbag-compression", "rosbag-no-images", "rosbag-restamp", "rosbag-world-frame"})
      if (vm.count(k) && !vm[k].defaulted() && !vm.count("rosbag")) throw po::error(std::string("--") + k + " needs --rosbag");
  } catch (const po::error& e) {
    std::cerr << "moire_grab: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    return run(o);
  } catch (const ParameterError& e) {
    std::cerr << "moire_grab: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_grab: " << e.what() << "\n";
    return 1;
  }
}
