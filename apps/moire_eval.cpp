// moire_eval: scores the single-shot reconstruction on the random scene family
// (simulation/random_scenes.h, evaluation/family_evaluation.h): a line per scene, the
// distribution, and optionally a Markdown report with a coverage histogram (PNG) and a CSV.
// See ../shared/CONVENTIONS.md "Command line".
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/family_evaluation.h"
#include "moire_pcl/evaluation/row_picture.h"
#include "moire_pcl/simulation/virtual_rig.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/io/image_io.h"

#include "option_checks.h"

#include <boost/program_options.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

namespace po = boost::program_options;
namespace fs = std::filesystem;
using namespace moire_pcl;

namespace {

struct Options {
  long long family = 0, seed = 1, scene_seed = -1;  // signed: see option_checks.h
  std::string method = "both", report, csv, save_images, row_picture, columns;
  long long row = -1;
  bool quick = false, quiet = false, verbose = false, seed_given = false;
  int supersampling = 0;  // 0 = the family's
  double min_period = 0, max_period = 0;  // 0 = the family's
  long long worst = 5;
};

std::string percent(double ratio, int decimals = 1) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f %%", decimals, 100 * ratio);
  return b;
}
std::string mm(double v, int decimals = 3) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f mm", decimals, v);
  return b;
}

void printScene(const std::vector<SceneScore>& scores, bool verbose) {
  if (scores.empty()) return;
  std::cout << "seed " << scores.front().seed << ": " << scores.front().description << "\n";
  for (const SceneScore& s : scores) {
    std::printf("  %-13s coverage %6s (%zu of %zu), wrong %7s (%zu of %zu), RMS %s (correct %s); render %.2f s, "
                "match %.1f ms, score %.2f s\n",
                s.method.c_str(), percent(s.coverage).c_str(), s.truth_found, s.truth_edges,
                percent(s.wrong_ratio, 2).c_str(), s.wrong, s.points, mm(s.rms_mm).c_str(),
                mm(s.rms_correct_mm).c_str(), s.render_s, 1e3 * s.reconstruct_s, s.evaluate_s);
    if (verbose) std::cout << "                " << s.summary << "\n";
  }
  std::cout.flush();
}

void printDistribution(const FamilyReport& r) {
  const FamilyDistribution& d = r.distribution;
  std::cout << r.method << " over " << d.scenes << " scenes: coverage median " << percent(d.median_coverage)
            << ", 5th percentile " << percent(d.p5_coverage) << "; wrong median " << percent(d.median_wrong_ratio, 2)
            << ", max " << percent(d.max_wrong_ratio, 2) << ", all points " << percent(d.pooled_wrong_ratio, 2)
            << "; RMS median " << mm(d.median_rms_mm) << " (correct "
            << mm(d.median_rms_correct_mm) << ")\n  worst coverage:";
  for (std::size_t i : d.worst_by_coverage)
    std::cout << " " << r.scenes[i].seed << " (" << percent(r.scenes[i].coverage) << ")";
  std::cout << "\n  worst wrong:";
  for (std::size_t i : d.worst_by_wrong)
    std::cout << " " << r.scenes[i].seed << " (" << percent(r.scenes[i].wrong_ratio, 2) << ")";
  std::cout << "\n  coverage histogram (0-10 % ... 90-100 %):";
  for (std::size_t c : d.coverage_histogram) std::cout << " " << c;
  std::cout << "\n";
}

// The folder a file goes into must exist: checked before the (long) run, not after it.
void requireParentFolder(const std::string& path, const std::string& option) {
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent))
    throw ParameterError("--" + option + ": folder '" + parent.string() + "' does not exist");
}

int run(const Options& o, const std::string& family_flags) {
  const bool one = o.scene_seed >= 0;
  if (one == (o.family > 0)) throw ParameterError("give either --family N (with --seed S) or --scene-seed K");
  if (one && o.seed_given) throw ParameterError("--seed is the first seed of --family; one scene is --scene-seed K alone");
  if (!o.save_images.empty() && !one) throw ParameterError("--save-images needs --scene-seed K (one scene)");
  if (!o.row_picture.empty() && (!one || o.row < 0))
    throw ParameterError("--row-picture needs --scene-seed K (one scene) and --row V");
  if (!o.row_picture.empty()) requireParentFolder(o.row_picture, "row-picture");
  RowPictureParams row_picture;
  if (!o.row_picture.empty()) {
    row_picture.row = static_cast<int>(o.row);
    if (!o.columns.empty()) {
      char comma = 0;
      std::istringstream in(o.columns);
      if (!(in >> row_picture.x_begin >> comma >> row_picture.x_end) || comma != ',' || !in.eof())
        throw ParameterError("--columns must be A,B (first column, one past the last), got '" + o.columns + "'");
    }
  }
  if (o.method != "stereo-moire" && o.method != "stripe-stereo" && o.method != "both")
    throw ParameterError("--method must be 'stereo-moire', 'stripe-stereo' or 'both', got '" + o.method + "'");
  if (!o.report.empty()) requireParentFolder(o.report, "report");
  if (!o.csv.empty()) requireParentFolder(o.csv, "csv");

  FamilyEvaluationParams params;
  params.family = o.quick ? RandomFamilyParams::quick() : RandomFamilyParams();
  if (o.supersampling > 0) params.family.supersampling = o.supersampling;
  if (o.min_period > 0) params.family.min_period_image_px = o.min_period;
  if (o.max_period > 0) params.family.max_period_image_px = o.max_period;
  params.family.validate();
  params.worst_count = static_cast<std::size_t>(o.worst);
  std::vector<FamilyMethod> methods;
  if (o.method != "stripe-stereo") methods.push_back(rigMethod(FamilyRig::Calibrated));
  if (o.method != "stereo-moire") methods.push_back(rigMethod(FamilyRig::CamerasOnly));
  OutputFiles outputs;  // all or none: a failure anywhere below removes what this run wrote

  std::vector<FamilyReport> reports;
  const std::uint64_t first = static_cast<std::uint64_t>(one ? o.scene_seed : o.seed);
  if (one) {
    const RenderedRandomScene scene = renderRandomScene(first, params.family);
    if (!o.save_images.empty()) {
      std::error_code ec;
      fs::create_directories(o.save_images, ec);
      if (ec || !fs::is_directory(o.save_images)) throw IoError("cannot create folder '" + o.save_images + "'");
      const fs::path d(o.save_images);
      auto image = [&](const char* name, const cv::Mat& img) {
        writeImageAtomic((d / name).string(), img);
        outputs.add((d / name).string());
      };
      image("left.png", scene.frame.left.front());
      image("right.png", scene.frame.right.front());
      scene.setup.rig.save((d / "rig.yml").string());
      outputs.add((d / "rig.yml").string());
      camerasOnly(scene.setup.rig).save((d / "rig-cameras-only.yml").string());
      outputs.add((d / "rig-cameras-only.yml").string());
      if (!o.quiet) {
        auto range = [](const WorkingRange& w) {
          std::ostringstream s;
          s << " --min-depth " << w.min_depth_mm << " --max-depth " << w.max_depth_mm;
          return s.str();
        };
        const std::string imgs = " --left " + (d / "left.png").string() + " --right " + (d / "right.png").string();
        std::cout << "saved left.png, right.png, rig.yml, rig-cameras-only.yml to " << o.save_images << "/\n"
                  << "  moire_scan --rig " << (d / "rig.yml").string() << imgs << range(scene.info.stereo_moire)
                  << " --out cloud.pcd\n"
                  << "  moire_scan --rig " << (d / "rig-cameras-only.yml").string() << imgs
                  << range(scene.info.cameras_only) << " --out cloud.pcd\n";
      }
    }
    if (!o.row_picture.empty()) {
      // The stereo-moire reconstruction of the scene at its working range, as the family runs it.
      const StereoMoireReconstructor rec(
          scene.setup.rig, StereoMoireReconstructor::Params(withWorkingRange(scene.info.stereo_moire), StereoMoireParams()));
      StereoMoireReconstructor::Workspace ws;
      rec.compute(scene.frame, ws);
      const VirtualRig vr(scene.setup.rig, scene.setup.scene, scene.setup.imaging);
      const GroundTruthEvaluator truth(vr, rec.rectification());
      row_picture.period_px = scene.setup.rig.projector().pattern().period_px;
      writeImageAtomic(o.row_picture, drawRowAssignment(rec, ws, row_picture, &truth));
      outputs.add(o.row_picture);
      if (!o.quiet) std::cout << "wrote " << o.row_picture << " (row " << o.row << ")\n";
    }
    std::vector<SceneScore> scores = scoreScene(scene, methods);
    if (!o.quiet) printScene(scores, o.verbose);
    for (std::size_t m = 0; m < methods.size(); ++m) {
      FamilyReport r;
      r.method = methods[m].name;
      r.first_seed = first;
      r.family = params.family;
      r.scenes.push_back(std::move(scores[m]));
      r.distribution = summarize(r.scenes, params.worst_count);
      r.seconds = r.scenes.front().render_s + r.scenes.front().reconstruct_s + r.scenes.front().evaluate_s;
      reports.push_back(std::move(r));
    }
  } else {
    if (!o.quiet) params.progress = [&o](const std::vector<SceneScore>& s) { printScene(s, o.verbose); };
    reports = evaluateFamily(first, static_cast<std::size_t>(o.family), methods, params);
  }
  if (!o.quiet) {
    std::cout << "\n";
    for (const FamilyReport& r : reports) printDistribution(r);
  }

  if (!o.report.empty()) {
    const std::string stem = o.report.size() > 3 && o.report.compare(o.report.size() - 3, 3, ".md") == 0
                                 ? o.report.substr(0, o.report.size() - 3)
                                 : o.report;
    const std::string png = stem + "-coverage.png";
    std::ostringstream generated;
    generated << family_flags << (one ? " --scene-seed " + std::to_string(first)
                                      : " --family " + std::to_string(o.family) + " --seed " + std::to_string(first))
              << " --method " << o.method;
    writeImageAtomic(png, drawCoverageHistogram(reports));
    outputs.add(png);
    writeTextFileAtomic(o.report, familyMarkdown(reports, generated.str(), family_flags,
                                                 fs::path(png).filename().string()));
    outputs.add(o.report);
  }
  if (!o.csv.empty()) {
    writeTextFileAtomic(o.csv, familyCsv(reports));
    outputs.add(o.csv);
  }
  outputs.commit();
  if (!o.quiet && (!o.report.empty() || !o.csv.empty()))
    std::cout << "wrote" << (o.report.empty() ? "" : " " + o.report) << (o.csv.empty() ? "" : " " + o.csv) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  po::options_description opts("Options");
  opts.add_options()
      ("help,h", "print this help")
      ("family", po::value(&o.family)->notifier(moire_cli::atLeast<long long>("family", 1)), "number of scenes N")
      ("seed", po::value(&o.seed)->default_value(o.seed)->notifier(moire_cli::atLeast<long long>("seed", 0)),
       "first scene seed S (scenes S .. S+N-1)")
      ("scene-seed", po::value(&o.scene_seed)->notifier(moire_cli::atLeast<long long>("scene-seed", 0)),
       "evaluate the one scene K (e.g. a worst scene of a report)")
      ("method", po::value(&o.method)->default_value(o.method), "stereo-moire | stripe-stereo | both")
      ("quick", po::bool_switch(&o.quick), "the CI family: 640x480 images only")
      ("supersampling", po::value(&o.supersampling)->notifier(moire_cli::atLeast("supersampling", 1)),
       "rays per pixel side (default: the family's, 4)")
      ("min-period", po::value(&o.min_period)->notifier(moire_cli::above("min-period", 0.0)),
       "narrow the family: smallest stripe period in the image, px (default 8)")
      ("max-period", po::value(&o.max_period)->notifier(moire_cli::above("max-period", 0.0)),
       "narrow the family: largest stripe period in the image, px (default 100)")
      ("worst", po::value(&o.worst)->default_value(o.worst)->notifier(moire_cli::atLeast<long long>("worst", 1)),
       "worst scenes listed per criterion")
      ("report", po::value(&o.report), "write a Markdown report (and REPORT-coverage.png next to it)")
      ("csv", po::value(&o.csv), "write one CSV row per scene and method")
      ("save-images", po::value(&o.save_images),
       "with --scene-seed: write left.png, right.png, rig.yml and rig-cameras-only.yml to DIR")
      ("row-picture", po::value(&o.row_picture),
       "with --scene-seed and --row: draw that row's candidate planes and kept matches (PNG)")
      ("row", po::value(&o.row)->notifier(moire_cli::atLeast<long long>("row", 0)), "image row of --row-picture")
      ("columns", po::value(&o.columns), "columns A,B of --row-picture (default: the whole row)")
      ("verbose,v", po::bool_switch(&o.verbose), "also print each reconstruction's summary of its edges")
      ("quiet,q", po::bool_switch(&o.quiet), "print nothing but errors");
  std::ostringstream flags;
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << "moire_eval: the single-shot reconstruction on the random scene family.\n\n"
                   "  moire_eval --family 30 --seed 1 --method both --quick --report docs/family.md\n"
                   "  moire_eval --scene-seed 17 --quick --save-images /tmp/scene17\n\n"
                << opts << "\nThe family (--quick: 640x480 only): " << describeFamily(RandomFamilyParams()) << ".\n";
      return 0;
    }
    po::notify(vm);
    o.seed_given = !vm["seed"].defaulted();
    // The family options, repeated in every rerun command of the report.
    flags << "moire_eval" << (o.quick ? " --quick" : "");
    if (vm.count("supersampling")) flags << " --supersampling " << o.supersampling;
    if (vm.count("min-period")) flags << " --min-period " << o.min_period;
    if (vm.count("max-period")) flags << " --max-period " << o.max_period;
  } catch (const po::error& e) {
    std::cerr << "moire_eval: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    return run(o, flags.str());
  } catch (const ParameterError& e) {
    std::cerr << "moire_eval: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_eval: " << e.what() << "\n";
    return 1;
  }
}
