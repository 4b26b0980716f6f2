#!/usr/bin/env python3
"""Turns bench_reconstruction's JSON (medians of repetitions) into docs/benchmarks.md.

usage: benchmarks_report.py one_core.json two_cores.json CMakeCache.txt > benchmarks.md
Standard library only.
"""
import json
import os
import platform
import re
import sys


def load(path):
    with open(path) as f:
        data = json.load(f)
    rows = {}
    for b in data["benchmarks"]:
        if b.get("aggregate_name", "median") != "median":
            continue
        name = b.get("run_name", b["name"].rsplit("_median", 1)[0])
        scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]
        rows[name] = {
            "ms": b["real_time"] * scale,
            "cpu_ms": b["cpu_time"] * scale,
            "points": b.get("points"),
            "correct": b.get("correct"),
            "edges": b.get("edges"),
            "gbps": b.get("bytes_per_second"),
            "clouds_per_s": b.get("clouds_per_s"),
            "p50": b.get("latency_p50_ms"),
            "p99": b.get("latency_p99_ms"),
            "dropped": b.get("dropped"),
            "warm_up": b.get("warm_up_max_ms"),
        }
    return data.get("context", {}), rows


def cache_value(path, key):
    try:
        with open(path) as f:
            for line in f:
                m = re.match(r"^%s(:[A-Z]+)?=(.*)$" % re.escape(key), line.strip())
                if m:
                    return m.group(2)
    except OSError:
        pass
    return "?"


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def fmt_ms(ms):
    return "%.3f ms" % ms if ms < 10 else "%.1f ms" % ms


def main():
    ctx, one = load(sys.argv[1])
    _, two = load(sys.argv[2])
    rows = dict(one)
    rows.update(two)
    cache = sys.argv[3]
    out = []
    w = out.append
    w("# Benchmarks")
    w("")
    w("Written by `bash scripts/benchmarks.sh` (medians of 5 repetitions of `build/bin/bench_reconstruction`;")
    w("one core pinned with `taskset -c %s` and `cv::setNumThreads(1)`, except the `2Cores` ones and the grabber). Every" % os.environ.get("BENCH_CORE", "0"))
    w("method runs on the same rendered images in the same process. Scene: the seed paper's environment 2")
    w("(box 140 mm before the reference plane at 550 mm, 70 mm fringes) on the virtual rig; the focal length")
    w("scales with the width, so the stripe count stays. *Correct* is the share of a method's correspondences")
    w("the ground truth confirms (`GroundTruthEvaluator::correspondenceOf`, the family's judge); the dense")
    w("matchers are judged on every 4th pixel of every 4th row. Compare ratios within one run: on a")
    w("shared virtual machine the absolute times of two runs minutes apart can differ by tens of percent.")
    w("")
    w("Machine: %s, %s logical CPUs, %s; %s." % (cpu_model(), ctx.get("num_cpus", "?"), platform.system(),
                                                 ctx.get("date", "")))
    w("Build: %s, `%s` %s (no `-march=native`); Google Benchmark built as %s." % (
        cache_value(cache, "CMAKE_BUILD_TYPE"), cache_value(cache, "CMAKE_CXX_COMPILER"),
        cache_value(cache, "CMAKE_CXX_FLAGS_RELEASE"), ctx.get("library_build_type", "?")))
    w("")
    w("| benchmark | median | frames/s | points | correct |")
    w("|---|---|---|---|---|")
    for name, r in rows.items():
        if r["clouds_per_s"] is not None:
            continue  # the grabber has its own table
        pts = "%d" % r["points"] if r["points"] is not None else ("%d edges" % r["edges"] if r["edges"] else "")
        cor = "%.2f %%" % (100 * r["correct"]) if r["correct"] is not None else ""
        w("| `%s` | %s | %.0f | %s | %s |" % (name, fmt_ms(r["ms"]), 1e3 / r["ms"], pts, cor))
    w("")

    def t(name):
        return rows[name]["ms"] if name in rows else float("nan")

    s640, s1280 = t("BM_Stripes/640x480"), t("BM_Stripes/1280x1024")
    c640 = t("BM_StripesCamerasOnly/640x480")
    sgbm, bm = t("BM_OpenCV_StereoSGBM/640x480"), t("BM_OpenCV_StereoBM/640x480")
    floor = t("BM_ReadImages/640x480")
    g1 = rows.get("BM_Grabber/640x480/iterations:1")
    g2 = rows.get("BM_Grabber2Workers/640x480/iterations:1")
    if g1 or g2:
        w("The grabber end to end (`BM_Grabber/640x480`: 300 frames from memory, a recorded source, so")
        w("none is dropped and the capture thread waits; unpinned; latency from the source handing out a")
        w("frame to the slot receiving its cloud, over the frames after the first 10, whose worst is")
        w("*warm-up*: the workspaces and cloud pools allocating, the thread pool starting).")
        w("`BM_Grabber2Workers` reconstructs two frames side by side (`StereoMoireGrabber::Params::workers`),")
        w("published in frame order:")
        w("")
        w("| reconstruction threads | clouds/s | latency median | latency p99 | warm-up | dropped |")
        w("|---|---|---|---|---|---|")
        for k, g in ((1, g1), (2, g2)):
            if g:
                w("| %d | %.0f | %.2f ms | %.2f ms | %.0f ms | %d |" % (
                    k, g["clouds_per_s"], g["p50"], g["p99"], g["warm_up"] or float("nan"), g["dropped"]))
        w("")
    # The grabber targets, read on the better of the two configurations.
    g = max((x for x in (g1, g2) if x), key=lambda x: x["clouds_per_s"], default=None)
    w("## Ratios")
    w("")
    w("- StereoSGBM (3-way, 64 disparities) / stripes, 640x480: **%.1fx**; StereoBM / stripes: %.1fx." % (
        sgbm / s640, bm / s640))
    w("- Stripes / the memory floor (reading both images once, `BM_ReadImages`): %.0fx." % (s640 / floor))
    w("- Two cores / one core, stripes 640x480: %.2fx faster; the virtual rig, moving pose: %.2fx." % (
        s640 / t("BM_Stripes2Cores/640x480"),
        t("BM_VirtualRigRenderMovingAdaptive/640x480/iterations:5") / t("BM_VirtualRigRenderMovingAdaptive2Cores/640x480/iterations:5")))
    w("- 1280x1024 / 640x480: %.1fx the time for %.2fx the pixels." % (s1280 / s640, (1280 * 1024) / (640 * 480.0)))
    w("- Stripe count (35 / 70 / 140 mm fringes, 640x480): %s." % " / ".join(
        fmt_ms(t("BM_StripesFringe/640x480/%dmm" % mm)) for mm in (35, 70, 140)))
    w("")
    w("## Against issue 12's targets")
    w("")
    w("| target | measured | met |")
    w("|---|---|---|")
    targets = [
        ("stripes, calibrated, 640x480: >= 2000 frames/s", 1e3 / s640, ">=", 2000),
        ("stripes, calibrated, 1280x1024: >= 500 frames/s", 1e3 / s1280, ">=", 500),
        ("cameras-only, 640x480: >= 1500 frames/s", 1e3 / c640, ">=", 1500),
        ("2 cores >= 1.7x one", s640 / t("BM_Stripes2Cores/640x480"), ">=", 1.7),
        (">= 50x faster than StereoSGBM", sgbm / s640, ">=", 50),
        ("phase shift 3 steps, 640x480: >= 300 frames/s", 1e3 / t("BM_PhaseShift3/640x480"), ">=", 300),
        ("phase shift 3 steps, 1280x1024: >= 60 frames/s", 1e3 / t("BM_PhaseShift3/1280x1024"), ">=", 60),
        ("grabber end to end, 640x480 from memory: >= 1000 clouds/s (the faster configuration)", g["clouds_per_s"] if g else float("nan"), ">=", 1000),
        ("grabber p99 latency <= 5 ms (the same configuration)", g["p99"] if g else float("nan"), "<=", 5),
        ("virtual rig, static scene, 640x480: >= 30 frames/s (one core here)", 1e3 / t("BM_VirtualRigRender/640x480"), ">=", 30),
        ("virtual rig, moving pose, adaptive supersampling, 640x480, 2 cores: >= 5 frames/s",
         1e3 / t("BM_VirtualRigRenderMovingAdaptive2Cores/640x480/iterations:5"), ">=", 5),
    ]
    for text, value, op, goal in targets:
        met = value >= goal if op == ">=" else value <= goal
        w("| %s | %.3g | %s |" % (text, value, "yes" if met else "**no**"))
    w("")
    w("Phase shift (`BM_PhaseShift3/4`): paper-env2 with 20 mm fringes, 350-900 mm, a point per pixel;")
    w("its `correct` column is the share of points in the right fringe order (the dense judge), not")
    w("the edge judge of the stripe rows. PCL's")
    w("`pcl::BlockBasedStereoMatching` is not a peer: in Debian's PCL 1.13 its `compute()` dies with")
    w("SIGSEGV inside libpcl_stereo on this pair.")
    sys.stdout.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
