// Analyses against hand computations and synthetic data of known answer.
#include "analysis/analysis.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"

namespace triax::analysis {
namespace {

TEST(FitTest, ExactLineAndNoisyLine) {
  Result<LinearFit> f = FitLine({1, 2, 3, 4}, {3, 5, 7, 9});
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->slope, 2.0, 1e-12);
  EXPECT_NEAR(f->intercept, 1.0, 1e-12);
  EXPECT_NEAR(f->r2, 1.0, 1e-12);
  // Hand value: x = {0,1,2}, y = {0,2,1}: slope 0.5, intercept 0.5, r2 = 0.25.
  f = FitLine({0, 1, 2}, {0, 2, 1});
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->slope, 0.5, 1e-12);
  EXPECT_NEAR(f->intercept, 0.5, 1e-12);
  EXPECT_NEAR(f->r2, 0.25, 1e-12);
  // Slope standard error by hand: x = {0,1,2,3}, y = {0,1,1,2}: slope 0.6, intercept 0.1,
  // residuals -0.1, 0.3, -0.3, 0.1 (SS_res 0.2), S_xx 5: se = sqrt(0.2 / 2 / 5).
  f = FitLine({0, 1, 2, 3}, {0, 1, 1, 2});
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->slope, 0.6, 1e-12);
  EXPECT_NEAR(f->slope_se, std::sqrt(0.02), 1e-12);
  EXPECT_EQ(FitLine({0, 1}, {0, 5})->slope_se, 0.0);  // two points: no residual freedom
  EXPECT_NEAR(FitLine({1, 2, 3, 4}, {3, 5, 7, 9})->slope_se, 0.0, 1e-12);
  EXPECT_FALSE(FitLine({1}, {1}).ok());
  EXPECT_FALSE(FitLine({2, 2}, {1, 3}).ok());
  EXPECT_FALSE(FitLine({1, 2}, {1}).ok());
}

TEST(CslTest, RecoversSyntheticSlopesOnBothSidesOfTheSplit) {
  // Synthetic critical points: e rises with log p below 40 kPa (+0.02/decade), falls above
  // (-0.05/decade); e_WOR falls on both sides (-0.03 and -0.08). Small seeded noise (sigma
  // 1e-3) -> slopes within 5 sigma of the slope error ~ 1e-3/sqrt(n) / spread of log p.
  Rng rng(1);
  std::vector<CriticalPoint> pts;
  for (double pc : {250.0, 2e3, 10e3, 40e3, 100e3, 200e3, 400e3}) {
    for (int k = 0; k < 15; ++k) {
      const double p = pc * (1.0 + 0.2 * rng.Uniform(-1, 1));
      const double lp = std::log10(p);
      const bool low = pc < 40e3;
      CriticalPoint c;
      c.confining_pressure_pa = pc;
      c.p_crit_pa = p;
      c.e_crit = (low ? 0.60 + 0.02 * lp : 0.85 - 0.05 * lp) + 1e-3 * rng.Normal();
      c.e_wor_crit = (low ? 0.55 - 0.03 * lp : 0.90 - 0.08 * lp) + 1e-3 * rng.Normal();
      pts.push_back(c);
    }
  }
  std::vector<CslFit> fits = FitCsl(pts);
  ASSERT_EQ(fits.size(), 4u);
  const double expected[4] = {0.02, -0.03, -0.05, -0.08};
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(fits[i].ok) << i;
    EXPECT_NEAR(fits[i].fit.slope, expected[i], 2e-3) << fits[i].range << " " << fits[i].void_ratio;
    EXPECT_GT(fits[i].fit.r2, 0.9);
  }
  EXPECT_EQ(fits[0].fit.n, 45);
  EXPECT_EQ(fits[2].fit.n, 60);
  EXPECT_EQ(fits[0].range, "P_c < 40 kPa");
}

TEST(RmsTest, Eq4AgainstHandComputation) {
  // s = 2 eps, ref = eps on [0, 0.8], grid step 0.2: points 0, .2, .4, .6, .8 ->
  // differences 0, .2, .4, .6, .8 -> sqrt((0 + .04 + .16 + .36 + .64) / 5) = sqrt(0.24).
  Curve s{{0.0, 0.8}, {0.0, 1.6}};
  Curve ref{{0.0, 0.4, 0.8}, {0.0, 0.4, 0.8}};
  Result<double> r = RmsError(s, ref, 0.2, 0.8);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(*r, std::sqrt(0.24), 1e-12);
  // Identical curves: zero. Common range only: ref shorter.
  EXPECT_NEAR(*RmsError(ref, ref, 0.01, 0.8), 0.0, 1e-15);
  Curve shorter{{0.0, 0.4}, {0.0, 0.4}};
  r = RmsError(s, shorter, 0.2, 0.8);  // grid 0, .2, .4: diffs 0, .2, .4 -> sqrt(.2/3)
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(*r, std::sqrt(0.2 / 3), 1e-12);
  EXPECT_FALSE(RmsError(Curve{}, ref, 0.1, 0.8).ok());
  EXPECT_FALSE(RmsError(Curve{{0.5, 0.1}, {1, 2}}, ref, 0.1, 0.8).ok());
  EXPECT_FALSE(RmsError(s, ref, 0.0, 0.8).ok());
}

TEST(ParetoTest, KeepsOnlyNonDominatedPoints) {
  //            0    1    2    3    4
  std::vector<double> cost{1.0, 2.0, 3.0, 2.5, 0.5};
  std::vector<double> err{0.5, 0.2, 0.1, 0.3, 0.9};
  // 3 is dominated by 1 (cheaper and better); the rest form the front by cost: 4, 0, 1, 2.
  EXPECT_EQ(ParetoFront(cost, err), (std::vector<int>{4, 0, 1, 2}));
}

}  // namespace
}  // namespace triax::analysis
