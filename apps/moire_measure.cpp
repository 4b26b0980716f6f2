// moire_measure: RANSAC shape measurement of a point cloud (the seed's Tables I-III): reference
// plane, faces, thickness / distance to the reference plane, cylinder, width across X. Reports in
// mm (text, or --json). See ../shared/CONVENTIONS.md "Command line".
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/io/image_io.h"
#include "moire_pcl/measurement/shape_measurement.h"

#include <pcl/console/print.h>
#include <pcl/point_types.h>

#include "option_checks.h"

#include <boost/program_options.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>

namespace po = boost::program_options;
using namespace moire_pcl;

namespace {

struct Options {
  std::string cloud, reference, rig, out, normals = "auto", axis;
  bool plane = false, thickness = false, cylinder = false, width = false, json = false, no_refine = false, verbose = false;
  bool both_sides = false;
  double plane_threshold_mm = 1.0, cylinder_threshold_mm = 2.0, object_margin_mm = 3.0, band_mm = 10.0;
  double radius_min_mm = 5.0, radius_max_mm = 500.0, normal_radius_mm = 40.0, normal_weight = 0.002, eps_angle_deg = 5.0;
  long long max_faces = 3, seed = 0;  // signed: see option_checks.h
};

std::vector<double> parseNumbers(const std::string& s, std::size_t n, const std::string& what) {
  std::vector<double> v;
  for (const std::string& item : splitList(s)) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !std::isfinite(x)) throw ParameterError(what + ": '" + item + "' is not a number");
    v.push_back(x);
  }
  if (v.size() != n) throw ParameterError(what + " needs " + std::to_string(n) + " comma-separated numbers, got '" + s + "'");
  return v;
}

NormalMethod normalMethod(const std::string& s) {
  if (s == "auto") return NormalMethod::Auto;
  if (s == "kd-tree") return NormalMethod::KdTree;
  if (s == "integral-image") return NormalMethod::IntegralImage;
  throw ParameterError("--normals must be 'auto', 'kd-tree' or 'integral-image', got '" + s + "'");
}

int run(const Options& o) {
  if (o.cloud.empty()) throw ParameterError("a cloud is required: moire_measure CLOUD.pcd [options]");
  if (!o.reference.empty() && !o.rig.empty()) throw ParameterError("give --reference-plane or --rig, not both");
  if (!(o.plane_threshold_mm > 0) || !(o.cylinder_threshold_mm > 0) || !(o.band_mm > 0) || !(o.object_margin_mm >= 0))
    throw ParameterError("thresholds must be positive (--object-margin >= 0)");
  ShapeMeasurementParams p;
  const bool any = o.plane || o.thickness || o.cylinder || o.width;
  p.planes = o.plane || !any;
  p.thickness = o.thickness || !any;
  p.cylinder = o.cylinder || !any;
  p.width = o.width || !any;
  p.max_faces = static_cast<std::size_t>(o.max_faces);
  p.refine_reference = !o.no_refine;
  p.object_margin_m = o.object_margin_mm * 1e-3;
  p.object_both_sides = o.both_sides;
  p.plane.distance_threshold_m = o.plane_threshold_mm * 1e-3;
  p.plane.reference_band_m = o.band_mm * 1e-3;
  p.plane.eps_angle_rad = o.eps_angle_deg * M_PI / 180;
  p.plane.seed = static_cast<std::uint64_t>(o.seed);
  p.cylinder_params.distance_threshold_m = o.cylinder_threshold_mm * 1e-3;
  p.cylinder_params.radius_min_m = o.radius_min_mm * 1e-3;
  p.cylinder_params.radius_max_m = o.radius_max_mm * 1e-3;
  p.cylinder_params.normal_radius_m = o.normal_radius_mm * 1e-3;
  p.cylinder_params.normals = normalMethod(o.normals);
  p.cylinder_params.normal_distance_weight = o.normal_weight;
  p.cylinder_params.eps_angle_rad = o.eps_angle_deg * M_PI / 180;
  p.cylinder_params.seed = static_cast<std::uint64_t>(o.seed);
  if (!o.axis.empty()) {
    const auto a = parseNumbers(o.axis, 3, "--cylinder-axis");
    p.cylinder_params.axis = Eigen::Vector3f(a[0], a[1], a[2]);
  }
  // Reference plane in mm (as in rig files), converted to the cloud's metres.
  auto toMetres = [](const Eigen::Vector4d& mm, const std::string& what) {
    const double n = mm.head<3>().norm();
    if (!(n > 0)) throw ParameterError("the reference plane's normal (a, b, c) must not be zero");
    // Nothing to measure against a plane 1e30 mm away or behind the cameras.
    const std::string problem = referencePlaneProblem(mm);
    if (!problem.empty()) throw ParameterError(what + ": the plane " + problem);
    const Eigen::Vector4d u = mm / n;
    return Eigen::Vector4f(static_cast<float>(u[0]), static_cast<float>(u[1]), static_cast<float>(u[2]), static_cast<float>(u[3] * 1e-3));
  };
  if (!o.reference.empty()) {
    const auto v = parseNumbers(o.reference, 4, "--reference-plane");
    p.reference_plane = toMetres(Eigen::Vector4d(v[0], v[1], v[2], v[3]), "--reference-plane " + o.reference);
  } else if (!o.rig.empty()) {
    const StereoMoireRig rig = StereoMoireRig::load(o.rig);
    if (!rig.referencePlane()) throw ParameterError("rig file '" + o.rig + "' has no reference_plane");
    p.reference_plane = toMetres(*rig.referencePlane(), "the reference_plane of '" + o.rig + "'");
  }

  const auto cloud = loadPCD<pcl::PointXYZ>(o.cloud);
  ShapeMeasurement<pcl::PointXYZ> m(p);
  m.setInputCloud(cloud);
  ShapeReport report = m.compute();
  report.source = o.cloud;
  const std::string text = o.json ? formatJson(report) : formatText(report);
  if (o.out.empty()) std::cout << text << std::flush;
  else writeTextFileAtomic(o.out, text);

  bool all_found = report.reference.success;
  if (p.planes) all_found = all_found && !report.faces.empty() && report.faces.front().success;
  if (report.thickness) all_found = all_found && report.thickness->success;
  if (report.cylinder) all_found = all_found && report.cylinder->success;
  if (report.width) all_found = all_found && report.width->success;
  return all_found ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  po::options_description what("What to measure (all of them when none is given)");
  what.add_options()
      ("plane", po::bool_switch(&o.plane), "the reference plane and up to --max-faces faces of the object")
      ("thickness", po::bool_switch(&o.thickness), "the largest face parallel to the reference plane and its distance from it")
      ("cylinder", po::bool_switch(&o.cylinder), "a cylinder among the object points: radius, axis, extent")
      ("width", po::bool_switch(&o.width), "the object's width across X (x projected on the reference plane)");
  po::options_description io("Input and output");
  io.add_options()
      ("help,h", "print this help")
      ("cloud", po::value(&o.cloud), "input cloud (PCD, metres); also the first positional argument")
      ("reference-plane", po::value(&o.reference), "a,b,c,d: the reference plane a x + b y + c z + d = 0 in mm "
                                                   "(left-camera frame, as in rig files); default: the dominant plane")
      ("rig", po::value(&o.rig), "take the reference plane from this rig file")
      ("no-refine-reference", po::bool_switch(&o.no_refine), "use the given reference plane as it is (default: refit it on "
                                                             "the points within --reference-band of it)")
      ("json", po::bool_switch(&o.json), "print JSON instead of text")
      ("out,o", po::value(&o.out), "write the report to this file instead of stdout")
      ("verbose,v", po::bool_switch(&o.verbose), "let PCL print its own messages");
  po::options_description tune("Thresholds (mm unless stated)");
  tune.add_options()
      ("plane-threshold", po::value(&o.plane_threshold_mm)->default_value(o.plane_threshold_mm), "plane inlier band")
      ("cylinder-threshold", po::value(&o.cylinder_threshold_mm)->default_value(o.cylinder_threshold_mm), "cylinder inlier band")
      ("object-margin", po::value(&o.object_margin_mm)->default_value(o.object_margin_mm), "object = points farther than this (or 4x the reference plane's RMS) in front of the reference plane")
      ("both-sides", po::bool_switch(&o.both_sides), "object points may also lie behind the reference plane (plain moire's "
                                                    "wrapped readings)")
      ("reference-band", po::value(&o.band_mm)->default_value(o.band_mm), "points this close to a given reference plane refine it")
      ("max-faces", po::value(&o.max_faces)->default_value(o.max_faces)->notifier(moire_cli::atLeast<long long>("max-faces", 1)), "--plane: faces to fit among the object points")
      ("radius-min", po::value(&o.radius_min_mm)->default_value(o.radius_min_mm), "cylinder radius search limits")
      ("radius-max", po::value(&o.radius_max_mm)->default_value(o.radius_max_mm), "")
      ("normal-radius", po::value(&o.normal_radius_mm)->default_value(o.normal_radius_mm), "k-d tree normals: neighbourhood radius "
                                                                                          "(must reach the neighbouring stripes)")
      ("normal-weight", po::value(&o.normal_weight)->default_value(o.normal_weight), "weight of the normals' angle (rad) "
                                                                                    "against the distance (m) in the cylinder RANSAC, 0..1")
      ("normals", po::value(&o.normals)->default_value(o.normals), "auto | kd-tree | integral-image")
      ("cylinder-axis", po::value(&o.axis), "x,y,z: constrain the cylinder axis to this direction (within --eps-angle)")
      ("eps-angle", po::value(&o.eps_angle_deg)->default_value(o.eps_angle_deg), "degrees: parallel-face and axis tolerance")
      ("seed", po::value(&o.seed)->default_value(o.seed)->notifier(moire_cli::atLeast<long long>("seed", 0)), "RANSAC run (0: PCL's fixed seed; every value is repeatable)");
  po::options_description all;
  all.add(what).add(io).add(tune);
  po::positional_options_description pos;
  pos.add("cloud", 1);
  try {
    po::variables_map vm;
    po::store(po::command_line_parser(argc, argv).options(all).positional(pos).run(), vm);
    if (vm.count("help")) {
      std::cout << "moire_measure: shape measurement of a point cloud by RANSAC (PCL), reported in mm.\n\n"
                   "  moire_measure CLOUD.pcd [--plane] [--thickness] [--cylinder] [--width] [--json]\n"
                   "  moire_measure env2.pcd --thickness --reference-plane 0,0,-1,550\n\n"
                << all
                << "\nExit status: 0 when everything asked for was found, 3 when something was not (the report says\n"
                   "why), 2 for bad options, 1 for other errors (unreadable cloud, ...).\n";
      return 0;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "moire_measure: " << e.what() << " (see --help)\n";
    return 2;
  }
  if (!o.verbose) pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // results say what failed
  try {
    return run(o);
  } catch (const ParameterError& e) {
    std::cerr << "moire_measure: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_measure: " << e.what() << "\n";
    return 1;
  }
}
