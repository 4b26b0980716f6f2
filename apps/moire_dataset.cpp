// moire_dataset: run the reconstruction on a dataset folder that someone else recorded, through
// a layout file that says which of its files are which (io/dataset_layout.h); no renaming.
//
//   moire_dataset --layout data/layouts/zzk-graycode-plane.yml --root DIR --list
//   moire_dataset --layout ... --root DIR --shot bit6 --out bit6.pcd --compare
//   moire_dataset --layout ... --root DIR --graycode --out gray.pcd --disparity-png d.png
//   moire_dataset --layout data/layouts/vase-spacetime.yml --root DIR --shot 0 --compare \
//       --min-depth 600 --max-depth 1000      # against space-time stereo of the layout's sequence
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/disparity_comparison.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/io/dataset_layout.h"
#include "moire_pcl/io/image_io.h"
#include "moire_pcl/measurement/plane_measurement.h"
#include "moire_pcl/reconstruction/gray_code_stereo.h"
#include "moire_pcl/reconstruction/stripe_stereo_reconstructor.h"
#include "moire_pcl/reconstruction/temporal_correlation_stereo.h"

#include <boost/program_options.hpp>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>

namespace po = boost::program_options;
using namespace moire_pcl;

namespace {

struct Options {
  std::string layout, root, shot, out, preview, depth_png, residual_png;
  bool list = false, graycode = false, compare = false, normalize = false, centroid = false;
  double min_depth = 150, max_depth = 3000;
  double min_disparity = 0, max_disparity = 0;  // px; when given, the working range instead
};

// A RANSAC plane through a cloud (metres), reported in mm, with the normal's angle to another.
void reportPlane(const char* what, const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, PlaneResult& plane) {
  PlaneMeasurement<pcl::PointXYZ>::Params p;
  p.distance_threshold_m = 3e-3;
  PlaneMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(cloud);
  plane = m.compute();
  if (!plane.success) {
    std::printf("%s: no plane found (%s)\n", what, plane.reason.c_str());
    return;
  }
  const Eigen::Vector4f& c = plane.coefficients;
  std::printf("%s plane: normal (%.4f %.4f %.4f), distance %.1f mm, inlier RMS %.3f mm, %.1f %% inliers\n", what, c[0],
              c[1], c[2], 1e3 * std::abs(c[3]), 1e3 * plane.rms_m, 100 * plane.inlier_ratio);
}

int run(const Options& o) {
  if (o.layout.empty()) throw ParameterError("--layout FILE is required");
  if (!o.out.empty()) cloudFormatFor(o.out);  // .pcd or .ply, refused before any work is done
  const DatasetLayout layout = DatasetLayout::load(o.layout);
  if (o.list) {
    std::cout << "layout " << layout.name() << ": " << (layout.rig().hasProjector() ? "projector calibrated" : "cameras only")
              << (layout.hasWhiteBlack() ? ", white/black frames" : "") << (layout.hasGrayCode() ? ", Gray code" : "")
              << (layout.hasSequence() ? ", a frame sequence" : "")
              << (layout.rectifiesFromCodes() ? ", rectified from its Gray codes (uncalibrated)" : "")
              << "\nshots:";
    for (const auto& [name, k] : layout.shots()) std::cout << " " << name << "=" << k;
    std::cout << "\n";
    return 0;
  }
  if (o.root.empty()) throw ParameterError("--root DIR (the dataset folder) is required");
  if (o.shot.empty() == !o.graycode) throw ParameterError("give one of --shot NAME or --graycode");
  // A working range in disparity (an uncalibrated pair's nominal depths mean little), turned into
  // depth through the rig's f * baseline.
  double min_depth = o.min_depth, max_depth = o.max_depth;
  if (o.min_disparity > 0 || o.max_disparity > 0) {
    if (!(o.min_disparity > 0 && o.max_disparity > o.min_disparity))
      throw ParameterError("--min-disparity and --max-disparity: both, 0 < min < max (px)");
    const double fb = layout.rig().left().K()(0, 0) * layout.rig().baseline();
    min_depth = fb / o.max_disparity;
    max_depth = fb / o.min_disparity;
  }
  if (layout.rectifiesFromCodes()) {
    const UncalibratedRectification& r = layout.rectification(o.root);
    std::printf("rectified from the Gray codes: %zu code matches, %zu fit one epipolar geometry, rows %.3f px RMS "
                "apart, disparity %.1f .. %.1f px (1st .. 99th percentile)\n",
                r.matches(), r.inliers(), r.verticalRmsPx(), r.minDisparityPx(), r.maxDisparityPx());
  }

  OutputFiles outputs;  // all or none: a failed write removes the files written before it
  auto cloudFile = [&](const std::string& path, const pcl::PointCloud<pcl::PointXYZ>& c) {
    if (path.empty()) return;
    saveCloudAtomic(path, c);
    outputs.add(path);
  };
  auto imageFile = [&](const std::string& path, const cv::Mat& img) {
    if (path.empty()) return;
    writeImageAtomic(path, img);
    outputs.add(path);
  };

  // The reference, when asked for or when it is the output: the Gray code, or else space-time
  // stereo over the layout's frame sequence (in the working range given).
  cv::Mat reference;
  pcl::PointCloud<pcl::PointXYZ>::Ptr ref_cloud;
  const bool need_gray = o.graycode || (o.compare && layout.hasGrayCode());
  const char* ref_name = "Gray code";
  if (o.graycode && !layout.hasGrayCode()) throw ParameterError("--graycode: layout '" + layout.name() + "' has no Gray code");
  if (o.compare && !layout.hasGrayCode()) {
    if (!layout.hasSequence())
      throw ParameterError("--compare: layout '" + layout.name() + "' has neither a Gray code nor a frame sequence");
    if (!o.residual_png.empty())
      throw ParameterError("--residual-png needs a Gray-code reference (a plane is fitted to it); layout '" +
                           layout.name() + "' has none");
    TemporalCorrelationStereo::Params tp;
    tp.min_depth_mm = min_depth;
    tp.max_depth_mm = max_depth;
    reference = TemporalCorrelationStereo(layout.rig(), tp).disparity(layout.sequence(o.root, true), layout.sequence(o.root, false));
    ref_name = "space-time stereo";
    std::printf("space-time stereo: %d pixels with a disparity\n", cv::countNonZero(reference == reference));
  }
  if (need_gray) {
    GrayCodeStereo::Params gp;
    if (o.centroid) gp.method = GrayCodeStereo::Params::Method::CodeCentroid;
    const GrayCodeStereo gray(layout.rig(), gp);
    reference = gray.disparity(layout.grayCode(o.root, true), layout.grayCode(o.root, false));
    ref_cloud = gray.cloud(reference);
    std::size_t n = 0;
    for (const auto& p : *ref_cloud) n += std::isfinite(p.z);
    std::printf("Gray code: %zu pixels with a disparity\n", n);
  }
  if (o.graycode) {
    cloudFile(o.out, *ref_cloud);
    if (!o.depth_png.empty()) imageFile(o.depth_png, colorizeDepth(depthImage(*ref_cloud), 0, 0, 0));
    if (o.compare) {
      PlaneResult plane;
      reportPlane("Gray code", ref_cloud, plane);
    }
    outputs.commit();
    return 0;
  }

  StripeStereoReconstructor::Params p;
  p.min_depth_mm = min_depth;
  p.max_depth_mm = max_depth;
  const StripeStereoReconstructor rec(layout.rig(), p);
  const StereoFrame frame = layout.shot(o.root, o.shot, o.normalize);
  StripeStereoReconstructor::Workspace ws;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  rec.reconstruct(frame, *cloud, ws);
  const auto& s = ws.stats();
  std::printf("shot %s (frame %u): edges %zu left / %zu right, %zu points, %zu ambiguous, %zu without candidate, %zu "
              "conflicts (disparity window %.1f .. %.1f px)\n",
              o.shot.c_str(), frame.seq, s.left_edges, s.right_edges, s.matched, s.ambiguous, s.no_candidate, s.conflicts,
              rec.minDisparity(), rec.maxDisparity());
  if (o.compare) {
    const DisparityAgreement a = compareWithDisparity(ws.matches(), reference);
    std::printf("vs %s: %zu compared, %.2f %% within 1 px, median |diff| %.3f px, mean %+.3f px, %zu whole-stripe "
                "errors (> 5 px)\n",
                ref_name, a.compared, 100 * a.withinRatio(), a.median_abs_px, a.mean_px, a.order_errors);
    const VisibleEdgeCoverage c = visibleEdgeCoverage(ws.leftEdges(), ws.rightEdges(), ws.matches(), reference);
    std::printf("edges the %s shows both cameras see: %zu, matched %zu (%.1f %%); whole-stripe errors %.2f %% of "
                "the compared points\n",
                ref_name, c.visible, c.found, 100 * c.ratio(), a.compared ? 100.0 * a.order_errors / a.compared : 0.0);
  }
  if (o.compare && ref_cloud) {  // the Gray-code datasets here are walls: planes compared
    PlaneResult plane, ref_plane;
    reportPlane("single shot", cloud, plane);
    reportPlane("Gray code", ref_cloud, ref_plane);
    if (plane.success && ref_plane.success) {
      const Eigen::Vector3d a = plane.coefficients.head<3>().cast<double>().normalized();
      const Eigen::Vector3d b = ref_plane.coefficients.head<3>().cast<double>().normalized();
      // atan2 keeps small angles that acos of a rounded cosine loses.
      const double ang = std::atan2(a.cross(b).norm(), std::abs(a.dot(b)));
      std::printf("normal angle between the two planes: %.3f deg\n", ang * 180 / M_PI);
    }
    if (!o.residual_png.empty() && plane.success) {
      // Signed distance of each point to the single shot's plane, +-3 RMS mapped to blue..red.
      cv::Mat z(cloud->height, cloud->width, CV_32F, cv::Scalar(std::nanf("")));
      const double span = 3 * plane.rms_m;
      for (std::uint32_t v = 0; v < cloud->height; ++v)
        for (std::uint32_t u = 0; u < cloud->width; ++u) {
          const auto& q = cloud->at(u, v);
          if (std::isfinite(q.z)) z.at<float>(v, u) = q.getVector4fMap().dot(plane.coefficients);
        }
      imageFile(o.residual_png, colorizeDepth(z, -span, span, 1));
    }
  }
  cloudFile(o.out, *cloud);
  if (!o.depth_png.empty()) imageFile(o.depth_png, colorizeDepth(depthImage(*cloud), 0, 0, 1));
  if (!o.preview.empty())
    imageFile(o.preview, makePreview(frame.left[0], frame.right[0], colorizeDepth(depthImage(*cloud), 0, 0, 2),
                                     "stripe stereo depth (near = red)"));
  outputs.commit();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  po::options_description opts("moire_dataset options");
  opts.add_options()
      ("help,h", "print this help")
      ("layout", po::value(&o.layout), "layout file: which files of the dataset are which")
      ("root", po::value(&o.root), "the dataset folder")
      ("list", po::bool_switch(&o.list), "list the layout's shots")
      ("shot", po::value(&o.shot), "single-shot stripe frame: a shot name of the layout or a frame number")
      ("graycode", po::bool_switch(&o.graycode), "dense Gray-code stereo instead")
      ("centroid", po::bool_switch(&o.centroid), "Gray code: match code centroids (the classic integer method)")
      ("normalize", po::bool_switch(&o.normalize), "normalise the shot by the white/black frames")
      ("compare", po::bool_switch(&o.compare),
       "compare with the Gray-code decode and fit planes (or, without a Gray code, with space-time stereo of the "
       "layout's frame sequence)")
      ("min-depth", po::value(&o.min_depth)->default_value(o.min_depth), "working range, mm")
      ("max-depth", po::value(&o.max_depth)->default_value(o.max_depth), "working range, mm")
      ("min-disparity", po::value(&o.min_disparity), "working range as disparities x_L - x_R, px (instead of depths)")
      ("max-disparity", po::value(&o.max_disparity), "working range as disparities, px")
      ("out,o", po::value(&o.out), "output cloud: .pcd (PCD) or .ply (PLY)")
      ("preview", po::value(&o.preview), "panel left | right | depth (PNG)")
      ("depth-png", po::value(&o.depth_png), "colour-mapped depth of the result (PNG)")
      ("residual-png", po::value(&o.residual_png), "with --compare: residuals to the fitted plane (PNG)");
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << "moire_dataset: reconstruct frames of a recorded dataset through a layout file.\n\n" << opts;
      return 0;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "moire_dataset: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    return run(o);
  } catch (const ParameterError& e) {
    std::cerr << "moire_dataset: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_dataset: " << e.what() << "\n";
    return 1;
  }
}
