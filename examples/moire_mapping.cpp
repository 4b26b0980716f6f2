// Robot-mapping example: the grabber on a simulated rig sliding past a few objects; each cloud is
// inserted into an OctoMap at its frame's pose (the cloud's sensor pose). Writes the map (.bt)
// and prints what it holds.
//
//   moire_mapping --frames 12 --out map.bt
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/simulation/simulated_source.h"
#include "moire_pcl/grabber/stereo_moire_grabber.h"

#include <boost/program_options.hpp>
#include <octomap/octomap.h>
#include <pcl/common/transforms.h>

#include <cstdio>
#include <iostream>
#include <iomanip>

namespace po = boost::program_options;
using namespace moire_pcl;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

int main(int argc, char** argv) {
  std::size_t frames = 12;
  double resolution = 0.01;
  std::string out = "map.bt";
  po::options_description opts("moire_mapping options");
  opts.add_options()("help,h", "print this help")
      ("frames", po::value(&frames)->default_value(frames), "frames along the path")
      ("resolution", po::value(&resolution)->default_value(resolution), "OctoMap voxel size, m")
      ("out,o", po::value(&out)->default_value(out), "map file (.bt)");
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << opts;
      return 0;
    }
    po::notify(vm);
    if (frames < 2 || !(resolution > 0)) throw ParameterError("--frames >= 2 and --resolution > 0 are required");

    const MappingDemo demo = makeMappingDemo(frames);
    SimulatedSource::Params sp;
    sp.frames = frames;
    auto source = std::make_shared<SimulatedSource>(demo.rig, demo.world, demo.imaging, sp);
    source->setRigPath(demo.path);
    StereoMoireGrabber::Params gp;
    gp.drop = StereoMoireGrabber::Params::Drop::Never;
    StereoMoireGrabber grabber(source, gp);

    octomap::OcTree tree(resolution);
    grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud>([&](const Cloud::ConstPtr& cloud) {
      const Eigen::Affine3f pose = Eigen::Translation3f(cloud->sensor_origin_.head<3>()) * cloud->sensor_orientation_;
      Cloud dense;
      for (const auto& p : *cloud)
        if (std::isfinite(p.z)) dense.push_back(p);
      Cloud world;
      pcl::transformPointCloud(dense, world, pose);
      octomap::Pointcloud scan;
      for (const auto& p : world) scan.push_back(p.x, p.y, p.z);
      const Eigen::Vector3f o = pose.translation();
      tree.insertPointCloud(scan, octomap::point3d(o.x(), o.y(), o.z()), 3.0);
      std::cout << "frame " << cloud->header.seq + 1 << "/" << frames << ": " << dense.size() << " points at x = "
                << std::fixed << std::setprecision(3) << o.x() << " m" << std::endl;
    });
    while (grabber.trigger()) {
    }
    tree.updateInnerOccupancy();
    double x0, y0, z0, x1, y1, z1;
    std::size_t occupied = 0;
    x0 = y0 = z0 = 1e9;
    x1 = y1 = z1 = -1e9;
    for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it)
      if (tree.isNodeOccupied(*it)) {
        ++occupied;
        x0 = std::min(x0, double(it.getX())), y0 = std::min(y0, double(it.getY())), z0 = std::min(z0, double(it.getZ()));
        x1 = std::max(x1, double(it.getX())), y1 = std::max(y1, double(it.getY())), z1 = std::max(z1, double(it.getZ()));
      }
    const std::string tmp = out + ".tmp.bt";  // no half-written map on failure
    if (!tree.writeBinary(tmp) || std::rename(tmp.c_str(), out.c_str()) != 0) {
      std::remove(tmp.c_str());
      throw IoError("cannot write map '" + out + "'");
    }
    std::printf("map: %zu occupied voxels of %.3f m, bounding box [%.3f %.3f %.3f] .. [%.3f %.3f %.3f] m; wrote %s\n",
                occupied, resolution, x0, y0, z0, x1, y1, z1, out.c_str());
    return occupied > 0 ? 0 : 1;
  } catch (const po::error& e) {
    std::cerr << "moire_mapping: " << e.what() << " (see --help)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_mapping: " << e.what() << "\n";
    return 1;
  }
}
