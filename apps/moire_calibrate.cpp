// moire_calibrate: from calibration images to a rig file (CONVENTIONS.md).
//   moire_calibrate stereo    chessboard pairs -> cameras (M1 D1 M2 D2 R T), or OpenCV stereo_calib output
//   moire_calibrate projector stripe images of flat planes -> light planes / pinhole projector
#include "moire_pcl/calibration/projector_calibrator.h"
#include "moire_pcl/calibration/stereo_calibrator.h"
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/image_io.h"

#include "option_checks.h"

#include <boost/program_options.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

namespace po = boost::program_options;
using namespace moire_pcl;

namespace {

const char* kUsage =
    "moire_calibrate: calibration images to a rig file (YAML, mm; see CONVENTIONS.md).\n\n"
    "  moire_calibrate stereo --board 9x6 --square 25 --left 'DIR/left*.png' --right 'DIR/right*.png' --out rig.yml\n"
    "  moire_calibrate stereo --intrinsics intrinsics.yml --extrinsics extrinsics.yml --image-size 640x480 --out rig.yml\n"
    "  moire_calibrate projector --rig rig.yml --plane 420:L1.png,R1.png --plane 500:L2.png,R2.png\n"
    "                            --plane 610:L3.png,R3.png --out rig.yml\n\n"
    "Run 'moire_calibrate stereo --help' or 'moire_calibrate projector --help' for the options.\n";

// Images from a glob pattern ('DIR/left*.png') or a comma-separated list.
std::vector<std::string> imageList(const std::string& arg) {
  if (arg.find_first_of("*?[") != std::string::npos) return globFiles(arg);
  std::vector<std::string> v = splitList(arg);
  if (v.empty()) throw ParameterError("empty image list");
  return v;
}

int stereo(const std::vector<std::string>& args) {
  std::string board = "9x6", left, right, out, previews, intrinsics, extrinsics, image_size;
  double t_scale = 1.0;
  StereoCalibrator::Params p;
  bool sb = false, fix_aspect = false, zero_tangent = false, no_refine = false, quiet = false;
  po::options_description o("moire_calibrate stereo");
  o.add_options()
      ("help,h", "print this help")
      ("board", po::value(&board)->default_value(board), "inner corners per row x per column (a 10x7-square board is 9x6)")
      ("square", po::value(&p.square_mm)->default_value(p.square_mm), "square side, mm")
      ("left", po::value(&left), "left images: a glob pattern ('DIR/left*.png', sorted) or a comma-separated list")
      ("right", po::value(&right), "right images, the same way; pairs are formed in sorted order")
      ("out,o", po::value(&out), "rig file to write (cameras only)")
      ("previews", po::value(&previews), "write a corner preview per view (left | right) to DIR")
      ("sector-based", po::bool_switch(&sb), "findChessboardCornersSB instead of findChessboardCorners + cornerSubPix")
      ("distortion", po::value(&p.distortion_coefficients)->default_value(p.distortion_coefficients), "distortion coefficients: 0, 2 (k1 k2), 4 (k1 k2 p1 p2), 5 (+ k3) or 8 (rational)")
      ("fix-aspect", po::bool_switch(&fix_aspect), "fx = fy")
      ("zero-tangent", po::bool_switch(&zero_tangent), "no tangential distortion")
      ("no-refine", po::bool_switch(&no_refine), "keep the per-camera intrinsics fixed in stereoCalibrate")
      ("min-views", po::value(&p.min_views)->default_value(p.min_views), "usable pairs needed")
      ("intrinsics", po::value(&intrinsics), "import OpenCV stereo_calib output: intrinsics.yml (M1 D1 M2 D2)")
      ("extrinsics", po::value(&extrinsics), "... and extrinsics.yml (R T)")
      ("image-size", po::value(&image_size), "image size WxH for --intrinsics (default: from the first --left image)")
      ("t-scale", po::value(&t_scale)->default_value(t_scale), "import: factor from stereo_calib's T units to mm (its square size)")
      ("quiet,q", po::bool_switch(&quiet), "print nothing but errors");
  po::variables_map vm;
  po::store(po::command_line_parser(args).options(o).run(), vm);
  if (vm.count("help")) {
    std::cout << "Stereo cameras from chessboard image pairs (Zhang: calibrateCamera per camera, then stereoCalibrate),\n"
                 "or from OpenCV stereo_calib's intrinsics.yml + extrinsics.yml.\n\n"
              << o;
    return 0;
  }
  po::notify(vm);
  if (out.empty()) throw ParameterError("--out RIG.yml is required");
  if (!intrinsics.empty() || !extrinsics.empty()) {
    if (intrinsics.empty() || extrinsics.empty()) throw ParameterError("--intrinsics and --extrinsics go together");
    cv::Size size;
    if (!image_size.empty()) size = parseSize(image_size, "--image-size");
    else if (!left.empty()) size = readGrayImage(imageList(left).front()).size();
    else throw ParameterError("--image-size WxH is needed (stereo_calib stores no image size), or give --left images");
    const StereoMoireRig rig = importOpenCvStereoCalibration(intrinsics, extrinsics, size, t_scale);
    rig.save(out);
    if (!quiet)
      std::printf("imported %s + %s: %dx%d, left fx %.3f fy %.3f, right fx %.3f fy %.3f, baseline %.4f mm\nwrote %s\n",
                  intrinsics.c_str(), extrinsics.c_str(), size.width, size.height, rig.left().fx(), rig.left().fy(),
                  rig.right().fx(), rig.right().fy(), rig.baseline(), out.c_str());
    return 0;
  }
  if (left.empty() || right.empty()) throw ParameterError("--left and --right images are required (or --intrinsics/--extrinsics)");
  p.board.board_size = parseSize(board, "--board");
  p.board.sector_based = sb;
  p.fix_aspect_ratio = fix_aspect;
  p.zero_tangent_distortion = zero_tangent;
  p.refine_intrinsics = !no_refine;
  const StereoCalibrator cal(p);
  const std::vector<std::string> L = imageList(left), R = imageList(right);
  if (L.size() != R.size())
    throw CalibrationError("'" + left + "' gives " + std::to_string(L.size()) + " images but '" + right + "' gives " +
                           std::to_string(R.size()) + "; the views are pairs, so the counts must be equal");
  std::vector<cv::Mat> li, ri;
  for (const auto& f : L) li.push_back(readGrayImage(f));
  for (const auto& f : R) ri.push_back(readGrayImage(f));
  const StereoCalibrationResult r = cal.calibrate(li, ri, L, R);
  if (!quiet) std::cout << r.report();
  OutputFiles outputs;  // the previews go again if the rig file cannot be written
  if (!previews.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(previews, ec);
    if (ec || !std::filesystem::is_directory(previews)) throw IoError("cannot create folder '" + previews + "'");
    for (size_t i = 0; i < r.views.size(); ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "view_%02zu.png", i + 1);
      const std::string path = (std::filesystem::path(previews) / name).string();
      writeImageAtomic(path, drawCalibrationView(li[i], ri[i], r.views[i], p.board.board_size));
      outputs.add(path);
    }
    if (!quiet) std::cout << "wrote " << r.views.size() << " corner previews to " << previews << "/\n";
  }
  r.rig.save(out);
  outputs.commit();
  if (!quiet) std::cout << "wrote " << out << "\n";
  return 0;
}

int projector(const std::vector<std::string>& args) {
  std::string rig_path, out, board = "9x6", projector_size, model = "auto", near;
  std::vector<std::string> planes;
  double square = 25.0;
  int reference = 0;
  bool quiet = false;
  ProjectorCalibrator::Params p;
  po::options_description o("moire_calibrate projector");
  o.add_options()
      ("help,h", "print this help")
      ("rig", po::value(&rig_path), "rig file with the calibrated cameras (its projector, if any, is replaced)")
      ("plane", po::value(&planes)->composing(),
       "a plane view, repeat for each: DIST:LEFT.png,RIGHT.png for a plane at z = DIST mm in front of the left camera "
       "(perpendicular to its axis), or board=BOARD.png:LEFT.png,RIGHT.png for a plane whose pose a chessboard on it "
       "gives, seen by the left camera in BOARD.png; one of LEFT/RIGHT may be left out")
      ("out,o", po::value(&out), "rig file to write (may be --rig itself)")
      ("board", po::value(&board)->default_value(board), "board=: inner corners")
      ("square", po::value(&square)->default_value(square)->notifier(moire_cli::above("square", 0.0)), "board=: square side, mm")
      ("projector-size", po::value(&projector_size), "projector resolution WxH (default 1024x768)")
      ("projector-focal", po::value(&p.projector_focal_px), "projector focal length, px (default: from --pattern-period, else the width)")
      ("pattern-period", po::value(&p.pattern_period_px), "known stripe period, projector px (then the focal length is found)")
      ("max-model-rms", po::value(&p.max_model_rms_mm)->default_value(p.max_model_rms_mm), "use the pinhole model when its RMS is at most this, mm")
      ("projector-near", po::value(&near), "rough projector centre X,Y,Z in the left-camera frame, mm: decides plane sets "
       "that geometry cannot (two parallel planes)")
      ("projector-near-tolerance", po::value(&p.centre_hint_tolerance_mm)->default_value(p.centre_hint_tolerance_mm),
       "how far the projector may be from --projector-near, mm")
      ("model", po::value(&model)->default_value(model), "auto | pinhole | planes: what to write into the rig")
      ("reference", po::value(&reference)->default_value(reference), "make plane view N (1-based) the rig's reference plane (0 = keep)")
      ("quiet,q", po::bool_switch(&quiet), "print nothing but errors");
  po::variables_map vm;
  po::store(po::command_line_parser(args).options(o).run(), vm);
  if (vm.count("help")) {
    std::cout << "The projector from stripe images of flat planes of known pose: light planes (each stripe edge's 3D\n"
                 "points fitted by a plane) and, where it fits, the pinhole projector (pose, pattern period, duty, offset).\n"
                 "Use three or more plane distances, not in simple ratios (e.g. 420, 500, 610 mm), or a tilted board plane.\n\n"
              << o;
    return 0;
  }
  po::notify(vm);
  if (rig_path.empty()) throw ParameterError("--rig RIG.yml (the calibrated cameras) is required");
  if (out.empty()) throw ParameterError("--out RIG.yml is required");
  if (planes.empty()) throw ParameterError("give the plane views with --plane DIST:LEFT.png,RIGHT.png (at least two)");
  if (!projector_size.empty()) {
    const cv::Size s = parseSize(projector_size, "--projector-size");
    p.projector_width = s.width;
    p.projector_height = s.height;
  }
  if (!near.empty()) {
    const std::vector<std::string> c = splitList(near);
    char* end = nullptr;
    if (c.size() != 3) throw ParameterError("--projector-near must be X,Y,Z in mm, got '" + near + "'");
    for (int i = 0; i < 3; ++i) {
      p.centre_hint_mm[i] = std::strtod(c[i].c_str(), &end);
      if (end == c[i].c_str() || *end != '\0') throw ParameterError("--projector-near must be X,Y,Z in mm, got '" + near + "'");
    }
    p.use_centre_hint = true;
  }
  if (model == "auto") p.output = ProjectorCalibrator::Params::Output::Auto;
  else if (model == "pinhole") p.output = ProjectorCalibrator::Params::Output::Pinhole;
  else if (model == "planes") p.output = ProjectorCalibrator::Params::Output::LightPlanes;
  else throw ParameterError("--model must be auto, pinhole or planes, got '" + model + "'");
  const StereoMoireRig cams = StereoMoireRig::load(rig_path);
  ChessboardDetector::Params bp;
  bp.board_size = parseSize(board, "--board");
  std::vector<PlaneObservation> obs;
  for (const std::string& spec : planes) {
    const auto colon = spec.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size())
      throw ParameterError("--plane '" + spec + "': expected DIST:LEFT.png,RIGHT.png or board=BOARD.png:LEFT.png,RIGHT.png");
    const std::string where = spec.substr(0, colon);
    const std::vector<std::string> imgs = splitList(spec.substr(colon + 1));
    if (imgs.empty() || imgs.size() > 2)
      throw ParameterError("--plane '" + spec + "': one or two images (left,right) after the ':'");
    PlaneObservation po;
    po.name = spec;
    if (where.rfind("board=", 0) == 0) {
      const BoardPlane b = planeFromBoard(cams.left(), readGrayImage(where.substr(6)), bp, square);
      po.plane = b.plane;
      if (!quiet)
        std::printf("board plane from %s: normal (%.4f, %.4f, %.4f), distance %.2f mm, corner RMS %.3f px\n",
                    where.substr(6).c_str(), b.plane[0], b.plane[1], b.plane[2], b.plane[3], b.rms_px);
    } else {
      char* end = nullptr;
      const double z = std::strtod(where.c_str(), &end);
      if (end == where.c_str() || *end != '\0')
        throw ParameterError("--plane '" + spec + "': '" + where + "' is neither a distance in mm nor board=IMAGE");
      po.plane = planeAtDistance(z);
    }
    po.left = readGrayImage(imgs[0]);
    if (imgs.size() == 2) po.right = readGrayImage(imgs[1]);
    obs.push_back(std::move(po));
  }
  if (reference < 0 || reference > static_cast<int>(obs.size()))
    throw ParameterError("--reference must be 0 or a plane view number (1.." + std::to_string(obs.size()) + ")");
  const ProjectorCalibrationResult r = ProjectorCalibrator(p).calibrate(cams, obs);
  StereoMoireRig rig = r.rig;
  if (reference > 0) rig.setReferencePlane(obs[reference - 1].plane);
  rig.validate();
  if (!quiet) std::cout << r.report();
  rig.save(out);
  if (!quiet) std::cout << "wrote " << out << " (" << (r.pinhole ? "pinhole projector" : "light planes") << ", "
                        << rig.lightPlanes().size() << " light planes)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  if (cmd.empty() || cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::cout << kUsage;
    return cmd.empty() ? 2 : 0;
  }
  const std::vector<std::string> args(argv + 2, argv + argc);
  try {
    if (cmd == "stereo") return stereo(args);
    if (cmd == "projector") return projector(args);
    std::cerr << "moire_calibrate: unknown command '" << cmd << "' (stereo or projector; see --help)\n";
    return 2;
  } catch (const po::error& e) {
    std::cerr << "moire_calibrate: " << e.what() << " (see moire_calibrate " << cmd << " --help)\n";
    return 2;
  } catch (const ParameterError& e) {
    std::cerr << "moire_calibrate: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_calibrate: " << e.what() << "\n";
    return 1;
  }
}
