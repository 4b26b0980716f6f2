// The correspondence on a quick subset of the random scene family (CI): ten 640x480 scenes drawn
// from seeds 1-10, both methods on the same frames. The bounds guard what the per-curve order
// assignment measured when it landed (stereo-moire: median coverage 92.0 %, 5th percentile
// 74.3 %, worst scene 1.35 % wrong, 0.24 % of all points; stripe stereo: median 54.3 %, 3.3 %
// of all points wrong, 10.6 % in the worst scene), with a margin. They are NOT the issue's
// targets (median 97 %, <= 0.5 % wrong in every scene), which are not met yet: see
// docs/architecture.md, "Known limits".
#include "moire_pcl/evaluation/family_evaluation.h"

#include <gtest/gtest.h>

#include <cstdio>

using namespace moire_pcl;

TEST(FamilyQuality, QuickSubsetOfTheFamily) {
  FamilyEvaluationParams p;
  p.family = RandomFamilyParams::quick();
  const std::vector<FamilyReport> r =
      evaluateFamily(1, 10, {rigMethod(FamilyRig::Calibrated), rigMethod(FamilyRig::CamerasOnly)}, p);
  ASSERT_EQ(r.size(), 2u);
  for (const FamilyReport& f : r) {
    const FamilyDistribution& d = f.distribution;
    std::printf("%-13s coverage median %.1f %%, p5 %.1f %%; wrong median %.2f %%, max %.2f %%, pooled %.2f %%\n",
                f.method.c_str(), 100 * d.median_coverage, 100 * d.p5_coverage, 100 * d.median_wrong_ratio,
                100 * d.max_wrong_ratio, 100 * d.pooled_wrong_ratio);
  }
  const FamilyDistribution& sm = r[0].distribution;
  EXPECT_GE(sm.median_coverage, 0.87);
  EXPECT_GE(sm.p5_coverage, 0.70);
  EXPECT_LE(sm.max_wrong_ratio, 0.02);
  EXPECT_LE(sm.pooled_wrong_ratio, 0.008);
  const FamilyDistribution& ss = r[1].distribution;
  EXPECT_GE(ss.median_coverage, 0.50);
  EXPECT_LE(ss.pooled_wrong_ratio, 0.05);
  EXPECT_LE(ss.max_wrong_ratio, 0.13);
}
