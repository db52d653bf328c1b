// The profile filter removes injected outliers for the right reason and keeps every true point.
#include "pipeline/profile_filter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "pipeline/stripe_extractor.hpp"
#include "synthetic_stripe.hpp"

namespace lscan::pipeline {
namespace {

double truePosition(int line) { return 300.0 + 0.3 * line + 20.0 * std::sin(line * 0.004); }

StripeProfile cleanProfile(int lines) {
  StripeProfile p;
  p.reset(ScanAxis::kPerColumn, lines, 1);
  for (int l = 0; l < lines; ++l) {
    p.position_px[l] = truePosition(l);
    p.width_px[l] = 4.0f;
    p.peak_intensity[l] = 200;
    p.saturated_count[l] = 0;
    p.status[l] = PointStatus::kValid;
    p.candidate_count[l] = 1;
  }
  return p;
}

TEST(ProfileFilter, RemovesInjectedOutliersForTheirReasonAndKeepsTruePoints) {
  const int lines = 1000;
  StripeProfile p = cleanProfile(lines);
  // Injected lines at least 12 apart (one bad point per continuity window), away from 470..540.
  std::vector<int> slots;
  for (int l = 24; l < 960; l += 12)
    if (l < 470 || l > 540) slots.push_back(l);
  std::mt19937 rng(11);
  std::shuffle(slots.begin(), slots.end(), rng);
  std::uniform_real_distribution<double> jump(8.0, 40.0);
  std::vector<PointStatus> expected(lines, PointStatus::kValid);
  for (int j = 0; j < 20; ++j) {  // off-stripe points (reflections), above and below
    p.position_px[slots[j]] += (j % 2 ? 1.0 : -1.0) * jump(rng);
    expected[slots[j]] = PointStatus::kDiscontinuous;
  }
  for (int j = 20; j < 30; ++j) {
    p.peak_intensity[slots[j]] = 25;
    expected[slots[j]] = PointStatus::kLowIntensity;
  }
  for (int j = 30; j < 35; ++j) {
    p.width_px[slots[j]] = 25.0f;
    expected[slots[j]] = PointStatus::kBadWidth;
  }
  for (int j = 35; j < 40; ++j) {
    p.width_px[slots[j]] = 0.5f;
    expected[slots[j]] = PointStatus::kBadWidth;
  }
  // An isolated 3-line segment in a gap of the stripe, and lines without a point around it.
  for (int l = 480; l < 520; ++l) p.status[l] = PointStatus::kNoPeak;
  for (int l = 480; l < 520; ++l) expected[l] = PointStatus::kNoPeak;
  for (int l = 499; l < 502; ++l) {
    p.status[l] = PointStatus::kValid;
    expected[l] = PointStatus::kIsolated;
  }

  const ProfileFilterStats stats = filterProfile(p);
  for (int l = 0; l < lines; ++l) EXPECT_EQ(p.status[l], expected[l]) << "line " << l;
  EXPECT_EQ(stats.input, lines - 40 + 3);
  EXPECT_EQ(stats.discontinuous, 20);
  EXPECT_EQ(stats.low_intensity, 10);
  EXPECT_EQ(stats.bad_width, 10);
  EXPECT_EQ(stats.isolated, 3);
  EXPECT_EQ(stats.saturated, 0);
  EXPECT_EQ(stats.rescued, 0);
  EXPECT_EQ(stats.kept, lines - 40 - 40);
  EXPECT_EQ(stats.kept, p.validCount());
}

TEST(ProfileFilter, SaturationGateOnlyWhenAsked) {
  StripeProfile p = cleanProfile(50);
  p.saturated_count[10] = 3;
  StripeProfile q = p;
  EXPECT_EQ(filterProfile(p).saturated, 0);
  ProfileFilterOptions options;
  options.reject_saturated = true;
  const ProfileFilterStats stats = filterProfile(q, options);
  EXPECT_EQ(stats.saturated, 1);
  EXPECT_EQ(q.status[10], PointStatus::kSaturated);
  EXPECT_EQ(stats.kept, 49);
}

TEST(ProfileFilter, EmptyAndAllInvalidProfiles) {
  StripeProfile empty;
  empty.reset(ScanAxis::kPerColumn, 0, 1);
  EXPECT_EQ(filterProfile(empty).kept, 0);
  StripeProfile none;
  none.reset(ScanAxis::kPerColumn, 100, 2);
  const ProfileFilterStats stats = filterProfile(none);
  EXPECT_EQ(stats.input, 0);
  EXPECT_EQ(stats.kept, 0);
}

// The extractor's reflection frame: true stripe, plus a reflection 40 rows lower that is weaker in
// columns 100..399 and brighter in 600..607.
GrayImage reflectionImage(std::vector<double>& centre) {
  const int w = 800, h = 200;
  centre.resize(w);
  for (int u = 0; u < w; ++u) centre[u] = 60.0 + 0.02 * u + 3.0 * std::sin(u * 0.01);
  test::Canvas canvas(w, h, 8.0);
  test::addStripeAcrossColumns(canvas, centre, 1.5, 200.0);
  std::vector<double> weak(w, NAN), strong(w, NAN);
  for (int u = 100; u < 400; ++u) weak[u] = centre[u] + 40.0;
  for (int u = 600; u < 608; ++u) strong[u] = centre[u] + 40.0;
  test::addStripeAcrossColumns(canvas, weak, 1.5, 120.0);
  test::addStripeAcrossColumns(canvas, strong, 1.5, 240.0);
  return test::quantize(canvas, 2.0, 80);
}

TEST(ProfileFilter, ContinuityRemovesOrRescuesAPickedReflection) {
  std::vector<double> centre;
  const GrayImage image = reflectionImage(centre);
  for (PeakPolicy policy : {PeakPolicy::kStrongest, PeakPolicy::kKeepAll}) {
    StripeExtractorOptions options;
    options.policy = policy;
    options.max_candidates = 3;
    StripeExtractor extractor(image.width, image.height, options);
    StripeProfile p;
    extractor.extract(image.view(), p);
    const ProfileFilterStats stats = filterProfile(p);
    EXPECT_EQ(stats.input, 800);
    if (policy == PeakPolicy::kStrongest) {
      EXPECT_EQ(stats.discontinuous, 8);  // the reflection picked in 600..607
      EXPECT_EQ(stats.rescued, 0);
      EXPECT_EQ(stats.kept, 792);
    } else {
      EXPECT_EQ(stats.discontinuous, 0);
      EXPECT_EQ(stats.rescued, 8);  // the true stripe moved from slot 1 to slot 0
      EXPECT_EQ(stats.kept, 800);
    }
    EXPECT_EQ(stats.isolated, 0);
    for (int u = 0; u < 800; ++u) {
      const int i = p.index(u);
      if (p.valid(i))
        EXPECT_LT(std::abs(p.position_px[i] - centre[u]), 0.2) << u;
      else
        EXPECT_TRUE(u >= 600 && u < 608) << u;
    }
  }
}

}  // namespace
}  // namespace lscan::pipeline

namespace lscan::pipeline {
namespace {

TEST(ProfileFilter, TrustsLongSegmentsOnBothSidesOfADepthJump) {
  // Two faces at different depths: a 12 px jump at line 400. The median of a point next to the
  // jump lies between the faces; the segments are long, so no true point is lost.
  StripeProfile p = cleanProfile(800);
  for (int l = 400; l < 800; ++l) p.position_px[l] += 12.0;
  ProfileFilterOptions options;
  options.smoothing_radius = 0;
  const StripeProfile before = p;
  const ProfileFilterStats stats = filterProfile(p, options);
  EXPECT_EQ(stats.kept, 800);
  EXPECT_EQ(stats.discontinuous, 0);
  for (int l = 0; l < 800; ++l) EXPECT_EQ(p.position_px[l], before.position_px[l]);
}

TEST(ProfileFilter, RemovesAReflectionRunShorterThanTheRadiusBesideTheStripe) {
  // A run of radius - 1 wrong points 9 px off, inside a long stripe: all removed, nothing else.
  StripeProfile p = cleanProfile(400);
  for (int l = 200; l < 209; ++l) p.position_px[l] += 9.0;
  ProfileFilterOptions options;
  options.smoothing_radius = 0;
  const ProfileFilterStats stats = filterProfile(p, options);
  EXPECT_EQ(stats.discontinuous, 9);
  EXPECT_EQ(stats.kept, 391);
  for (int l = 200; l < 209; ++l) EXPECT_EQ(p.status[l], PointStatus::kDiscontinuous);
}

TEST(ProfileFilter, SmoothingKeepsAStraightStripeAndReducesNoise) {
  const int lines = 1000;
  StripeProfile straight;
  straight.reset(ScanAxis::kPerColumn, lines, 1);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (int l = 0; l < lines; ++l) {
    straight.position_px[l] = 100.0 + 0.37 * l;
    straight.width_px[l] = 4.0f;
    straight.peak_intensity[l] = 200;
    straight.saturated_count[l] = 0;
    straight.status[l] = PointStatus::kValid;
    straight.candidate_count[l] = 1;
  }
  StripeProfile noisy = straight;
  for (int l = 0; l < lines; ++l) noisy.position_px[l] += noise(rng);
  const StripeProfile truth = straight;
  for (int radius : {1, 2, 4}) {
    ProfileFilterOptions options;
    options.smoothing_radius = radius;
    StripeProfile s = straight;
    filterProfile(s, options);
    for (int l = 0; l < lines; ++l) EXPECT_NEAR(s.position_px[l], truth.position_px[l], 1e-9);
    StripeProfile n = noisy;
    filterProfile(n, options);
    double before = 0, after = 0;
    for (int l = 20; l < lines - 20; ++l) {
      before += std::pow(noisy.position_px[l] - truth.position_px[l], 2);
      after += std::pow(n.position_px[l] - truth.position_px[l], 2);
    }
    // Independent noise: the RMS drops by about sqrt(2 r + 1), at least 85 % of that.
    EXPECT_GE(std::sqrt(before / after), 0.85 * std::sqrt(2.0 * radius + 1.0)) << "radius " << radius;
  }
}

// A profile of `slots` candidates per line: the stripe with noise, gaps, gate failures, short
// segments of either kind (consistent with the stripe or off it) and reflections in later slots.
StripeProfile randomProfile(std::mt19937& rng, int lines, int slots, double outlier_rate,
                            double gate_fail_rate) {
  StripeProfile p;
  p.reset(ScanAxis::kPerColumn, lines, slots);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.3);
  double offset = 0.0;
  for (int l = 0; l < lines; ++l) {
    if (unit(rng) < 0.01) offset += (unit(rng) < 0.5 ? -1.0 : 1.0) * (2.5 + 10.0 * unit(rng));
    for (int k = 0; k < slots; ++k) {
      const int i = p.index(l, k);
      const double base = truePosition(l) + offset;
      p.position_px[i] = k == 0 ? base + noise(rng) : base + 30.0 * unit(rng) - 15.0;
      p.width_px[i] = static_cast<float>(unit(rng) < gate_fail_rate ? 20.0 : 3.0 + unit(rng));
      p.peak_intensity[i] =
          static_cast<std::uint8_t>(unit(rng) < gate_fail_rate ? 20 : 150 + l % 100);
      p.saturated_count[i] = static_cast<std::uint16_t>(unit(rng) < 2 * gate_fail_rate ? 3 : 0);
      p.status[i] = unit(rng) < 0.03 ? PointStatus::kNoPeak : PointStatus::kValid;
    }
    if (unit(rng) < outlier_rate) p.position_px[p.index(l)] += 6.0 + 20.0 * unit(rng);
    p.candidate_count[static_cast<std::size_t>(l)] = static_cast<std::uint8_t>(slots);
  }
  return p;
}

void expectSameProfile(const StripeProfile& a, const StripeProfile& b) {
  ASSERT_EQ(a.status.size(), b.status.size());
  for (std::size_t i = 0; i < a.status.size(); ++i) {
    ASSERT_EQ(a.status[i], b.status[i]) << i;
    // Bit for bit (memcmp: NaN positions compare equal when they are the same NaN).
    ASSERT_EQ(std::memcmp(&a.position_px[i], &b.position_px[i], sizeof(double)), 0) << i;
    ASSERT_EQ(a.width_px[i], b.width_px[i]) << i;
    ASSERT_EQ(a.peak_intensity[i], b.peak_intensity[i]) << i;
    ASSERT_EQ(a.saturated_count[i], b.saturated_count[i]) << i;
  }
}

void expectSameStats(const ProfileFilterStats& a, const ProfileFilterStats& b) {
  EXPECT_EQ(a.input, b.input);
  EXPECT_EQ(a.kept, b.kept);
  EXPECT_EQ(a.low_intensity, b.low_intensity);
  EXPECT_EQ(a.saturated, b.saturated);
  EXPECT_EQ(a.bad_width, b.bad_width);
  EXPECT_EQ(a.discontinuous, b.discontinuous);
  EXPECT_EQ(a.rescued, b.rescued);
  EXPECT_EQ(a.isolated, b.isolated);
}

// The one-pass segmentation of filterProfile against the filter as its steps read (segments cut
// again before every step), on profiles that take the shortcut (step 2 changes nothing) and
// profiles that do not, with and without gate failures (one slot and none: the gates are skipped),
// with 1 and 3 slots, several option sets, and one with more segments than the shortcut records.
TEST(ProfileFilter, OnePassEqualsTheMultiPassFilterBitForBit) {
  std::mt19937 rng(29);
  std::vector<ProfileFilterOptions> option_sets(4);
  option_sets[1].reject_saturated = true;
  option_sets[1].smoothing_radius = 5;
  option_sets[2].continuity_radius = 0;
  option_sets[2].min_segment_lines = 1;
  option_sets[3].smoothing_radius = 0;
  option_sets[3].max_step_px = 0.4;  // many short segments: beyond the shortcut's record
  int shortcut = 0, recut = 0, no_gate_failure = 0;
  for (int trial = 0; trial < 320; ++trial) {
    const int slots = trial % 2 == 0 ? 1 : 3;
    const double outlier_rate = trial % 4 < 2 ? 0.0 : 0.02;
    const ProfileFilterOptions& options = option_sets[static_cast<std::size_t>(trial / 4 % 4)];
    const double gate_fail_rate = trial / 16 % 2 == 0 ? 0.01 : 0.0;
    StripeProfile fast = randomProfile(rng, 1280, slots, outlier_rate, gate_fail_rate);
    StripeProfile reference = fast;
    const ProfileFilterStats a = filterProfile(fast, options);
    const ProfileFilterStats b = filterProfileMultiPass(reference, options);
    expectSameStats(a, b);
    expectSameProfile(fast, reference);
    (a.rescued + a.discontinuous == 0 ? shortcut : recut) += 1;
    if (a.low_intensity + a.saturated + a.bad_width == 0 && slots == 1) ++no_gate_failure;
    EXPECT_GT(a.kept, 0);
  }
  EXPECT_GE(shortcut, 60);  // both paths were exercised
  EXPECT_GE(recut, 60);
  EXPECT_GE(no_gate_failure, 60);
}

}  // namespace
}  // namespace lscan::pipeline
