#include "moire_pcl/evaluation/family_evaluation.h"

#include "moire_pcl/common/exceptions.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <numeric>
#include <sstream>

namespace moire_pcl {

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Linear interpolation between order statistics; `v` sorted, not empty.
double percentile(const std::vector<double>& v, double q) {
  if (v.empty()) return SceneScore::kNaN;
  const double pos = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

std::vector<double> sorted(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v;
}

std::string num(double v, int decimals) {
  if (!std::isfinite(v)) return "—";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}
std::string pct(double ratio, int decimals = 1) {
  return std::isfinite(ratio) ? num(100 * ratio, decimals) + " %" : "—";
}

std::string csvText(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return q + "\"";
}

}  // namespace

StereoReconstructor::Params withWorkingRange(const WorkingRange& range, StereoReconstructor::Params base) {
  base.min_depth_mm = range.min_depth_mm;
  base.max_depth_mm = range.max_depth_mm;
  return base;
}

FamilyMethod rigMethod(FamilyRig rig, const StereoReconstructor::Params& base) {
  FamilyMethod m;
  const bool calibrated = rig == FamilyRig::Calibrated;
  m.name = calibrated ? "stereo-moire" : "stripe-stereo";
  m.uses_light_planes = calibrated;
  m.run = [calibrated, base](const SimulatedSetup& s, const RandomSceneInfo& info, const StereoFrame& frame) {
    const auto rec = StereoReconstructor::create(calibrated ? s.rig : camerasOnly(s.rig),
                                                 withWorkingRange(calibrated ? info.stereo_moire : info.cameras_only, base));
    const auto ws = rec->createWorkspace();
    rec->compute(frame, *ws);
    FamilyReconstructionResult r;
    r.matches = ws->matches();
    r.rectification = rec->rectification();
    r.summary = rec->summary(*ws);
    return r;
  };
  return m;
}

RenderedRandomScene renderRandomScene(std::uint64_t seed, const RandomFamilyParams& params) {
  RenderedRandomScene r;
  r.setup = makeRandomScene(seed, params, &r.info);
  const auto t0 = Clock::now();
  const VirtualRig vr(r.setup.rig, r.setup.scene, r.setup.imaging);
  r.frame = vr.render(0);
  r.render_s = secondsSince(t0);
  return r;
}

std::vector<SceneScore> scoreScene(const RenderedRandomScene& scene, const std::vector<FamilyMethod>& methods) {
  const VirtualRig vr(scene.setup.rig, scene.setup.scene, scene.setup.imaging);
  std::vector<SceneScore> out;
  for (const FamilyMethod& method : methods) {
    if (!method.run) throw ParameterError("family method '" + method.name + "' has no reconstruction");
    SceneScore s;
    s.seed = scene.info.seed;
    s.method = method.name;
    s.description = scene.setup.description;
    s.info = scene.info;
    s.render_s = scene.render_s;
    auto t0 = Clock::now();
    const FamilyReconstructionResult r = method.run(scene.setup, scene.info, scene.frame);
    s.reconstruct_s = secondsSince(t0);
    s.summary = r.summary;
    t0 = Clock::now();
    const GroundTruthEvaluator ev(vr, r.rectification);
    const AccuracyReport acc = ev.evaluate(r.matches);
    const CorrespondenceReport cr = ev.evaluateCorrespondence(r.matches);
    s.points = r.matches.size();
    s.truth_edges = acc.truth_edges;
    s.truth_found = method.uses_light_planes ? acc.truth_found : cr.truth_found;
    s.coverage = method.uses_light_planes ? acc.coverage() : cr.coverage();
    s.coverage_any = cr.coverage();
    s.wrong_correspondence = cr.wrong;
    s.wrong_order = method.uses_light_planes ? acc.wrong_order : 0;
    if (acc.points) {
      s.rms_mm = acc.rms_mm;
      s.median_mm = acc.median_mm;
    }
    // A point is wrong when its correspondence is, or (light planes) its fringe order is; the RMS
    // of the others is what the depth is worth once the correspondence is right.
    const double period = scene.setup.rig.hasProjector() ? scene.setup.rig.projector().pattern().period_px : 0.0;
    std::vector<double> d2(r.matches.size(), -1.0);
    cv::parallel_for_(cv::Range(0, static_cast<int>(r.matches.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        const EdgeMatch& m = r.matches[i];
        if (ev.correspondenceOf(m).wrong) continue;
        const PointTruth t = ev.truthOf(m);
        if (method.uses_light_planes && period > 0 && std::abs(t.column_error_px) > 0.25 * period)
          continue;
        d2[i] = t.distance_mm * t.distance_mm;
      }
    });
    double sum = 0;
    size_t n = 0;
    for (double v : d2)
      if (v >= 0) sum += v, ++n;
    if (n) s.rms_correct_mm = std::sqrt(sum / n);
    s.wrong = s.points - n;
    s.wrong_ratio = s.points ? static_cast<double>(s.wrong) / s.points : 0.0;
    s.evaluate_s = secondsSince(t0);
    out.push_back(std::move(s));
  }
  return out;
}

FamilyDistribution summarize(const std::vector<SceneScore>& scores, std::size_t worst_count) {
  FamilyDistribution d;
  d.scenes = scores.size();
  if (scores.empty()) return d;
  std::vector<double> cov, wrong, rms, rms_ok, render, reconstruct, evaluate;
  std::size_t points = 0, wrong_points = 0;
  for (const SceneScore& s : scores) {
    cov.push_back(s.coverage);
    wrong.push_back(s.wrong_ratio);
    points += s.points;
    wrong_points += s.wrong;
    render.push_back(s.render_s);
    reconstruct.push_back(s.reconstruct_s);
    evaluate.push_back(s.evaluate_s);
    if (std::isfinite(s.rms_mm)) rms.push_back(s.rms_mm);
    if (std::isfinite(s.rms_correct_mm)) rms_ok.push_back(s.rms_correct_mm);
    d.coverage_histogram[std::clamp(static_cast<int>(std::floor(10 * s.coverage)), 0, 9)]++;
  }
  cov = sorted(cov);
  wrong = sorted(wrong);
  d.median_coverage = percentile(cov, 0.5);
  d.p5_coverage = percentile(cov, 0.05);
  d.median_wrong_ratio = percentile(wrong, 0.5);
  d.max_wrong_ratio = wrong.back();
  d.pooled_wrong_ratio = points ? static_cast<double>(wrong_points) / points : 0.0;
  d.median_render_s = percentile(sorted(render), 0.5);
  d.median_reconstruct_s = percentile(sorted(reconstruct), 0.5);
  d.median_evaluate_s = percentile(sorted(evaluate), 0.5);
  d.median_rms_mm = percentile(sorted(rms), 0.5);
  d.median_rms_correct_mm = percentile(sorted(rms_ok), 0.5);
  std::vector<std::size_t> idx(scores.size());
  std::iota(idx.begin(), idx.end(), 0);
  const std::size_t k = std::min(worst_count, scores.size());
  d.worst_by_coverage = idx;
  std::stable_sort(d.worst_by_coverage.begin(), d.worst_by_coverage.end(), [&](std::size_t a, std::size_t b) {
    return scores[a].coverage != scores[b].coverage ? scores[a].coverage < scores[b].coverage
                                                    : scores[a].seed < scores[b].seed;
  });
  d.worst_by_coverage.resize(k);
  d.worst_by_wrong = idx;
  std::stable_sort(d.worst_by_wrong.begin(), d.worst_by_wrong.end(), [&](std::size_t a, std::size_t b) {
    return scores[a].wrong_ratio != scores[b].wrong_ratio ? scores[a].wrong_ratio > scores[b].wrong_ratio
                                                          : scores[a].seed < scores[b].seed;
  });
  d.worst_by_wrong.resize(k);
  const double edges[] = {0, 1, 2, 4, 8, std::numeric_limits<double>::infinity()};
  for (int b = 0; b + 1 < static_cast<int>(std::size(edges)); ++b) {
    FamilyDistribution::SpacingBin bin;
    bin.lo_px = edges[b];
    bin.hi_px = edges[b + 1];
    std::vector<double> c;
    for (const SceneScore& s : scores) {
      const double sp = s.info.order_spacing_px;
      if (!(sp >= bin.lo_px && sp < bin.hi_px)) continue;
      ++bin.scenes;
      c.push_back(s.coverage);
      bin.scenes_over_half_percent_wrong += s.wrong_ratio > 0.005;
      bin.points += s.points;
      bin.wrong += s.wrong;
    }
    bin.median_coverage = percentile(sorted(c), 0.5);
    d.by_order_spacing.push_back(bin);
  }
  return d;
}

std::vector<FamilyReport> evaluateFamily(std::uint64_t first_seed, std::size_t count,
                                         const std::vector<FamilyMethod>& methods,
                                         const FamilyEvaluationParams& params) {
  if (count == 0) throw ParameterError("evaluateFamily: the family needs at least one scene");
  if (methods.empty()) throw ParameterError("evaluateFamily: no method to evaluate");
  params.family.validate();
  const auto t0 = Clock::now();
  std::vector<FamilyReport> reports(methods.size());
  for (std::size_t m = 0; m < methods.size(); ++m) {
    reports[m].method = methods[m].name;
    reports[m].first_seed = first_seed;
    reports[m].family = params.family;
  }
  for (std::size_t k = 0; k < count; ++k) {
    const RenderedRandomScene scene = renderRandomScene(first_seed + k, params.family);
    std::vector<SceneScore> scores = scoreScene(scene, methods);
    if (params.progress) params.progress(scores);
    for (std::size_t m = 0; m < methods.size(); ++m) reports[m].scenes.push_back(std::move(scores[m]));
  }
  const double seconds = secondsSince(t0);
  for (FamilyReport& r : reports) {
    r.distribution = summarize(r.scenes, params.worst_count);
    r.seconds = seconds;
  }
  return reports;
}

FamilyReport evaluateFamily(std::uint64_t first_seed, std::size_t count, const FamilyMethod& method,
                            const FamilyEvaluationParams& params) {
  return evaluateFamily(first_seed, count, std::vector<FamilyMethod>{method}, params).front();
}

// ------------------------------------------------------------------------------------ report

std::string familyMarkdown(const std::vector<FamilyReport>& reports, const std::string& generated_by,
                           const std::string& rerun_command, const std::string& histogram_png) {
  if (reports.empty() || reports.front().scenes.empty()) throw ParameterError("familyMarkdown: nothing to report");
  const FamilyReport& first = reports.front();
  const std::size_t n = first.scenes.size();
  std::ostringstream o;
  o << "# Reconstruction on the random scene family\n\n"
    << "*Generated by `" << generated_by << "` (" << n << " scenes, seeds " << first.first_seed << "–"
    << first.first_seed + n - 1 << ", "
    << num(first.seconds, 0) << " s); do not edit by hand.*\n\n"
    << "Each scene is drawn from its seed alone (`makeRandomScene`, `include/moire_pcl/simulation/random_scenes.h`): "
    << describeFamily(first.family)
    << ". One frame is rendered and reconstructed with the scene's working range, the one a user would give.\n\n"
    << "- **coverage**: true light-plane edges both cameras see lit that the method found (stereo-moiré: a match on "
       "the same light plane within 1 px; stripe stereo, which knows no planes: any match within 1 px in the row);\n"
    << "- **wrong**: points whose left edge is not where the left image shows the right edge's surface point "
       "(further than min(period/4, 3 px); the same judge for both methods) or, for stereo-moiré, whose light plane "
       "is the wrong fringe order (projector column off by more than a quarter period), as a share of the points;\n"
    << "- **RMS**: distance of the points to the true surface; *RMS correct*: over the points judged correct.\n\n"
    << "## Distribution\n\n"
    << "| method | scenes | median coverage | 5th pct. coverage | median wrong | max wrong | all points wrong | "
       "median RMS (mm) | median RMS correct (mm) |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const FamilyReport& r : reports) {
    const FamilyDistribution& d = r.distribution;
    o << "| " << r.method << " | " << d.scenes << " | " << pct(d.median_coverage) << " | " << pct(d.p5_coverage)
      << " | " << pct(d.median_wrong_ratio, 2) << " | " << pct(d.max_wrong_ratio, 2) << " | "
      << pct(d.pooled_wrong_ratio, 2) << " | " << num(d.median_rms_mm, 3) << " | " << num(d.median_rms_correct_mm, 3)
      << " |\n";
  }
  o << "\n*All points wrong*: the family's wrong points over all its points (a scene with three points, one "
       "wrong, makes the maximum 33 % but weighs three points here). Per scene (medians): rendering "
    << num(first.distribution.median_render_s, 2) << " s";
  for (const FamilyReport& r : reports)
    o << "; " << r.method << " " << num(1e3 * r.distribution.median_reconstruct_s, 1) << " ms to reconstruct, "
      << num(r.distribution.median_evaluate_s, 2) << " s to score";
  o << ".\n\n";
  if (!histogram_png.empty()) o << "![scenes per coverage bin](" << histogram_png << ")\n\n";
  o << "| coverage |";
  for (const FamilyReport& r : reports) o << " " << r.method << " |";
  o << "\n|---|";
  for (std::size_t m = 0; m < reports.size(); ++m) o << "---|";
  o << "\n";
  for (int b = 9; b >= 0; --b) {
    o << "| " << b * 10 << "–" << (b + 1) * 10 << " % |";
    for (const FamilyReport& r : reports) o << " " << r.distribution.coverage_histogram[b] << " |";
    o << "\n";
  }
  o << "\n## By order spacing\n\n"
    << "How far apart two adjacent fringe orders of one edge type land in the left image, for the right "
       "camera's ray through the scene centre (`RandomSceneInfo::order_spacing_px`: the period times, roughly, "
       "the stereo baseline over the projector's offset). Where it is near the edges' position uncertainty, the "
       "cameras barely tell the orders apart and curves are left out as ambiguous; stripe stereo uses no light "
       "planes, so the spacing is only a property of its scene there.\n\n| order spacing |";
  for (const FamilyReport& r : reports) o << " scenes | " << r.method << ": median coverage | wrong > 0.5 % | wrong (pooled) |";
  o << "\n|---|";
  for (std::size_t m = 0; m < reports.size(); ++m) o << "---|---|---|---|";
  o << "\n";
  for (std::size_t b = 0; b < first.distribution.by_order_spacing.size(); ++b) {
    const auto& fb = first.distribution.by_order_spacing[b];
    o << "| " << num(fb.lo_px, 0) << (std::isfinite(fb.hi_px) ? "–" + num(fb.hi_px, 0) + " px" : "+ px") << " |";
    for (const FamilyReport& r : reports) {
      const auto& bin = r.distribution.by_order_spacing[b];
      o << " " << bin.scenes << " | " << pct(bin.median_coverage) << " | " << bin.scenes_over_half_percent_wrong
        << " | " << pct(bin.points ? static_cast<double>(bin.wrong) / bin.points : SceneScore::kNaN, 2) << " |";
    }
    o << "\n";
  }
  auto table = [&](const FamilyReport& r, const std::vector<std::size_t>& which) {
    o << "| seed | coverage | wrong | points | truth edges | RMS (mm) | rerun | scene | reconstruction |\n"
         "|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t i : which) {
      const SceneScore& s = r.scenes[i];
      o << "| " << s.seed << " | " << pct(s.coverage) << " | " << pct(s.wrong_ratio, 2) << " (" << s.wrong << ") | "
        << s.points << " | " << s.truth_edges << " | " << num(s.rms_mm, 2) << " | `" << rerun_command << " --method "
        << r.method << " --scene-seed " << s.seed << "` | " << s.description << " | " << s.summary << " |\n";
    }
    o << "\n";
  };
  for (const FamilyReport& r : reports) {
    o << "\n## Worst scenes: " << r.method << "\n\n### By coverage\n\n";
    table(r, r.distribution.worst_by_coverage);
    o << "### By wrong matches\n\n";
    table(r, r.distribution.worst_by_wrong);
  }
  o << "A scene's images and rig file: `" << rerun_command
    << " --scene-seed K --save-images DIR`, then `moire_scan --rig DIR/rig.yml --left DIR/left.png --right "
       "DIR/right.png --min-depth ... --max-depth ... --out cloud.pcd` with the working range it prints.\n";
  return o.str();
}

std::string familyCsv(const std::vector<FamilyReport>& reports) {
  std::ostringstream o;
  o << "method,seed,coverage,coverage_any,wrong_ratio,wrong,wrong_correspondence,wrong_order,points,truth_edges,"
       "truth_found,rms_mm,"
       "median_mm,rms_correct_mm,period_image_px,order_spacing_px,min_depth_mm,max_depth_mm,render_s,reconstruct_s,evaluate_s,"
       "description,reconstruction\n";
  auto v = [](double x, int decimals) { return std::isfinite(x) ? num(x, decimals) : std::string("nan"); };
  for (const FamilyReport& r : reports)
    for (const SceneScore& s : r.scenes) {
      const WorkingRange& w = r.method == "stripe-stereo" ? s.info.cameras_only : s.info.stereo_moire;
      o << r.method << "," << s.seed << "," << v(s.coverage, 5) << "," << v(s.coverage_any, 5) << ","
        << v(s.wrong_ratio, 6) << "," << s.wrong << "," << s.wrong_correspondence << "," << s.wrong_order << ","
        << s.points << "," << s.truth_edges << "," << s.truth_found << "," << v(s.rms_mm, 4) << ","
        << v(s.median_mm, 4) << "," << v(s.rms_correct_mm, 4)
        << "," << v(s.info.period_image_px, 2) << "," << v(s.info.order_spacing_px, 3) << "," << v(w.min_depth_mm, 1) << "," << v(w.max_depth_mm, 1) << ","
        << v(s.render_s, 3) << "," << v(s.reconstruct_s, 4) << "," << v(s.evaluate_s, 3) << ","
        << csvText(s.description) << "," << csvText(s.summary) << "\n";
    }
  return o.str();
}

cv::Mat drawCoverageHistogram(const std::vector<FamilyReport>& reports, cv::Size size) {
  cv::Mat img(size, CV_8UC3, cv::Scalar(255, 255, 255));
  const int L = 50, R = 14, T = 34, B = 56;
  const cv::Rect box(L, T, size.width - L - R, size.height - T - B);
  const cv::Scalar ink(40, 40, 40), grid(225, 225, 225);
  const cv::Scalar colours[] = {{190, 100, 20}, {20, 150, 240}, {50, 150, 50}, {160, 50, 160}};
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  std::size_t top = 1, scenes = 0;
  for (const FamilyReport& r : reports) {
    scenes = std::max(scenes, r.scenes.size());
    for (std::size_t c : r.distribution.coverage_histogram) top = std::max(top, c);
  }
  const std::size_t step = std::max<std::size_t>(1, (top + 4) / 5);
  const double ymax = static_cast<double>((top / step + 1) * step);  // headroom above the highest bar
  auto py = [&](double c) { return box.y + box.height - c / ymax * box.height; };
  for (double c = 0; c <= ymax + 1e-9; c += step) {
    cv::line(img, cv::Point2d(box.x, py(c)), cv::Point2d(box.x + box.width, py(c)), grid, 1);
    cv::putText(img, num(c, 0), cv::Point2d(8, py(c) + 4), font, 0.4, ink, 1, cv::LINE_AA);
  }
  const double bin_w = box.width / 10.0;
  const std::size_t nm = std::max<std::size_t>(1, reports.size());
  const double bar_w = 0.8 * bin_w / nm;
  for (int b = 0; b < 10; ++b) {
    for (std::size_t m = 0; m < reports.size(); ++m) {
      const double x0 = box.x + b * bin_w + 0.1 * bin_w + m * bar_w;
      const std::size_t c = reports[m].distribution.coverage_histogram[b];
      if (c) cv::rectangle(img, cv::Point2d(x0, py(static_cast<double>(c))), cv::Point2d(x0 + bar_w - 1, py(0)),
                           colours[m % 4], cv::FILLED);
    }
    const std::string t = std::to_string(b * 10);
    cv::putText(img, t, cv::Point2d(box.x + b * bin_w - 4 * t.size(), box.y + box.height + 16), font, 0.4, ink, 1,
                cv::LINE_AA);
  }
  cv::putText(img, "100", cv::Point2d(box.x + box.width - 12, box.y + box.height + 16), font, 0.4, ink, 1, cv::LINE_AA);
  cv::rectangle(img, box, ink, 1);
  cv::putText(img, "Scenes per coverage bin (" + std::to_string(scenes) + " scenes)", cv::Point(L, 20), font, 0.5,
              ink, 1, cv::LINE_AA);
  cv::putText(img, "coverage of the true edges (%)", cv::Point(box.x + box.width / 2 - 110, box.y + box.height + 34),
              font, 0.42, ink, 1, cv::LINE_AA);
  int lx = L;
  for (std::size_t m = 0; m < reports.size(); ++m) {
    cv::rectangle(img, cv::Rect(lx, size.height - 14, 14, 10), colours[m % 4], cv::FILLED);
    cv::putText(img, reports[m].method, cv::Point(lx + 20, size.height - 5), font, 0.42, ink, 1, cv::LINE_AA);
    lx += 40 + 9 * static_cast<int>(reports[m].method.size());
  }
  return img;
}

}  // namespace moire_pcl
