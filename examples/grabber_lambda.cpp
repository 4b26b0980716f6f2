// The smallest user program: a grabber on the virtual rig, a lambda that receives the clouds.
// It includes only the library's public headers (this is the snippet shown in the README).
#include <moire_pcl/simulation/simulated_source.h>
#include <moire_pcl/grabber/stereo_moire_grabber.h>
#include <moire_pcl/simulation/paper_scenes.h>

#include <cmath>
#include <iostream>
#include <thread>

int main() {
  using namespace moire_pcl;
  const SimulatedSetup env2 = makePaperScene("paper-env2");
  SimulatedSource::Params p;
  p.frames = 3;
  auto source = std::make_shared<SimulatedSource>(env2.rig, env2.scene, env2.imaging, p);

  StereoMoireGrabber grabber(source);
  grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud>([](const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud) {
    std::size_t n = 0;
    for (const auto& pt : *cloud) n += std::isfinite(pt.z);
    std::cout << "cloud " << cloud->header.seq << ": " << n << " points, frame " << cloud->header.frame_id << std::endl;
  });
  grabber.start();
  while (grabber.isRunning()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  grabber.stop();
  std::cout << "received " << grabber.framesPublished() << " clouds" << std::endl;
  return grabber.framesPublished() == 3 ? 0 : 1;
}
