// moire_scan: one frame to a point cloud, from image files and a rig file, or from the built-in
// virtual rig (--simulate). See ../shared/CONVENTIONS.md "Command line".
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/ground_truth_evaluator.h"
#include "moire_pcl/fringe/gray_code_decoder.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/cloud_io.h"
#include "moire_pcl/io/image_io.h"
#include "moire_pcl/reconstruction/moire_profilometry.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"
#include "moire_pcl/simulation/paper_scenes.h"

#include "option_checks.h"

#include <boost/program_options.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

namespace po = boost::program_options;
using namespace moire_pcl;

namespace {

struct Options {
  std::string rig, left, right, out, simulate, method = "stereo-moire", depth = "fused";
  std::string reference, moire_camera = "left", depth_png, preview, save_images, point_type = "xyzi";
  std::string white, black;  // "L.png,R.png"
  std::string pattern = "stripes";
  bool ascii = false, unorganized = false, quiet = false;
  double min_depth = 150, max_depth = 3000, gate_sigmas = 4.0, gamma = 0;
  long long seed = 1;  // signed: see option_checks.h
  PaperSceneParams scene;
};

void printSummary(const std::string& what, const std::vector<EdgeMatch>& matches, double ms) {
  std::cout << what << ": " << matches.size() << " points in " << ms << " ms\n";
}

int run(Options o) {
  const bool sim = !o.simulate.empty();
  if (o.out.empty()) throw ParameterError("--out CLOUD.pcd is required");
  cloudFormatFor(o.out);  // .pcd or .ply, refused before any work is done
  if (o.method != "stereo-moire" && o.method != "moire")
    throw ParameterError("--method must be 'stereo-moire' or 'moire', got '" + o.method + "'");
  if (o.point_type != "xyz" && o.point_type != "xyzi")
    throw ParameterError("--point-type must be 'xyz' or 'xyzi'");
  if (o.moire_camera != "left" && o.moire_camera != "right")
    throw ParameterError("--moire-camera must be 'left' or 'right'");
  if (o.unorganized && (!o.depth_png.empty() || !o.preview.empty()))  // before any work is done
    throw ParameterError("--depth-png and --preview need an organized cloud (drop --unorganized)");
  const bool moire = o.method == "moire";
  if (sim) {
    o.scene.rig.pattern = patternTypeFromString(o.pattern);
    if (moire && o.scene.rig.pattern == PatternType::Sinusoid)
      throw ParameterError("--method moire reads one stripe image; use --pattern stripes");
  }
  const bool use_right = o.moire_camera == "right";
  OutputFiles outputs;  // all or none: a failure anywhere below removes what this run wrote

  StereoMoireRig rig;
  StereoFrame frame;
  cv::Mat reference;
  std::unique_ptr<VirtualRig> vr;
  std::optional<SimulatedSetup> setup;
  if (sim) {
    if (!o.rig.empty() || !o.left.empty() || !o.right.empty())
      throw ParameterError("--simulate replaces --rig/--left/--right; give one or the other");
    setup = makePaperScene(o.simulate, o.scene);
    rig = setup->rig;
    vr = std::make_unique<VirtualRig>(setup->rig, setup->scene, setup->imaging);
    if (!o.quiet) std::cout << "virtual rig: " << setup->name << " (" << setup->description << ")\n";
    frame = vr->render(0);
    if (moire) {
      VirtualRig ref_rig(setup->rig, setup->reference_scene, setup->imaging);
      reference = ref_rig.renderImage(use_right ? CameraId::Right : CameraId::Left, 0, setup->imaging.seed + 1000);
    }
    if (!o.save_images.empty()) {
      namespace fs = std::filesystem;
      std::error_code ec;
      fs::create_directories(o.save_images, ec);
      if (ec || !fs::is_directory(o.save_images)) throw IoError("cannot create folder '" + o.save_images + "'");
      const fs::path d(o.save_images);
      auto image = [&](const char* name, const cv::Mat& img) {
        writeImageAtomic((d / name).string(), img);
        outputs.add((d / name).string());
      };
      if (frame.left.size() == 1) {
        image("left.png", frame.left.front());
        image("right.png", frame.right.front());
      } else {  // phase steps: left_0.png, left_1.png, ...
        for (size_t k = 0; k < frame.left.size(); ++k) {
          image(("left_" + std::to_string(k) + ".png").c_str(), frame.left[k]);
          image(("right_" + std::to_string(k) + ".png").c_str(), frame.right[k]);
        }
      }
      VirtualRig ref_rig(setup->rig, setup->reference_scene, setup->imaging);
      image("reference_left.png", ref_rig.renderImage(CameraId::Left, 0, setup->imaging.seed + 1000));
      image("reference_right.png", ref_rig.renderImage(CameraId::Right, 0, setup->imaging.seed + 1001));
      setup->rig.save((d / "rig.yml").string());
      outputs.add((d / "rig.yml").string());
      if (!o.quiet) std::cout << "saved images and rig file to " << o.save_images << "/\n";
    }
  } else {
    if (o.rig.empty()) throw ParameterError("--rig RIG.yml is required (or --simulate SCENE)");
    rig = StereoMoireRig::load(o.rig);
    if (o.left.empty() || o.right.empty()) throw ParameterError("--left and --right images are required");
    frame = loadStereoFrame(splitList(o.left), splitList(o.right), rig.left().imageSize());
    if (!o.white.empty() || !o.black.empty()) {
      const auto w = splitList(o.white), b = splitList(o.black);
      if (w.size() != 2 || b.size() != 2)
        throw ParameterError("--white and --black each take LEFT.png,RIGHT.png (both are needed to normalise)");
      for (auto& img : frame.left) img = normalizeStripes(img, readGrayImage(w[0]), readGrayImage(b[0]));
      for (auto& img : frame.right) img = normalizeStripes(img, readGrayImage(w[1]), readGrayImage(b[1]));
    }
    if (moire) {
      if (o.reference.empty()) throw ParameterError("--method moire needs --reference REF.png (the bare reference plane)");
      reference = readGrayImage(o.reference);
    }
  }

  const auto t0 = std::chrono::steady_clock::now();
  std::vector<EdgeMatch> matches;
  pcl::PointCloud<pcl::PointXYZI> cloud_i;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  std::unique_ptr<StereoRectification> rect;
  std::string method_name;
  if (moire) {
    MoireProfilometry::Params p;
    p.use_right_camera = use_right;
    p.min_depth_mm = o.min_depth;
    p.max_depth_mm = o.max_depth;
    MoireProfilometry m(rig, p);
    m.setReference(reference);
    MoireProfilometry::Workspace ws;
    if (o.point_type == "xyzi") m.reconstruct(frame, cloud_i, ws);
    else m.reconstruct(frame, cloud, ws);
    matches = ws.matches();
    rect = std::make_unique<StereoRectification>(rig, p.rectification);
  } else {
    // Stereo-moire with a calibrated projector; cameras-only stripe stereo (eq. 4) without one.
    StereoReconstructor::Params p;
    p.min_depth_mm = o.min_depth;
    p.max_depth_mm = o.max_depth;
    p.organized = !o.unorganized;
    p.stereo_moire.depth = depthModeFromString(o.depth);
    p.stereo_moire.gate_sigmas = o.gate_sigmas;
    p.phase.depth = p.stereo_moire.depth;
    p.phase.decoder.gamma = o.gamma;
    const auto rec = StereoReconstructor::create(rig, p);
    const auto ws = rec->createWorkspace();
    if (o.point_type == "xyzi") rec->reconstruct(frame, cloud_i, *ws);
    else rec->reconstruct(frame, cloud, *ws);
    matches = ws->matches();
    rect = std::make_unique<StereoRectification>(rec->rectification());
    method_name = rec->methodName();
    if (!o.quiet) {
      const std::string search = rec->searchSummary();
      std::cout << rec->summary(*ws) << (search.empty() ? "" : "; " + search) << "\n";
    }
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const std::string what = moire ? "plain moire" : method_name;
  if (!o.quiet) printSummary(what, matches, ms);

  const bool phase = rig.hasProjector() && rig.projector().pattern().type == PatternType::Sinusoid;
  if (sim && !o.quiet && phase) {
    // Dense: a point per pixel, judged by the projector column of the surface its pixel sees.
    GroundTruthEvaluator ev(*vr, *rect);
    const DenseReport r = ev.evaluateDense(matches);
    std::printf("vs ground truth: distance to the true surface RMS %.3f mm, median %.3f mm, p99 %.3f mm, "
                "max %.3f mm; wrong fringe order %zu (%.3f %%; within 3 px of depth edges %.2f %%); coverage of "
                "pixels both cameras see lit %.1f %% (%zu of %zu)\n",
                r.rms_mm, r.median_mm, r.p99_mm, r.max_mm, r.wrong_order, 100.0 * r.wrongOrderRatio(),
                100.0 * r.nearEdgeWrongRatio(), 100.0 * r.coverage(), r.found, r.eligible);
  } else if (sim && !o.quiet && vr->rig().hasProjector()) {
    GroundTruthEvaluator ev(*vr, *rect);
    const AccuracyReport r = ev.evaluate(matches);
    std::printf("vs ground truth: distance to the true surface RMS %.3f mm, median %.3f mm, p99 %.3f mm, "
                "max %.3f mm; depth bias %+.3f mm; wrong fringe order %zu (%.3f %%), off-plane edges %zu; "
                "coverage of edges both cameras see lit %.1f %% (%zu of %zu)\n",
                r.rms_mm, r.median_mm, r.p99_mm, r.max_mm, r.mean_depth_error_mm, r.wrong_order,
                100.0 * r.wrongOrderRatio(), r.off_plane, 100.0 * r.coverage(), r.truth_found, r.truth_edges);
  }

  if (o.point_type == "xyzi") saveCloudAtomic(o.out, cloud_i, !o.ascii);
  else saveCloudAtomic(o.out, cloud, !o.ascii);
  outputs.add(o.out);
  if (!o.depth_png.empty() || !o.preview.empty()) {
    const cv::Mat depth = colorizeDepth(o.point_type == "xyzi" ? depthImage(cloud_i) : depthImage(cloud), 0, 0, 2);
    if (!o.depth_png.empty()) {
      writeImageAtomic(o.depth_png, depth);
      outputs.add(o.depth_png);
    }
    if (!o.preview.empty()) {
      writeImageAtomic(o.preview, makePreview(frame.left.front(), frame.right.front(), depth,
                                              what + std::string(", depth (near = red)")));
      outputs.add(o.preview);
    }
  }
  outputs.commit();
  if (!o.quiet) std::cout << "wrote " << o.out << (o.depth_png.empty() ? "" : ", " + o.depth_png)
                          << (o.preview.empty() ? "" : ", " + o.preview) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  po::options_description io("Input and output");
  io.add_options()
      ("help,h", "print this help")
      ("rig", po::value(&o.rig), "rig file (YAML, CONVENTIONS.md)")
      ("left", po::value(&o.left), "left image(s), comma-separated for phase shifting")
      ("right", po::value(&o.right), "right image(s)")
      ("out,o", po::value(&o.out), "output cloud: .pcd (PCD) or .ply (PLY), binary unless --ascii")
      ("simulate", po::value(&o.simulate), "run on the built-in virtual rig and scene SCENE")
      ("method", po::value(&o.method)->default_value(o.method), "stereo-moire | moire (plain projection moire)")
      ("depth", po::value(&o.depth)->default_value(o.depth), "fused | projector | stereo (eq. 4)")
      ("reference", po::value(&o.reference), "plain moire: image of the bare reference plane")
      ("white", po::value(&o.white), "white frames LEFT.png,RIGHT.png: normalise the stripes (with --black)")
      ("black", po::value(&o.black), "black frames LEFT.png,RIGHT.png")
      ("moire-camera", po::value(&o.moire_camera)->default_value(o.moire_camera), "plain moire: left | right")
      ("depth-png", po::value(&o.depth_png), "also write a colour-mapped depth image (PNG)")
      ("preview", po::value(&o.preview), "also write a panel: left | right | depth (PNG)")
      ("point-type", po::value(&o.point_type)->default_value(o.point_type), "xyz | xyzi")
      ("ascii", po::bool_switch(&o.ascii), "write ASCII PCD or PLY")
      ("unorganized", po::bool_switch(&o.unorganized), "only valid points (default: organized, NaN holes)")
      ("min-depth", po::value(&o.min_depth)->default_value(o.min_depth), "working range, mm")
      ("max-depth", po::value(&o.max_depth)->default_value(o.max_depth), "working range, mm")
      ("gate-sigmas", po::value(&o.gate_sigmas)->default_value(o.gate_sigmas), "match gate in sigmas of the edge uncertainty")
      ("gamma", po::value(&o.gamma)->default_value(o.gamma), "phase shifting: projector gamma to correct (0 = measure it, needs 4+ steps; 1 = linear)")
      ("quiet,q", po::bool_switch(&o.quiet), "print nothing but errors");
  po::options_description simo("Virtual rig (--simulate)");
  auto& s = o.scene;
  simo.add_options()
      ("pattern", po::value(&o.pattern)->default_value(o.pattern), "stripes (single shot) | sinusoid (phase shifting)")
      ("steps", po::value(&s.rig.steps)->default_value(s.rig.steps)->notifier(moire_cli::atLeast<int>("steps", 3)), "phase steps N (--pattern sinusoid)")
      ("baseline", po::value(&s.rig.baseline_mm)->default_value(s.rig.baseline_mm), "camera distance, mm")
      ("fringe-width", po::value(&s.rig.fringe_width_mm)->default_value(s.rig.fringe_width_mm), "fringe period on the reference plane, mm")
      ("reference-distance", po::value(&s.rig.reference_distance_mm)->default_value(s.rig.reference_distance_mm), "reference plane distance, mm")
      ("plane-distance", po::value(&s.plane_distance_mm)->default_value(s.plane_distance_mm), "paper-plane: plane distance, mm")
      ("noise", po::value(&s.imaging.read_noise_gl)->default_value(s.imaging.read_noise_gl), "read noise sigma, grey levels")
      ("shot-noise", po::value(&s.imaging.electrons_per_gl)->default_value(s.imaging.electrons_per_gl), "photo-electrons per grey level (0 = no shot noise)")
      ("ambient", po::value(&s.imaging.ambient_level_gl)->default_value(s.imaging.ambient_level_gl), "ambient light, grey levels on white")
      ("projector-level", po::value(&s.imaging.projector_level_gl)->default_value(s.imaging.projector_level_gl), "projector light, grey levels on white")
      ("projector-gamma", po::value(&s.imaging.projector_gamma)->default_value(s.imaging.projector_gamma), "projector response gamma, 1-5 (sinusoid patterns)")
      ("blur", po::value(&s.imaging.camera_blur_px)->default_value(s.imaging.camera_blur_px), "camera lens blur sigma, px")
      ("supersampling", po::value(&s.imaging.supersampling)->default_value(s.imaging.supersampling), "rays per pixel side")
      ("bit-depth", po::value(&s.imaging.bit_depth)->default_value(s.imaging.bit_depth), "8 | 16")
      ("seed", po::value(&o.seed)->default_value(static_cast<long long>(s.imaging.seed))->notifier(moire_cli::atLeast<long long>("seed", 0)), "noise seed")
      ("save-images", po::value(&o.save_images), "write the rendered images, reference images and rig.yml to DIR");
  po::options_description all;
  all.add(io).add(simo);
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, all), vm);
    if (vm.count("help")) {
      std::cout << "moire_scan: one stereo-moire frame to a point cloud (PCD, metres).\n\n"
                   "  moire_scan --rig RIG.yml --left L.png --right R.png --out CLOUD.pcd\n"
                   "  moire_scan --simulate SCENE --out CLOUD.pcd\n\n"
                << all << "\nBuilt-in scenes:\n" << describePaperScenes();
      return 0;
    }
    po::notify(vm);
    s.imaging.seed = static_cast<std::uint64_t>(o.seed);
  } catch (const po::error& e) {
    std::cerr << "moire_scan: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    return run(o);
  } catch (const ParameterError& e) {
    std::cerr << "moire_scan: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_scan: " << e.what() << "\n";
    return 1;
  }
}
