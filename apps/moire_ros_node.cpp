// moire_ros_node: the grabber's clouds (and images) published on ROS 1 topics, the rig on
// /tf_static. Topics, frames and units: docs/ros.md. Needs a running master (roscore); without one
// it says so and exits 1 instead of waiting.
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/io/dataset.h"
#include "moire_pcl/io/frame_source.h"
#include "moire_pcl/simulation/simulated_source.h"
#include "moire_pcl/grabber/stereo_moire_grabber.h"
#include "moire_pcl/ros/ros1_messages.h"
#include "moire_pcl/simulation/paper_scenes.h"

#include "option_checks.h"

#include <boost/program_options.hpp>
#include <ros/ros.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <mutex>
#include <thread>

namespace po = boost::program_options;
using namespace moire_pcl;

namespace {

struct Options {
  std::string simulate, dataset, ns = "/moire", world_frame, pattern = "stripes";
  bool mapping_demo = false, no_images = false, quiet = false;
  long long frames = 0;
  double rate = 5;
  PaperSceneParams scene;
};

FrameSource::Ptr makeSource(const Options& o) {
  const int kinds = !o.simulate.empty() + o.mapping_demo + !o.dataset.empty();
  if (kinds != 1) throw ParameterError("give exactly one source: --simulate SCENE, --mapping-demo or --dataset DIR");
  SimulatedSource::Params sp;
  sp.frames = static_cast<std::size_t>(o.frames);  // 0: endless
  sp.fps = o.rate;
  // Stamps are times: simulated frames start now (ROS reads 0 as "no time").
  sp.start_stamp_us = static_cast<std::uint64_t>(ros::WallTime::now().toNSec() / 1000);
  if (!o.simulate.empty()) {
    PaperSceneParams scene = o.scene;
    scene.rig.pattern = patternTypeFromString(o.pattern);
    const SimulatedSetup s = makePaperScene(o.simulate, scene);
    return std::make_shared<SimulatedSource>(s.rig, s.scene, s.imaging, sp);
  }
  if (o.mapping_demo) {
    const MappingDemo d = makeMappingDemo(o.frames ? sp.frames : 100);
    auto src = std::make_shared<SimulatedSource>(d.rig, d.world, d.imaging, sp);
    src->setRigPath(d.path);
    return src;
  }
  return std::make_shared<ImageSequenceSource>(o.dataset);
}

int run(const Options& o) {
  if (!ros::master::check())
    throw Error("no ROS master at " + ros::master::getURI() + " (start roscore, or set ROS_MASTER_URI); to record "
                "without one use moire_grab --rosbag");
  // Paced to --rate; simulated sources stop after --frames themselves, recorded ones here.
  const bool simulated = !o.simulate.empty() || o.mapping_demo;
  auto source = std::make_shared<ThrottledSource>(makeSource(o), simulated ? 0 : static_cast<std::size_t>(o.frames), o.rate);

  RosFrameIds frames;
  frames.world = o.world_frame;
  RosTopics topics;
  topics.ns = o.ns;
  ros::NodeHandle nh;
  ros::Publisher points = nh.advertise<sensor_msgs::PointCloud2>(topics.points(), 2);
  ros::Publisher tf_static = nh.advertise<tf2_msgs::TFMessage>(RosTopics::tfStatic(), 1, /*latch=*/true);
  ros::Publisher tf = nh.advertise<tf2_msgs::TFMessage>(RosTopics::tf(), 10);
  ros::Publisher left_image, right_image, left_info, right_info;
  if (!o.no_images) {
    left_image = nh.advertise<sensor_msgs::Image>(topics.leftImage(), 4);
    right_image = nh.advertise<sensor_msgs::Image>(topics.rightImage(), 4);
    left_info = nh.advertise<sensor_msgs::CameraInfo>(topics.leftInfo(), 4);
    right_info = nh.advertise<sensor_msgs::CameraInfo>(topics.rightInfo(), 4);
  }
  const StereoMoireRig& rig = source->rig();
  const std::uint64_t now_us = ros::WallTime::now().toNSec() / 1000;
  tf_static.publish(ros1::toTFMessage(rigTransforms(rig, frames), now_us));

  StereoMoireGrabber grabber(source);
  std::mutex m;
  std::string error;
  std::atomic<std::size_t> published{0};
  grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud_images>(
      [&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c, const StereoMoireGrabber::FrameConstPtr& f) {
        if (!frames.world.empty()) tf.publish(ros1::toTFMessage({sensorTransform(headerOf(*f), frames)}, f->stamp_us));
        points.publish(ros1::toPointCloud2(*c, frames.left));
        if (!o.no_images) {
          const auto li = ros1::toCameraInfo(rig.left(), f->stamp_us, f->seq, frames.left);
          const auto ri = ros1::toCameraInfo(rig.right(), f->stamp_us, f->seq, frames.right);
          for (const cv::Mat& im : f->left) {
            left_image.publish(ros1::toImage(im, f->stamp_us, f->seq, frames.left));
            left_info.publish(li);
          }
          for (const cv::Mat& im : f->right) {
            right_image.publish(ros1::toImage(im, f->stamp_us, f->seq, frames.right));
            right_info.publish(ri);
          }
        }
        if (!o.quiet) {
          std::size_t n = 0;
          for (const auto& p : *c) n += std::isfinite(p.z);
          ROS_INFO("frame %u: %zu points", c->header.seq, n);
        }
        ++published;
      });
  grabber.connect<StereoMoireGrabber::sig_cb_moire_error>([&](const std::string& e) {
    std::lock_guard<std::mutex> l(m);
    error = e;
  });
  grabber.start();
  while (ros::ok() && grabber.isRunning()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  grabber.stop();
  if (!error.empty()) throw Error(error);
  if (!o.quiet) ROS_INFO("%zu frames published", published.load());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Takes ROS's own arguments (__name:=, __ns:=, remappings) out of argv before ours are parsed.
  ros::init(argc, argv, "moire_ros_node");
  Options o;
  po::options_description opts("moire_ros_node options");
  opts.add_options()
      ("help,h", "print this help")
      ("simulate", po::value(&o.simulate), "built-in virtual scene (see moire_scan --help)")
      ("mapping-demo", po::bool_switch(&o.mapping_demo), "the virtual rig sliding past a few objects")
      ("dataset", po::value(&o.dataset), "recorded dataset folder (dataset.yml, rig.yml, images)")
      ("frames", po::value(&o.frames)->default_value(0)->notifier(moire_cli::atLeast<long long>("frames", 0)), "frames to publish (0 = endless for simulated sources, all for datasets)")
      ("rate", po::value(&o.rate)->default_value(o.rate)->notifier(moire_cli::above("rate", 0.0)), "frames per second")
      ("ns", po::value(&o.ns)->default_value(o.ns), "topic namespace: NS/points, NS/left/image_raw, ...")
      ("world-frame", po::value(&o.world_frame), "also publish each frame's sensor pose on /tf, as this frame -> the left camera")
      ("no-images", po::bool_switch(&o.no_images), "clouds and TF only")
      ("pattern", po::value(&o.pattern)->default_value(o.pattern), "--simulate: stripes | sinusoid")
      ("quiet,q", po::bool_switch(&o.quiet), "log nothing but errors");
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << "moire_ros_node: the stereo-moire grabber's clouds as sensor_msgs/PointCloud2 (metres, optical\n"
                   "frames), its images, and the rig on /tf_static (docs/ros.md).\n\n"
                   "  moire_ros_node --mapping-demo --world-frame map\n"
                   "  moire_ros_node --simulate paper-env2 --rate 2\n"
                   "  moire_ros_node --dataset env2_dataset __ns:=/robot\n\n"
                << opts;
      return 0;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "moire_ros_node: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    return run(o);
  } catch (const ParameterError& e) {
    std::cerr << "moire_ros_node: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_ros_node: " << e.what() << "\n";
    return 1;
  }
}
