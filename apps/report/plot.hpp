#pragma once
/// Small PNG plots for reports: line, scatter, bar chart and histogram.
///
/// Every function draws one figure of `spec.width_px` x `spec.height_px` pixels (8-bit RGB PNG)
/// with a title, axis labels, ticks at "nice" numbers (1, 2, 5 x 10^k), a grid and a legend
/// (when more than one series, or one series with a non-empty label). Series colours follow their
/// index in a fixed 10-colour palette. Non-finite values are skipped. An empty data set still
/// gives a figure (axes and "no data").
///
/// The PNG is written atomically (a temporary file beside `path`, then renamed): a failed call
/// leaves no file. Failures (directory missing, not writable, inconsistent series sizes) throw
/// lscan::InputError naming `path`.

#include <optional>
#include <string>
#include <vector>

namespace lscan::report {

/// A straight reference line across the plot, e.g. the paper's value. Drawn dashed, labelled.
struct ReferenceLine {
  double value = 0.0;
  std::string label;
};

enum class AxisScale { kLinear, kLog10 };

/// What every figure has: size, texts, optional reference lines and axis ranges.
struct PlotSpec {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width_px = 800;
  int height_px = 500;
  /// Vertical lines at x = value (a histogram's reference value goes here).
  std::vector<ReferenceLine> x_references;
  /// Horizontal lines at y = value.
  std::vector<ReferenceLine> y_references;
  /// Fixed axis ranges; unset = fitted to the data (and the reference lines).
  std::optional<double> x_min, x_max, y_min, y_max;
  /// kLog10 draws y on a log axis (line and scatter plots); values <= 0 are skipped.
  AxisScale y_scale = AxisScale::kLinear;
};

/// An (x, y) series; x.size() must equal y.size().
struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
};

/// A series of plain values: one per category (bar chart) or samples (histogram).
struct ValueSeries {
  std::string label;
  std::vector<double> values;
};

/// Polyline per series through its points in the given order, with small markers.
void writeLinePlot(const std::string& path, const PlotSpec& spec, const std::vector<Series>& series);

/// Markers only (filled circles, radius ~2.5 px), e.g. residuals vs depth or corner residuals.
void writeScatterPlot(const std::string& path, const PlotSpec& spec,
                      const std::vector<Series>& series);

/// Grouped bars: one group per category (x axis, labelled with `categories`), one bar per series
/// in each group, e.g. per-view reprojection RMS closed-form vs refined. Every series must have
/// categories.size() values. Many categories: labels are thinned to stay readable.
void writeBarChart(const std::string& path, const PlotSpec& spec,
                   const std::vector<std::string>& categories,
                   const std::vector<ValueSeries>& series);

struct HistogramOptions {
  int bins = 20;
  /// Bin range; unset = the range of all finite values of all series.
  std::optional<double> range_min, range_max;
};

/// Histogram of each series over common bins, overlaid as outlined, lightly filled steps;
/// y = count. Values outside the bin range are counted in the first / last bin. A reference value
/// (e.g. the paper's mean error) goes in spec.x_references.
void writeHistogram(const std::string& path, const PlotSpec& spec,
                    const std::vector<ValueSeries>& series, const HistogramOptions& options = {});

/// Tick positions at nice numbers covering [lo, hi] with about `target_count` ticks (exposed for
/// tests; the first tick >= lo, the last <= hi, the step is 1, 2 or 5 x 10^k).
std::vector<double> niceTicks(double lo, double hi, int target_count);

}  // namespace lscan::report
