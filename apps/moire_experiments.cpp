// moire_experiments: regenerates every experiment of the seed paper (Fig. 8, Tables I-III) on the
// virtual rig and writes the report (docs/experiments.md, with CSV and PNG files next to it).
#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/evaluation/paper_experiments.h"

#include <pcl/console/print.h>

#include "option_checks.h"

#include <boost/program_options.hpp>

#include <chrono>
#include <iostream>

namespace po = boost::program_options;
using namespace moire_pcl;

int main(int argc, char** argv) {
  ExperimentParams p;
  std::string out = "docs/experiments.md", assets;
  bool quiet = false, verbose = false, no_dense = false;
  po::options_description opts("Options");
  opts.add_options()
      ("help,h", "print this help")
      ("quick", po::bool_switch(&p.quick), "a CI-sized subset (3 Fig. 8 distances, one stripe phase for Table II)")
      ("out,o", po::value(&out)->default_value(out), "the report (Markdown)")
      ("assets", po::value(&assets), "directory for its CSV and PNG files (default: next to the report, "
                                      "<report name without .md>/)")
      ("noise", po::value(&p.noise_gl)->default_value(p.noise_gl), "camera read noise sigma, grey levels")
      ("width-phases", po::value(&p.width_phases)->default_value(p.width_phases)->notifier(moire_cli::atLeast("width-phases", 1)), "Table II, full run: stripe phases per width")
      ("no-dense", po::bool_switch(&no_dense), "leave out Table II's dense (phase-shift) rows")
      ("quiet,q", po::bool_switch(&quiet), "print nothing but errors")
      ("verbose,v", po::bool_switch(&verbose), "let PCL print its own messages");
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, opts), vm);
    if (vm.count("help")) {
      std::cout << "moire_experiments: the seed paper's experiments on the virtual rig, and the report.\n\n"
                   "  moire_experiments                 # full run: docs/experiments.md + docs/experiments/\n"
                   "  moire_experiments --quick --out /tmp/exp.md\n\n"
                << opts;
      return 0;
    }
    po::notify(vm);
    p.dense = !no_dense;
  } catch (const po::error& e) {
    std::cerr << "moire_experiments: " << e.what() << " (see --help)\n";
    return 2;
  }
  if (!verbose) pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  if (assets.empty()) {
    assets = out.size() > 3 && out.compare(out.size() - 3, 3, ".md") == 0 ? out.substr(0, out.size() - 3) : out + ".assets";
  }
  if (!quiet) p.progress = [](const std::string& line) { std::cout << line << std::endl; };
  try {
    const auto t0 = std::chrono::steady_clock::now();
    const PaperExperimentResults r = runPaperExperiments(p);
    const auto files = writeExperimentReport(r, out, assets);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!quiet) {
      std::cout << "moire_experiments: " << r.scans << " scans in " << s << " s; wrote";
      for (const auto& f : files) std::cout << " " << f;
      std::cout << "\n";
    }
    return 0;
  } catch (const ParameterError& e) {
    std::cerr << "moire_experiments: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "moire_experiments: " << e.what() << "\n";
    return 1;
  }
}
