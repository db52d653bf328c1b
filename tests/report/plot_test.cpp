// The report plots: every writer produces a PNG of the stated size with the data drawn in the
// series colours, nice tick numbers, and InputError (naming the path) on bad paths and data.

#include "apps/report/plot.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "calib/input_error.hpp"

namespace lscan::report {
namespace {

namespace fs = std::filesystem;

class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lscan_plot_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!::testing::Test::HasFailure() && !std::getenv("LSCAN_KEEP_PLOTS")) fs::remove_all(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// Pixels close to the first palette colour (Tableau blue, BGR 180 119 31).
int countBluePixels(const cv::Mat& img) {
  int n = 0;
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
      if (std::abs(p[0] - 180) < 20 && std::abs(p[1] - 119) < 20 && std::abs(p[2] - 31) < 20) ++n;
    }
  }
  return n;
}

PlotSpec makeSpec(const std::string& title, const std::string& x_label, const std::string& y_label) {
  PlotSpec spec;
  spec.title = title;
  spec.x_label = x_label;
  spec.y_label = y_label;
  return spec;
}

cv::Mat readPng(const std::string& p) { return cv::imread(p, cv::IMREAD_COLOR); }

// The blue fraction of pixels inside the column range [c0, c1) of the image.
int countBlueInColumns(const cv::Mat& img, int c0, int c1) {
  return countBluePixels(img(cv::Rect(c0, 0, c1 - c0, img.rows)));
}

TEST(NiceTicks, StepsAreOneTwoFiveAndCoverTheRange) {
  const auto t = niceTicks(0.0, 1.0, 5);
  ASSERT_EQ(t.size(), 6u);  // 0 0.2 ... 1
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_NEAR(t.back(), 1.0, 1e-12);
  for (double lo : {-3.7, 0.013, 12.0, -1e5}) {
    for (double span : {0.004, 1.0, 37.0, 9e4}) {
      const auto ticks = niceTicks(lo, lo + span, 6);
      ASSERT_GE(ticks.size(), 3u) << lo << " " << span;
      ASSERT_LE(ticks.size(), 13u);
      const double step = ticks[1] - ticks[0];
      const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
      EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 ||
                  std::abs(mantissa - 5) < 1e-6)
          << step;
      EXPECT_GE(ticks.front(), lo - 1e-9 * span);
      EXPECT_LE(ticks.back(), lo + span + 1e-9 * span);
      EXPECT_LT(ticks.front() - lo, step + 1e-9);
      // Ticks are multiples of the step.
      EXPECT_NEAR(ticks.front() / step, std::round(ticks.front() / step),
                  1e-6 * std::max(1.0, std::abs(lo) / span));
    }
  }
  EXPECT_EQ(niceTicks(2.0, 2.0, 5).size(), 1u);
  EXPECT_TRUE(niceTicks(NAN, 1.0, 5).empty());
}

TEST_F(PlotTest, LinePlotHasStatedSizeAndDrawsTheSeries) {
  Series s{"sine", {}, {}};
  for (int i = 0; i <= 100; ++i) {
    s.x.push_back(i * 0.1);
    s.y.push_back(std::sin(i * 0.1));
  }
  PlotSpec spec = makeSpec("Line", "t [s]", "y [mm]");
  spec.width_px = 640;
  spec.height_px = 360;
  spec.y_references = {{0.5, "half"}};
  writeLinePlot(path("line.png"), spec, {s});
  const cv::Mat img = readPng(path("line.png"));
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 360);
  EXPECT_GT(countBluePixels(img), 300);
  // No temporary file is left beside the PNG.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1);
}

// The first row of the plot frame: the first row with an unbroken run of non-white pixels over
// half the image's width (text is broken by the gaps between letters).
int frameTop(const cv::Mat& img) {
  for (int r = 0; r < img.rows; ++r) {
    int run = 0, longest = 0;
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
      run = (p[0] < 200 || p[1] < 200 || p[2] < 200) ? run + 1 : 0;
      longest = std::max(longest, run);
    }
    if (2 * longest > img.cols) return r;
  }
  return img.rows;
}

// Whether a dark (text) pixel above row `rows` touches the image's left or right edge.
bool inkAtTheSides(const cv::Mat& img, int rows) {
  for (int r = 0; r < rows; ++r) {
    for (int c : {0, 1, img.cols - 2, img.cols - 1}) {
      const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
      if (p[0] < 128 && p[1] < 128 && p[2] < 128) return true;
    }
  }
  return false;
}

TEST_F(PlotTest, ALongTitleWrapsInsteadOfBeingCutOff) {
  const Series s{"a", {0, 1, 2}, {0, 1, 0}};
  PlotSpec spec = makeSpec("Short", "x", "y");
  spec.width_px = 400;
  spec.height_px = 300;
  writeLinePlot(path("short.png"), spec, {s});
  spec.title =
      "Fig. 13: translation error of the relative pose over ten trials of the platform turned "
      "in steps of ten degrees";
  writeLinePlot(path("long.png"), spec, {s});
  const cv::Mat short_img = readPng(path("short.png")), long_img = readPng(path("long.png"));
  ASSERT_FALSE(long_img.empty());
  const int top_short = frameTop(short_img), top_long = frameTop(long_img);
  EXPECT_FALSE(inkAtTheSides(long_img, top_long));
  // At 400 px the title needs two lines: the plot frame starts at least one text line lower.
  EXPECT_GT(top_long, top_short + 10) << top_short << " " << top_long;
  EXPECT_LT(top_long, top_short + 60) << top_short << " " << top_long;
}

TEST_F(PlotTest, ScatterPointsLandWhereTheAxesSay) {
  // Points only in the left part of the x range, a fixed x range: blue pixels only on the left.
  Series s{"", {}, {}};  // no label: no legend swatch on the right
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    s.x.push_back(u(rng));
    s.y.push_back(u(rng));
  }
  PlotSpec spec = makeSpec("Scatter", "x", "y");
  spec.x_min = 0.0;
  spec.x_max = 4.0;
  writeScatterPlot(path("scatter.png"), spec, {s});
  const cv::Mat img = readPng(path("scatter.png"));
  ASSERT_EQ(img.cols, 800);
  ASSERT_EQ(img.rows, 500);
  const int left = countBlueInColumns(img, 0, img.cols / 2);
  const int right = countBlueInColumns(img, img.cols / 2, img.cols);
  EXPECT_GT(left, 1000);
  EXPECT_EQ(right, 0);
}

TEST_F(PlotTest, LogAxisSkipsNonPositiveValues) {
  Series s{"decay", {0, 1, 2, 3, 4}, {1.0, 0.1, 0.0, 1e-3, -5.0}};
  PlotSpec spec = makeSpec("Log", "iteration", "cost");
  spec.y_scale = AxisScale::kLog10;
  writeLinePlot(path("log.png"), spec, {s});
  EXPECT_GT(countBluePixels(readPng(path("log.png"))), 50);
}

TEST_F(PlotTest, BarChartDrawsOneGroupPerCategory) {
  std::vector<std::string> views;
  ValueSeries a{"closed-form", {}}, b{"refined", {}};
  for (int i = 0; i < 15; ++i) {
    views.push_back(std::to_string(i));
    a.values.push_back(0.3 + 0.02 * i);
    b.values.push_back(0.2 + 0.01 * i);
  }
  a.values[3] = NAN;  // skipped, not fatal
  PlotSpec spec = makeSpec("Per-view RMS", "view", "RMS [px]");
  writeBarChart(path("bars.png"), spec, views, {a, b});
  const cv::Mat img = readPng(path("bars.png"));
  ASSERT_EQ(img.cols, 800);
  EXPECT_GT(countBluePixels(img), 1500);
}

TEST_F(PlotTest, HistogramBarsFollowTheDistribution) {
  // All samples in the upper half of [0, 2]: with a fixed range, no blue on the left.
  ValueSeries v{"error", {}};
  std::mt19937 rng(3);
  std::normal_distribution<double> n(1.5, 0.1);
  for (int i = 0; i < 2000; ++i) v.values.push_back(std::clamp(n(rng), 1.05, 2.0));
  PlotSpec spec = makeSpec("Errors", "error [mm]", "count");
  spec.x_references = {{1.2, "paper"}};
  HistogramOptions opt;
  opt.bins = 30;
  opt.range_min = 0.0;
  opt.range_max = 2.0;
  writeHistogram(path("hist.png"), spec, {v}, opt);
  const cv::Mat img = readPng(path("hist.png"));
  ASSERT_EQ(img.rows, 500);
  EXPECT_EQ(countBlueInColumns(img, 0, img.cols * 2 / 5), 0);
  EXPECT_GT(countBlueInColumns(img, img.cols / 2, img.cols), 500);
}

TEST_F(PlotTest, EmptyDataStillGivesAFigure) {
  writeHistogram(path("empty_hist.png"), makeSpec("nothing", "", ""), {});
  writeScatterPlot(path("empty_scatter.png"), makeSpec("nothing", "", ""), {{"none", {}, {}}});
  writeBarChart(path("empty_bars.png"), makeSpec("nothing", "", ""), {}, {});
  for (const char* f : {"empty_hist.png", "empty_scatter.png", "empty_bars.png"}) {
    const cv::Mat img = readPng(path(f));
    ASSERT_FALSE(img.empty()) << f;
    double lo = 0, hi = 0;
    cv::minMaxLoc(img.reshape(1), &lo, &hi);
    EXPECT_LT(lo, 100) << f;  // axes and text are drawn
  }
}

TEST_F(PlotTest, BadPathsAndDataThrowInputErrorNamingThePath) {
  const std::string missing = (dir_ / "no_such_dir" / "a.png").string();
  try {
    writeLinePlot(missing, PlotSpec{}, {{"a", {0, 1}, {0, 1}}});
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), missing);
  }
  EXPECT_FALSE(fs::exists(missing));
  const std::string p = path("bad.png");
  EXPECT_THROW(writeScatterPlot(p, PlotSpec{}, {{"a", {0, 1, 2}, {0, 1}}}), InputError);
  EXPECT_THROW(writeBarChart(p, PlotSpec{}, {"a", "b"}, {{"s", {1.0}}}), InputError);
  HistogramOptions zero_bins;
  zero_bins.bins = 0;
  EXPECT_THROW(writeHistogram(p, PlotSpec{}, {{"s", {1.0}}}, zero_bins), InputError);
  PlotSpec tiny;
  tiny.width_px = 10;
  EXPECT_THROW(writeLinePlot(p, tiny, {}), InputError);
  EXPECT_FALSE(fs::exists(p));
  // A directory in the way of the output file.
  fs::create_directories(dir_ / "is_a_dir.png");
  EXPECT_THROW(writeLinePlot(path("is_a_dir.png"), PlotSpec{}, {}), InputError);
}

}  // namespace
}  // namespace lscan::report
