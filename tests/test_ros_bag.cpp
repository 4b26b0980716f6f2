// The ROS 1 component (docs/ros.md): bags written through ros1::BagWriter, the code moire_grab
// --rosbag runs, on the virtual rig, read back with rosbag's C++ API; moire_grab --rosbag and
// moire_ros_node as a user runs them. No ROS master is needed (none is started).
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/simulation/simulated_source.h"
#include "moire_pcl/grabber/stereo_moire_grabber.h"
#include "moire_pcl/ros/ros1_bag_writer.h"
#include "moire_pcl/ros/ros1_messages.h"
#include "moire_pcl/ros/ros_frames.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

using namespace moire_pcl;
namespace fs = std::filesystem;

namespace {

constexpr std::uint64_t kStart = 1700000000000000ull;  // 2023-11-14, µs since the epoch

// ROS's logs and caches (rosmaster, the node, pluginlib's rospack cache) go under the build tree,
// not the user's ~/.ros; the programs run here inherit it.
const bool kRosHome = [] { return setenv("ROS_HOME", MOIRE_ROS_HOME, 0) == 0; }();

// No file of the bag's name and no temporary beside it.
void expectNoBag(const std::string& path) {
  EXPECT_FALSE(fs::exists(path)) << path;
  const fs::path dir = fs::path(path).parent_path();
  if (!fs::is_directory(dir)) return;
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(fs::path(path).filename().string()), std::string::npos)
        << "left behind: " << e.path();
  }
}

struct Recorded {
  StereoMoireRig rig;
  std::vector<pcl::PointCloud<pcl::PointXYZI>> clouds;  // what the grabber published, copied
  std::vector<std::size_t> images_per_camera;
};

// A few simulated frames through the grabber into a bag, exactly as moire_grab --rosbag wires it.
Recorded recordBag(const std::string& path, const std::string& scene, std::size_t frames,
                   const ros1::BagWriter::Params& bp = {}, PatternType pattern = PatternType::Stripes) {
  PaperSceneParams params;
  params.rig.pattern = pattern;
  params.rig.steps = 3;  // phase shifting: the fewest steps, to keep the test short
  const SimulatedSetup s = makePaperScene(scene, params);
  SimulatedSource::Params sp;
  sp.frames = frames;
  sp.fps = 10;
  sp.start_stamp_us = kStart;
  auto source = std::make_shared<SimulatedSource>(s.rig, s.scene, s.imaging, sp);
  Recorded rec;
  rec.rig = source->rig();
  ros1::BagWriter bag(path, source->rig(), bp);
  StereoMoireGrabber::Params gp;
  gp.drop = StereoMoireGrabber::Params::Drop::Never;
  StereoMoireGrabber grabber(source, gp);
  std::mutex m;
  std::string error;
  grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud_images>(
      [&](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& c, const StereoMoireGrabber::FrameConstPtr& f) {
        bag.write(*c, *f);
        std::lock_guard<std::mutex> l(m);
        rec.clouds.push_back(*c);
        rec.images_per_camera.push_back(f->left.size());
      });
  grabber.connect<StereoMoireGrabber::sig_cb_moire_error>([&](const std::string& e) { error = e; });
  grabber.start();
  while (grabber.isRunning()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  grabber.stop();
  if (!error.empty()) throw Error(error);
  EXPECT_FALSE(fs::exists(path)) << "the bag appears only at close()";
  bag.close();
  EXPECT_EQ(bag.framesWritten(), frames);
  return rec;
}

template <typename M>
std::vector<typename M::ConstPtr> messages(rosbag::Bag& bag, const std::string& topic) {
  std::vector<typename M::ConstPtr> out;
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& mi : view) {
    auto msg = mi.instantiate<M>();
    EXPECT_TRUE(msg) << topic << " holds a " << mi.getDataType();
    if (msg) out.push_back(msg);
  }
  return out;
}

bool sameFloat(float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

}  // namespace

TEST(RosFrames, StampsSplitIntoSecondsAndNanoseconds) {
  const RosStamp s = toRosStamp(1700000000123456ull);
  EXPECT_EQ(s.sec, 1700000000u);
  EXPECT_EQ(s.nsec, 123456000u);
  EXPECT_THROW(toRosStamp(0), ParameterError);                       // "no time" in ROS
  EXPECT_THROW(toRosStamp(std::uint64_t(1) << 62), ParameterError);  // past 2106
}

TEST(RosFrames, RigTransformsAreTheRigsPosesInMetres) {
  const StereoMoireRig rig = makePaperScene("paper-env1").rig;
  ASSERT_TRUE(rig.hasProjector());
  const std::vector<RigTransform> t = rigTransforms(rig);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].parent, "moire_left_optical_frame");
  EXPECT_EQ(t[0].child, "moire_right_optical_frame");
  EXPECT_EQ(t[1].child, "moire_projector_optical_frame");
  // tf2: X_parent = q X_child + t (m). The right camera's centre in the left frame, in metres.
  const Eigen::Vector3d centre_m = rig.rightCentre() * 1e-3;
  EXPECT_LT((t[0].translation_m - centre_m).norm(), 1e-12);
  EXPECT_NEAR(t[0].translation_m.norm(), rig.baseline() * 1e-3, 1e-12);
  // Round trip of a point through the rig file's form (mm) and tf2's (m).
  const Eigen::Vector3d X_left_mm(30, -20, 600);
  const Eigen::Vector3d X_proj_mm = rig.projector().R() * X_left_mm + rig.projector().T();
  const Eigen::Vector3d back_m = t[1].rotation * (X_proj_mm * 1e-3) + t[1].translation_m;
  EXPECT_LT((back_m - X_left_mm * 1e-3).norm(), 1e-12);
  // A rig without projector: the cameras only.
  StereoMoireRig cams = rig;
  cams.clearProjector();
  EXPECT_EQ(rigTransforms(cams).size(), 1u);
}

TEST(RosFrames, CameraInfoAndEncodings) {
  const StereoMoireRig rig = makePaperScene("paper-env1").rig;
  const RosCameraInfo info = rosCameraInfo(rig.left());
  EXPECT_EQ(info.width, static_cast<std::uint32_t>(rig.left().width()));
  EXPECT_EQ(info.distortion_model, "plumb_bob");
  EXPECT_EQ(info.D.size(), 5u);
  EXPECT_EQ(info.K[0], rig.left().fx());
  EXPECT_EQ(info.P[2], rig.left().cx());
  EXPECT_EQ(info.P[3], 0.0);
  EXPECT_EQ(rosImageEncoding(cv::Mat(2, 2, CV_8UC1)), "mono8");
  EXPECT_EQ(rosImageEncoding(cv::Mat(2, 2, CV_16UC1)), "mono16");
  EXPECT_THROW(rosImageEncoding(cv::Mat(2, 2, CV_8UC3)), ImageError);
  const CameraModel eight(rig.left().K(), {0.1, 0.01, 0, 0, 0.001, 0.2, 0, 0}, rig.left().imageSize());
  EXPECT_EQ(rosCameraInfo(eight).distortion_model, "rational_polynomial");
}

TEST(RosBag, CloudsImagesAndTfReadBackAsWritten) {
  TempDir d;
  const std::string path = d.file("env1.bag");
  const std::size_t frames = 3;
  const Recorded rec = recordBag(path, "paper-env1", frames);
  ASSERT_TRUE(fs::exists(path));
  expectNoBag(path + ".tmp");  // the temporary is gone

  rosbag::Bag bag(path, rosbag::bagmode::Read);
  const RosFrameIds ids;
  const RosTopics topics;
  // Topics and message counts.
  std::map<std::string, std::size_t> count;
  for (const rosbag::MessageInstance& mi : rosbag::View(bag)) ++count[mi.getTopic()];
  EXPECT_EQ(count.size(), 6u);
  EXPECT_EQ(count["/tf_static"], 1u);
  EXPECT_EQ(count[topics.points()], frames);
  for (const std::string& t : {topics.leftImage(), topics.rightImage(), topics.leftInfo(), topics.rightInfo()})
    EXPECT_EQ(count[t], frames) << t;  // one image per camera and frame (stripes)

  // The clouds: frame id, stamps from the frames (increasing), layout, and the library's points.
  const auto clouds = messages<sensor_msgs::PointCloud2>(bag, topics.points());
  ASSERT_EQ(clouds.size(), frames);
  ASSERT_EQ(rec.clouds.size(), frames);
  for (std::size_t i = 0; i < frames; ++i) {
    const sensor_msgs::PointCloud2& msg = *clouds[i];
    const pcl::PointCloud<pcl::PointXYZI>& lib = rec.clouds[i];
    EXPECT_EQ(msg.header.frame_id, ids.left);
    EXPECT_EQ(msg.header.stamp.toNSec(), lib.header.stamp * 1000) << "stamp from the frame";
    EXPECT_EQ(msg.header.seq, lib.header.seq);
    if (i > 0) {
      EXPECT_GT(msg.header.stamp, clouds[i - 1]->header.stamp) << "stamps increase";
    } else {
      EXPECT_EQ(msg.header.stamp.toNSec(), kStart * 1000);
    }
    ASSERT_EQ(msg.fields.size(), 4u);
    const char* names[] = {"x", "y", "z", "intensity"};
    for (int f = 0; f < 4; ++f) {
      EXPECT_EQ(msg.fields[f].name, names[f]);
      EXPECT_EQ(msg.fields[f].datatype, sensor_msgs::PointField::FLOAT32);
    }
    EXPECT_EQ(msg.width, lib.width);
    EXPECT_EQ(msg.height, lib.height);  // organized stays organized
    EXPECT_FALSE(msg.is_dense);
    pcl::PointCloud<pcl::PointXYZI> back;
    pcl::fromROSMsg(msg, back);
    ASSERT_EQ(back.size(), lib.size());
    std::size_t finite = 0, differ = 0;
    double z_sum = 0;
    for (std::size_t k = 0; k < lib.size(); ++k) {
      const auto &a = back[k], &b = lib[k];
      differ += !(sameFloat(a.x, b.x) && sameFloat(a.y, b.y) && sameFloat(a.z, b.z) && sameFloat(a.intensity, b.intensity));
      if (std::isfinite(a.z)) {
        ++finite;
        z_sum += a.z;
      }
    }
    EXPECT_EQ(differ, 0u) << "frame " << i;
    EXPECT_GT(finite, 4000u) << "frame " << i;
    // Metres (REP 103): the paper scenes stand 0.3-1.2 m in front of the rig.
    const double z_mean = z_sum / std::max<std::size_t>(finite, 1);
    EXPECT_GT(z_mean, 0.3);
    EXPECT_LT(z_mean, 1.2);
  }

  // Images and camera infos: frame ids, stamps, encodings, sizes.
  const auto left = messages<sensor_msgs::Image>(bag, topics.leftImage());
  const auto right = messages<sensor_msgs::Image>(bag, topics.rightImage());
  const auto info = messages<sensor_msgs::CameraInfo>(bag, topics.rightInfo());
  ASSERT_EQ(left.size(), frames);
  ASSERT_EQ(right.size(), frames);
  ASSERT_EQ(info.size(), frames);
  for (std::size_t i = 0; i < frames; ++i) {
    EXPECT_EQ(left[i]->header.frame_id, ids.left);
    EXPECT_EQ(right[i]->header.frame_id, ids.right);
    EXPECT_EQ(info[i]->header.frame_id, ids.right);
    EXPECT_EQ(left[i]->header.stamp, clouds[i]->header.stamp);
    EXPECT_EQ(right[i]->header.stamp, clouds[i]->header.stamp);
    EXPECT_EQ(left[i]->encoding, "mono8");
    EXPECT_EQ(left[i]->width, static_cast<std::uint32_t>(rec.rig.left().width()));
    EXPECT_EQ(left[i]->data.size(), std::size_t(left[i]->step) * left[i]->height);
    EXPECT_EQ(info[i]->K[0], rec.rig.right().fx());
  }

  // The rig on /tf_static, in metres.
  const auto tf = messages<tf2_msgs::TFMessage>(bag, "/tf_static");
  ASSERT_EQ(tf.size(), 1u);
  ASSERT_EQ(tf[0]->transforms.size(), 2u);
  const geometry_msgs::TransformStamped& r = tf[0]->transforms[0];
  EXPECT_EQ(r.header.frame_id, ids.left);
  EXPECT_EQ(r.child_frame_id, ids.right);
  EXPECT_EQ(r.header.stamp, clouds[0]->header.stamp);
  const Eigen::Vector3d centre_m = rec.rig.rightCentre() * 1e-3;
  EXPECT_NEAR(r.transform.translation.x, centre_m.x(), 1e-9);
  EXPECT_NEAR(r.transform.translation.y, centre_m.y(), 1e-9);
  EXPECT_NEAR(r.transform.translation.z, centre_m.z(), 1e-9);
  EXPECT_EQ(tf[0]->transforms[1].child_frame_id, ids.projector);
}

TEST(RosBag, PhaseShiftFramesAndXyzOnlyWithTheSensorPose) {
  // N images a frame in step order, xyz clouds, and the sensor pose on /tf.
  TempDir d;
  const std::string path = d.file("phase.bag");
  ros1::BagWriter::Params bp;
  bp.intensity = false;
  bp.compression = "none";
  bp.frames.world = "map";
  const Recorded rec = recordBag(path, "paper-plane", 2, bp, PatternType::Sinusoid);
  const std::size_t steps = rec.images_per_camera.at(0);
  ASSERT_GE(steps, 3u);
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  const RosTopics topics;
  const auto clouds = messages<sensor_msgs::PointCloud2>(bag, topics.points());
  ASSERT_EQ(clouds.size(), 2u);
  ASSERT_EQ(clouds[0]->fields.size(), 3u);
  EXPECT_EQ(clouds[0]->fields[2].name, "z");
  EXPECT_EQ(messages<sensor_msgs::Image>(bag, topics.leftImage()).size(), 2 * steps);
  EXPECT_EQ(messages<sensor_msgs::CameraInfo>(bag, topics.leftInfo()).size(), 2 * steps);
  const auto tf = messages<tf2_msgs::TFMessage>(bag, "/tf");
  ASSERT_EQ(tf.size(), 2u);
  EXPECT_EQ(tf[0]->transforms.at(0).header.frame_id, "map");
  EXPECT_EQ(tf[0]->transforms.at(0).child_frame_id, RosFrameIds().left);
  EXPECT_EQ(tf[1]->transforms.at(0).header.stamp, clouds[1]->header.stamp);
}

TEST(RosBag, NothingIsLeftWhenTheRunFails) {
  TempDir d;
  const StereoMoireRig rig = makePaperScene("paper-env1").rig;
  // No such folder: refused at once.
  EXPECT_THROW(ros1::BagWriter(d.file("no/such/dir/x.bag"), rig), IoError);
  EXPECT_FALSE(fs::exists(d.file("no")));
  ros1::BagWriter::Params bad;
  bad.compression = "zip";
  EXPECT_THROW(ros1::BagWriter(d.file("c.bag"), rig, bad), ParameterError);
  expectNoBag(d.file("c.bag"));
  // A frame ROS cannot stamp, then the writer goes away without close(): no bag, no temporary.
  const std::string path = d.file("x.bag");
  {
    ros1::BagWriter bag(path, rig);
    StereoFrame frame;
    frame.left = frame.right = {cv::Mat(rig.left().imageSize(), CV_8UC1, cv::Scalar(0))};
    pcl::PointCloud<pcl::PointXYZI> cloud;
    EXPECT_THROW(bag.write(cloud, frame), ParameterError);
  }
  expectNoBag(path);
  // An existing bag is replaced only by a complete one.
  { std::ofstream(path) << "old"; }
  { ros1::BagWriter bag(path, rig); }
  std::ifstream in(path);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "old");
}

// The command lines (MOIRE_BIN_DIR): moire_grab --rosbag, rosbag info when the tool is there, and
// the node's refusal without a master.
TEST(RosCli, MoireGrabWritesABagRosbagInfoReads) {
  TempDir d;
  const std::string path = d.file("grab.bag");
  const test::CmdResult r = test::runApp("moire_grab --simulate paper-env1 --frames 2 --rosbag " + path);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 frames in"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("bag " + path), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(path));
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  EXPECT_EQ(messages<sensor_msgs::PointCloud2>(bag, RosTopics().points()).size(), 2u);
  // Stamps are now-ish (simulated sources start at the wall clock for a bag), not 0.
  const auto tf = messages<tf2_msgs::TFMessage>(bag, "/tf_static");
  ASSERT_EQ(tf.size(), 1u);
  EXPECT_GT(tf[0]->transforms.at(0).header.stamp.sec, 1700000000u);
#ifdef MOIRE_ROSBAG_TOOL
  const test::CmdResult info = test::runCommand(std::string(MOIRE_ROSBAG_TOOL) + " info " + path + " 2>&1");
  EXPECT_EQ(info.code, 0) << info.output;
  EXPECT_NE(info.output.find("sensor_msgs/PointCloud2"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("/moire/points"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("lz4"), std::string::npos) << info.output;
#endif
}

// A dataset recorded from the virtual rig is stamped from 0: refused as it is (no bag left),
// written with --rosbag-restamp (the first frame at the wall clock, the spacing kept).
TEST(RosCli, MoireGrabRestampsARecordingStampedFromZero) {
  TempDir d;
  const test::CmdResult rec = test::runApp("moire_grab --simulate paper-env1 --frames 2 --fps 10 --record " + d.file("ds"));
  ASSERT_EQ(rec.code, 0) << rec.output;
  const test::CmdResult bad = test::runApp("moire_grab --dataset " + d.file("ds") + " --rosbag " + d.file("zero.bag"));
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("frame stamp is 0"), std::string::npos) << bad.output;
  expectNoBag(d.file("zero.bag"));
  const test::CmdResult ok =
      test::runApp("moire_grab --dataset " + d.file("ds") + " --rosbag " + d.file("now.bag") + " --rosbag-restamp");
  ASSERT_EQ(ok.code, 0) << ok.output;
  rosbag::Bag bag(d.file("now.bag"), rosbag::bagmode::Read);
  const auto clouds = messages<sensor_msgs::PointCloud2>(bag, RosTopics().points());
  ASSERT_EQ(clouds.size(), 2u);
  EXPECT_GT(clouds[0]->header.stamp.sec, 1700000000u);
  EXPECT_NEAR((clouds[1]->header.stamp - clouds[0]->header.stamp).toSec(), 0.1, 1e-5) << "spacing kept";
  const auto images = messages<sensor_msgs::Image>(bag, RosTopics().leftImage());
  ASSERT_EQ(images.size(), 2u);
  EXPECT_EQ(images[1]->header.stamp, clouds[1]->header.stamp);
}

TEST(RosCli, MoireGrabBadBagPathFailsAndLeavesNothing) {
  TempDir d;
  const std::string path = d.file("missing/grab.bag");
  const test::CmdResult r = test::runApp("moire_grab --simulate paper-env1 --frames 2 --rosbag " + path);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("moire_grab: cannot write bag '" + path + "'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d.file("missing")));
  const test::CmdResult c = test::runApp("moire_grab --simulate paper-env1 --frames 2 --rosbag-compression zip --rosbag " +
                                         d.file("c.bag"));
  EXPECT_EQ(c.code, 2) << c.output;
  EXPECT_NE(c.output.find("bag compression 'zip'"), std::string::npos) << c.output;
  expectNoBag(d.file("c.bag"));
  const test::CmdResult o = test::runApp("moire_grab --simulate paper-env1 --frames 1 --out-dir " + d.file("o") +
                                         " --rosbag-restamp");
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_NE(o.output.find("--rosbag-restamp needs --rosbag"), std::string::npos) << o.output;
  EXPECT_FALSE(fs::exists(d.file("o")));
}

TEST(RosCli, NodeRefusesToRunWithoutAMaster) {
  const test::CmdResult h = test::runApp("moire_ros_node --help");
  EXPECT_EQ(h.code, 0) << h.output;
  EXPECT_NE(h.output.find("--world-frame"), std::string::npos);
  // Port 9 (discard) on the loopback: nothing listens, so the check fails at once.
  const auto t0 = std::chrono::steady_clock::now();
  const test::CmdResult r = test::runCommand("ROS_MASTER_URI=http://127.0.0.1:9 " + std::string(MOIRE_BIN_DIR) +
                                             "/moire_ros_node --simulate paper-env1 --frames 1 2>&1");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("no ROS master at http://127.0.0.1:9"), std::string::npos) << r.output;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
  const test::CmdResult b = test::runApp("moire_ros_node --rate 0");
  EXPECT_EQ(b.code, 2) << b.output;
}

// The node against a real master (python3-rosmaster's rosmaster, started here on a free loopback
// port and ended by its pid): a subscriber in this process receives clouds, images and the
// latched /tf_static.
TEST(RosCli, NodePublishesCloudsImagesAndTheRig) {
#ifndef MOIRE_ROSMASTER_TOOL
  GTEST_SKIP() << "rosmaster not installed (python3-rosmaster)";
#else
  int port = 0;
  {  // a free port: bind to 0, read it, release it
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ASSERT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
    port = ntohs(a.sin_port);
    close(fd);
  }
  const std::string uri = "http://127.0.0.1:" + std::to_string(port);
  const test::CmdResult started = test::runCommand(std::string(MOIRE_ROSMASTER_TOOL) + " --core -p " + std::to_string(port) +
                                                   " >/dev/null 2>&1 & echo $!");
  const pid_t master = static_cast<pid_t>(std::stol(started.output));
  ASSERT_GT(master, 0);
  struct Kill {
    pid_t pid;
    ~Kill() { kill(pid, SIGTERM); }
  } kill_master{master};

  std::map<std::string, std::string> remap{{"__master", uri}};
  ros::init(remap, "test_ros_bag_listener", ros::init_options::NoSigintHandler | ros::init_options::AnonymousName);
  const auto t0 = std::chrono::steady_clock::now();
  while (!ros::master::check()) {
    ASSERT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0) << "no master at " << uri;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::mutex m;
  std::vector<sensor_msgs::PointCloud2::ConstPtr> clouds;
  std::vector<tf2_msgs::TFMessage::ConstPtr> tf_static;
  std::atomic<int> images{0};
  ros::NodeHandle nh;
  ros::Subscriber sc = nh.subscribe<sensor_msgs::PointCloud2>("/moire/points", 10, [&](const sensor_msgs::PointCloud2::ConstPtr& c) {
    std::lock_guard<std::mutex> l(m);
    clouds.push_back(c);
  });
  ros::Subscriber st = nh.subscribe<tf2_msgs::TFMessage>("/tf_static", 1, [&](const tf2_msgs::TFMessage::ConstPtr& t) {
    std::lock_guard<std::mutex> l(m);
    tf_static.push_back(t);
  });
  ros::Subscriber si = nh.subscribe<sensor_msgs::Image>("/moire/left/image_raw", 10, [&](const sensor_msgs::Image::ConstPtr&) { ++images; });
  ros::AsyncSpinner spinner(1);
  spinner.start();
  test::CmdResult node;
  std::thread run([&] {
    node = test::runCommand("ROS_MASTER_URI=" + uri + " timeout 30 " + std::string(MOIRE_BIN_DIR) +
                            "/moire_ros_node --simulate paper-env1 --frames 6 --rate 5 2>&1");
  });
  run.join();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last messages in flight
  spinner.stop();
  ros::shutdown();
  EXPECT_EQ(node.code, 0) << node.output;
  // A simulated source is live: under load the grabber may drop a frame, as it would a camera's.
  const std::size_t at = node.output.find(" frames published");
  ASSERT_NE(at, std::string::npos) << node.output;
  const std::size_t published = std::stoul(node.output.substr(node.output.rfind(' ', at - 1) + 1));
  EXPECT_GE(published, 3u) << node.output;
  std::lock_guard<std::mutex> l(m);
  EXPECT_GE(clouds.size(), 2u) << "the first frames may go before the subscription is connected";
  EXPECT_LE(clouds.size(), published);
  for (const auto& c : clouds) {
    EXPECT_EQ(c->header.frame_id, RosFrameIds().left);
    EXPECT_GT(c->header.stamp.sec, 1700000000u);
    EXPECT_EQ(c->fields.size(), 4u);
  }
  EXPECT_GE(images.load(), 2);
  ASSERT_EQ(tf_static.size(), 1u) << "latched";
  EXPECT_EQ(tf_static[0]->transforms.size(), 2u);
#endif
}
