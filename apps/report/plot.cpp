#include "apps/report/plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string_view>
#include <vector>

#include "apps/report/html.hpp"
#include "calib/input_error.hpp"

namespace lscan::report {
namespace {

// Tableau 10, as BGR.
const std::array<cv::Scalar, 10> kPalette = {
    cv::Scalar(180, 119, 31),  cv::Scalar(14, 127, 255),  cv::Scalar(44, 160, 44),
    cv::Scalar(40, 39, 214),   cv::Scalar(189, 103, 148), cv::Scalar(75, 86, 140),
    cv::Scalar(194, 119, 227), cv::Scalar(127, 127, 127), cv::Scalar(34, 189, 188),
    cv::Scalar(207, 190, 23)};
const std::array<cv::Scalar, 3> kReferenceColours = {cv::Scalar(30, 30, 30), cv::Scalar(0, 0, 170),
                                                     cv::Scalar(120, 60, 0)};
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kAxisColour(40, 40, 40);
const cv::Scalar kGridColour(225, 225, 225);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kShift = 4;  // sub-pixel bits for anti-aliased drawing
constexpr double kSubPixel = 1 << kShift;

cv::Scalar seriesColour(std::size_t i) { return kPalette[i % kPalette.size()]; }

cv::Point subPixel(double x, double y) {
  return {static_cast<int>(std::lround(x * kSubPixel)), static_cast<int>(std::lround(y * kSubPixel))};
}

std::string formatTick(double value, double step) {
  if (std::abs(value) < step * 1e-9) value = 0.0;
  char buf[64];
  const double mag = std::max(std::abs(value), step);
  if (mag >= 1e6 || step < 1e-4) {
    std::snprintf(buf, sizeof(buf), "%.3g", value);
  } else {
    const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
    std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  }
  return buf;
}

/// Linear map of one axis, data -> pixel.
struct Axis {
  double lo = 0.0, hi = 1.0;  // in plotted units (log10 of the value on a log axis)
  double p0 = 0.0, p1 = 1.0;  // pixel positions of lo and hi
  bool log10 = false;
  double toPixel(double v) const { return p0 + (v - lo) / (hi - lo) * (p1 - p0); }
};

/// Data range accumulated over every finite value.
struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
};

/// Padded, non-degenerate range [lo, hi] with optional fixed ends.
std::pair<double, double> finalRange(Range r, std::optional<double> fixed_lo,
                                     std::optional<double> fixed_hi, double pad_fraction) {
  if (r.empty()) r = Range{0.0, 1.0};
  double lo = r.lo, hi = r.hi;
  if (hi - lo <= 1e-12 * std::max(1.0, std::abs(hi))) {
    const double half = std::abs(lo) > 0 ? 0.1 * std::abs(lo) : 0.5;
    lo -= half;
    hi += half;
  } else {
    const double pad = pad_fraction * (hi - lo);
    lo -= pad;
    hi += pad;
  }
  if (fixed_lo) lo = *fixed_lo;
  if (fixed_hi) hi = *fixed_hi;
  if (!(hi > lo)) hi = lo + 1.0;
  return {lo, hi};
}

class Figure {
 public:
  Figure(const std::string& path, const PlotSpec& spec) : path_(path), spec_(spec) {
    if (spec.width_px < 200 || spec.height_px < 150 || spec.width_px > 8000 ||
        spec.height_px > 8000) {
      throw InputError(path, 0, "plot size",
                       "must be 200..8000 x 150..8000 px, got " + std::to_string(spec.width_px) +
                           " x " + std::to_string(spec.height_px));
    }
    scale_ = std::clamp(std::min(spec.width_px / 800.0, spec.height_px / 500.0), 0.6, 3.0);
    image_ = cv::Mat(spec.height_px, spec.width_px, CV_8UC3, kWhite);
    tick_font_ = 0.42 * scale_;
    label_font_ = 0.5 * scale_;
    title_font_ = 0.62 * scale_;
    thickness_ = std::max(1, static_cast<int>(std::lround(scale_)));
    title_lines_ = wrapWords(spec.title, title_font_, spec.width_px - 2 * pad());
  }

  double scale() const { return scale_; }
  const PlotSpec& spec() const { return spec_; }
  cv::Mat& image() { return image_; }
  const cv::Rect& plotRect() const { return plot_; }
  const Axis& xAxis() const { return x_; }
  const Axis& yAxis() const { return y_; }

  cv::Size textSize(const std::string& text, double font) const {
    int baseline = 0;
    return cv::getTextSize(text, kFont, font, thickness_, &baseline);
  }

  int pad() const { return static_cast<int>(10 * scale_); }

  /// Greedy word wrap of `s` into lines no wider than `width_px` (a single word wider than that
  /// gets a line of its own).
  std::vector<std::string> wrapWords(const std::string& s, double font, int width_px) const {
    std::vector<std::string> lines;
    std::istringstream words(s);
    std::string word, line;
    while (words >> word) {
      const std::string longer = line.empty() ? word : line + " " + word;
      if (!line.empty() && textSize(longer, font).width > width_px) {
        lines.push_back(line);
        line = word;
      } else {
        line = longer;
      }
    }
    if (!line.empty()) lines.push_back(line);
    return lines;
  }

  int titleLineHeight() const { return textSize("Ag", title_font_).height * 3 / 2; }

  void text(const std::string& s, cv::Point origin, double font, cv::Scalar colour,
            int extra_thickness = 0) {
    cv::putText(image_, s, origin, kFont, font, colour, thickness_ + extra_thickness, cv::LINE_AA);
  }

  /// Lays out the margins; `y_tick_width_px` is the widest y tick label.
  void layout(int y_tick_width_px, bool rotated_x_labels, int x_label_height_px) {
    const int pad = static_cast<int>(10 * scale_);
    const int title_h =
        title_lines_.empty()
            ? pad
            : textSize("Ag", title_font_).height +
                  titleLineHeight() * (static_cast<int>(title_lines_.size()) - 1) + 2 * pad;
    const int label_h = textSize("Ag", label_font_).height;
    const int tick_h = textSize("0", tick_font_).height;
    const int left = pad + (spec_.y_label.empty() ? 0 : label_h + pad) + y_tick_width_px + pad;
    const int x_ticks_h = rotated_x_labels ? x_label_height_px : tick_h;
    const int bottom = pad + x_ticks_h + pad + (spec_.x_label.empty() ? 0 : label_h + pad);
    const int right = static_cast<int>(20 * scale_);
    plot_ = cv::Rect(left, title_h, spec_.width_px - left - right,
                     spec_.height_px - title_h - bottom);
    x_.p0 = plot_.x;
    x_.p1 = plot_.x + plot_.width;
    y_.p0 = plot_.y + plot_.height;
    y_.p1 = plot_.y;
  }

  void setXRange(double lo, double hi) { x_.lo = lo, x_.hi = hi; }
  void setYRange(double lo, double hi, bool log10) { y_.lo = lo, y_.hi = hi, y_.log10 = log10; }

  /// Title, axis labels (y rotated), frame.
  void drawFrameAndLabels() {
    const int pad = static_cast<int>(10 * scale_);
    for (std::size_t i = 0; i < title_lines_.size(); ++i) {
      const cv::Size ts = textSize(title_lines_[i], title_font_);
      text(title_lines_[i],
           {std::max(pad, (spec_.width_px - ts.width) / 2),
            pad + ts.height + titleLineHeight() * static_cast<int>(i)},
           title_font_, kAxisColour, 1);
    }
    if (!spec_.x_label.empty()) {
      const cv::Size ts = textSize(spec_.x_label, label_font_);
      text(spec_.x_label,
           {std::max(pad, plot_.x + (plot_.width - ts.width) / 2), spec_.height_px - pad},
           label_font_, kAxisColour);
    }
    if (!spec_.y_label.empty()) {
      int baseline = 0;
      const cv::Size ts = cv::getTextSize(spec_.y_label, kFont, label_font_, thickness_, &baseline);
      cv::Mat strip(ts.height + baseline + 4, ts.width + 4, CV_8UC3, kWhite);
      cv::putText(strip, spec_.y_label, {2, ts.height + 2}, kFont, label_font_, kAxisColour,
                  thickness_, cv::LINE_AA);
      cv::Mat rotated;
      cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
      const int x0 = pad;
      int y0 = plot_.y + (plot_.height - rotated.rows) / 2;
      y0 = std::clamp(y0, 0, std::max(0, spec_.height_px - rotated.rows));
      const int w = std::min(rotated.cols, spec_.width_px - x0);
      const int h = std::min(rotated.rows, spec_.height_px - y0);
      if (w > 0 && h > 0) rotated(cv::Rect(0, 0, w, h)).copyTo(image_(cv::Rect(x0, y0, w, h)));
    }
  }

  void drawBorder() { cv::rectangle(image_, plot_, kAxisColour, thickness_, cv::LINE_8); }

  /// Horizontal grid + y tick labels.
  void drawYTicks(const std::vector<double>& ticks_plotted, const std::vector<std::string>& labels) {
    for (std::size_t i = 0; i < ticks_plotted.size(); ++i) {
      const int py = static_cast<int>(std::lround(y_.toPixel(ticks_plotted[i])));
      cv::line(image_, {plot_.x, py}, {plot_.x + plot_.width, py}, kGridColour, 1);
      cv::line(image_, {plot_.x - static_cast<int>(5 * scale_), py}, {plot_.x, py}, kAxisColour,
               thickness_);
      const cv::Size ts = textSize(labels[i], tick_font_);
      text(labels[i], {plot_.x - static_cast<int>(8 * scale_) - ts.width, py + ts.height / 2},
           tick_font_, kAxisColour);
    }
  }

  /// Vertical grid + x tick labels (horizontal text).
  void drawXTicks(const std::vector<double>& ticks, const std::vector<std::string>& labels) {
    for (std::size_t i = 0; i < ticks.size(); ++i) {
      const int px = static_cast<int>(std::lround(x_.toPixel(ticks[i])));
      cv::line(image_, {px, plot_.y}, {px, plot_.y + plot_.height}, kGridColour, 1);
      drawXTickLabel(px, labels[i], true);
    }
  }

  void drawXTickLabel(int px, const std::string& label, bool mark) {
    const int bottom = plot_.y + plot_.height;
    if (mark) {
      cv::line(image_, {px, bottom}, {px, bottom + static_cast<int>(5 * scale_)}, kAxisColour,
               thickness_);
    }
    const cv::Size ts = textSize(label, tick_font_);
    text(label, {px - ts.width / 2, bottom + static_cast<int>(10 * scale_) + ts.height},
         tick_font_, kAxisColour);
  }

  /// Line segment in data coordinates (plotted units), clipped to the plot rectangle.
  void segment(double x0, double y0, double x1, double y1, cv::Scalar colour, int thickness) {
    cv::Point a = subPixel(x_.toPixel(x0), y_.toPixel(y0));
    cv::Point b = subPixel(x_.toPixel(x1), y_.toPixel(y1));
    const cv::Rect clip(plot_.x * kSubPixel, plot_.y * kSubPixel, (plot_.width + 1) * kSubPixel,
                        (plot_.height + 1) * kSubPixel);
    if (!cv::clipLine(clip, a, b)) return;
    cv::line(image_, a, b, colour, thickness, cv::LINE_AA, kShift);
  }

  bool inside(double px, double py) const {
    return px >= plot_.x - 0.5 && px <= plot_.x + plot_.width + 0.5 && py >= plot_.y - 0.5 &&
           py <= plot_.y + plot_.height + 0.5;
  }

  void marker(double x, double y, cv::Scalar colour, double radius_px) {
    const double px = x_.toPixel(x), py = y_.toPixel(y);
    if (!inside(px, py)) return;
    cv::circle(image_, subPixel(px, py), static_cast<int>(std::lround(radius_px * kSubPixel)),
               colour, cv::FILLED, cv::LINE_AA, kShift);
  }

  /// Dashed reference lines (x: vertical, y: horizontal); appended to the legend.
  void drawReferences() {
    std::size_t k = 0;
    const double dash = 8 * scale_;
    for (const ReferenceLine& r : spec_.x_references) {
      const cv::Scalar c = kReferenceColours[k++ % kReferenceColours.size()];
      if (!std::isfinite(r.value)) continue;
      for (double t = y_.p1; t < y_.p0; t += 2 * dash) {
        const double px = x_.toPixel(r.value);
        if (px < plot_.x || px > plot_.x + plot_.width) break;
        cv::line(image_, subPixel(px, t), subPixel(px, std::min(t + dash, y_.p0)), c,
                 thickness_ + 1, cv::LINE_AA, kShift);
      }
      legend_.push_back({r.label, c, LegendKind::kDashed});
    }
    for (const ReferenceLine& r : spec_.y_references) {
      const cv::Scalar c = kReferenceColours[k++ % kReferenceColours.size()];
      const double v = y_.log10 ? (r.value > 0 ? std::log10(r.value) : NAN) : r.value;
      if (!std::isfinite(v)) continue;
      const double py = y_.toPixel(v);
      if (py >= plot_.y && py <= plot_.y + plot_.height) {
        for (double t = x_.p0; t < x_.p1; t += 2 * dash) {
          cv::line(image_, subPixel(t, py), subPixel(std::min(t + dash, x_.p1), py), c,
                   thickness_ + 1, cv::LINE_AA, kShift);
        }
      }
      legend_.push_back({r.label, c, LegendKind::kDashed});
    }
  }

  enum class LegendKind { kLine, kMarker, kBox, kDashed };
  struct LegendEntry {
    std::string label;
    cv::Scalar colour;
    LegendKind kind;
  };
  void addLegend(const std::string& label, cv::Scalar colour, LegendKind kind) {
    legend_.push_back({label, colour, kind});
  }

  /// Legend box in the top-right corner of the plot; entries with empty labels are skipped.
  void drawLegend() {
    std::vector<LegendEntry> entries;
    for (const LegendEntry& e : legend_) {
      if (!e.label.empty()) entries.push_back(e);
    }
    if (entries.empty()) return;
    const int pad = static_cast<int>(6 * scale_);
    const int swatch = static_cast<int>(22 * scale_);
    const int row_h = textSize("Ag", tick_font_).height + static_cast<int>(8 * scale_);
    int text_w = 0;
    for (const LegendEntry& e : entries) text_w = std::max(text_w, textSize(e.label, tick_font_).width);
    const int box_w = std::min(plot_.width - 2 * pad, pad * 3 + swatch + text_w);
    const int box_h = pad * 2 + row_h * static_cast<int>(entries.size());
    // The plot corner where the box hides the fewest drawn pixels (top right first on ties).
    const int left_x = plot_.x + pad, right_x = plot_.x + plot_.width - box_w - pad;
    const int top_y = plot_.y + pad, bottom_y = plot_.y + plot_.height - box_h - pad;
    const std::array<cv::Point, 4> corners = {cv::Point(right_x, top_y), cv::Point(left_x, top_y),
                                              cv::Point(right_x, bottom_y),
                                              cv::Point(left_x, bottom_y)};
    const cv::Rect image_rect(0, 0, image_.cols, image_.rows);
    cv::Rect box(corners[0], cv::Size(box_w, box_h));
    long best = -1;
    for (const cv::Point& corner : corners) {
      const cv::Rect candidate = cv::Rect(corner, cv::Size(box_w, box_h)) & image_rect;
      long covered = 0;
      for (int r = candidate.y; r < candidate.y + candidate.height; ++r) {
        for (int c = candidate.x; c < candidate.x + candidate.width; ++c) {
          const cv::Vec3b p = image_.at<cv::Vec3b>(r, c);
          covered += (p[0] < 215 || p[1] < 215 || p[2] < 215) ? 1 : 0;  // not white, not grid
        }
      }
      if (best < 0 || covered < best) best = covered, box = candidate;
    }
    cv::Mat roi = image_(box & image_rect);
    cv::Mat white(roi.size(), roi.type(), kWhite);
    cv::addWeighted(roi, 0.15, white, 0.85, 0.0, roi);
    cv::rectangle(image_, box, cv::Scalar(170, 170, 170), 1);
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const LegendEntry& e = entries[i];
      const int cy = box.y + pad + row_h * static_cast<int>(i) + row_h / 2;
      const int sx = box.x + pad;
      switch (e.kind) {
        case LegendKind::kLine:
          cv::line(image_, {sx, cy}, {sx + swatch, cy}, e.colour, thickness_ + 1, cv::LINE_AA);
          cv::circle(image_, {sx + swatch / 2, cy}, static_cast<int>(3 * scale_), e.colour,
                     cv::FILLED, cv::LINE_AA);
          break;
        case LegendKind::kMarker:
          cv::circle(image_, {sx + swatch / 2, cy}, static_cast<int>(3.5 * scale_), e.colour,
                     cv::FILLED, cv::LINE_AA);
          break;
        case LegendKind::kBox:
          cv::rectangle(image_, cv::Rect(sx, cy - row_h / 3, swatch, 2 * row_h / 3), e.colour,
                        cv::FILLED);
          break;
        case LegendKind::kDashed:
          cv::line(image_, {sx, cy}, {sx + swatch / 3, cy}, e.colour, thickness_ + 1, cv::LINE_AA);
          cv::line(image_, {sx + 2 * swatch / 3, cy}, {sx + swatch, cy}, e.colour, thickness_ + 1,
                   cv::LINE_AA);
          break;
      }
      const cv::Size ts = textSize(e.label, tick_font_);
      text(e.label, {sx + swatch + pad, cy + ts.height / 2}, tick_font_, kAxisColour);
    }
  }

  void drawNoData() {
    const cv::Size ts = textSize("no data", label_font_);
    text("no data", {plot_.x + (plot_.width - ts.width) / 2, plot_.y + (plot_.height + ts.height) / 2},
         label_font_, cv::Scalar(150, 150, 150));
  }

  double tickFont() const { return tick_font_; }
  int thickness() const { return thickness_; }

  /// PNG-encodes and writes atomically.
  void write() const {
    std::vector<uchar> png;
    if (!cv::imencode(".png", image_, png)) throw InputError(path_, 0, "", "PNG encoding failed");
    writeReportFile(path_, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  }

 private:
  std::string path_;
  PlotSpec spec_;
  cv::Mat image_;
  cv::Rect plot_;
  Axis x_, y_;
  double scale_ = 1.0;
  double tick_font_ = 0.4, label_font_ = 0.5, title_font_ = 0.6;
  std::vector<std::string> title_lines_;
  int thickness_ = 1;
  std::vector<LegendEntry> legend_;
};

struct TickSet {
  std::vector<double> at;  // in plotted units
  std::vector<std::string> labels;
};

TickSet linearTicks(double lo, double hi, int target) {
  TickSet t;
  t.at = niceTicks(lo, hi, target);
  const double step = t.at.size() >= 2 ? t.at[1] - t.at[0] : std::max(std::abs(hi - lo), 1e-12);
  for (double v : t.at) t.labels.push_back(formatTick(v, step));
  return t;
}

/// Ticks on a log10 axis (lo, hi in log10 units): decades, or 1-2-5 when less than ~2 decades.
TickSet logTicks(double lo, double hi) {
  TickSet t;
  const int k0 = static_cast<int>(std::floor(lo)), k1 = static_cast<int>(std::ceil(hi));
  const bool fine = (hi - lo) < 2.5;
  for (int k = k0; k <= k1; ++k) {
    for (double m : fine ? std::vector<double>{1, 2, 5} : std::vector<double>{1}) {
      const double v = std::log10(m) + k;
      if (v < lo - 1e-9 || v > hi + 1e-9) continue;
      char buf[32];
      const double value = m * std::pow(10.0, k);
      if (k >= -3 && k <= 4) {
        std::snprintf(buf, sizeof(buf), "%.*f", std::max(0, -k), value);
      } else {
        std::snprintf(buf, sizeof(buf), "%ge%d", m, k);
      }
      t.at.push_back(v);
      t.labels.push_back(buf);
    }
  }
  if (t.at.size() < 2) return linearTicks(lo, hi, 5);  // fallback: exponents as numbers
  return t;
}

int maxWidth(const Figure& f, const std::vector<std::string>& labels) {
  int w = 0;
  for (const std::string& s : labels) w = std::max(w, f.textSize(s, f.tickFont()).width);
  return w;
}

void checkSeries(const std::string& path, const std::vector<Series>& series) {
  for (const Series& s : series) {
    if (s.x.size() != s.y.size()) {
      throw InputError(path, 0, "series '" + s.label + "'",
                       "x has " + std::to_string(s.x.size()) + " values, y has " +
                           std::to_string(s.y.size()));
    }
  }
}

double plottedY(double y, bool log10) {
  if (!log10) return y;
  return y > 0 ? std::log10(y) : std::numeric_limits<double>::quiet_NaN();
}

enum class XYStyle { kLine, kScatter };

void writeXY(const std::string& path, const PlotSpec& spec, const std::vector<Series>& series,
             XYStyle style) {
  checkSeries(path, series);
  Figure fig(path, spec);
  const bool log_y = spec.y_scale == AxisScale::kLog10;
  Range rx, ry;
  bool any = false;
  for (const Series& s : series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const double py = plottedY(s.y[i], log_y);
      if (!std::isfinite(s.x[i]) || !std::isfinite(py)) continue;
      rx.add(s.x[i]);
      ry.add(py);
      any = true;
    }
  }
  for (const ReferenceLine& r : spec.x_references) rx.add(r.value);
  for (const ReferenceLine& r : spec.y_references) ry.add(plottedY(r.value, log_y));
  auto [x_lo, x_hi] = finalRange(rx, spec.x_min, spec.x_max, 0.03);
  auto [y_lo, y_hi] = finalRange(ry, spec.y_min ? std::optional(plottedY(*spec.y_min, log_y)) : std::nullopt,
                                 spec.y_max ? std::optional(plottedY(*spec.y_max, log_y)) : std::nullopt,
                                 0.05);
  const TickSet yt = log_y ? logTicks(y_lo, y_hi) : linearTicks(y_lo, y_hi, 6);
  const TickSet xt = linearTicks(x_lo, x_hi, std::max(3, spec.width_px / 110));
  fig.layout(maxWidth(fig, yt.labels), false, 0);
  fig.setXRange(x_lo, x_hi);
  fig.setYRange(y_lo, y_hi, log_y);
  fig.drawFrameAndLabels();
  fig.drawYTicks(yt.at, yt.labels);
  fig.drawXTicks(xt.at, xt.labels);
  const int thick = fig.thickness() + 1;
  const double radius = (style == XYStyle::kLine ? 2.5 : 2.5) * fig.scale();
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const cv::Scalar c = seriesColour(k);
    if (style == XYStyle::kLine) {
      bool have_prev = false;
      double px = 0, py = 0;
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        const double y = plottedY(s.y[i], log_y);
        if (!std::isfinite(s.x[i]) || !std::isfinite(y)) {
          have_prev = false;  // a gap
          continue;
        }
        if (have_prev) fig.segment(px, py, s.x[i], y, c, thick);
        px = s.x[i], py = y, have_prev = true;
      }
      // Markers only when they stay distinguishable.
      if (s.x.size() <= 60) {
        for (std::size_t i = 0; i < s.x.size(); ++i) {
          const double y = plottedY(s.y[i], log_y);
          if (std::isfinite(s.x[i]) && std::isfinite(y)) fig.marker(s.x[i], y, c, radius);
        }
      }
    } else {
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        const double y = plottedY(s.y[i], log_y);
        if (std::isfinite(s.x[i]) && std::isfinite(y)) fig.marker(s.x[i], y, c, radius);
      }
    }
    fig.addLegend(s.label, c,
                  style == XYStyle::kLine ? Figure::LegendKind::kLine : Figure::LegendKind::kMarker);
  }
  fig.drawReferences();
  fig.drawBorder();
  if (!any) fig.drawNoData();
  fig.drawLegend();
  fig.write();
}

}  // namespace

std::vector<double> niceTicks(double lo, double hi, int target_count) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return ticks;
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo <= 0) return {lo};
  target_count = std::max(target_count, 2);
  const double raw = (hi - lo) / target_count;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag;
  const double step = (r < 1.5 ? 1.0 : r < 3.5 ? 2.0 : r < 7.5 ? 5.0 : 10.0) * mag;
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int i = 0;; ++i) {
    const double v = first + i * step;
    if (v > hi + step * 1e-9) break;
    ticks.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
    if (i > 1000) break;
  }
  return ticks;
}

void writeLinePlot(const std::string& path, const PlotSpec& spec, const std::vector<Series>& series) {
  writeXY(path, spec, series, XYStyle::kLine);
}

void writeScatterPlot(const std::string& path, const PlotSpec& spec,
                      const std::vector<Series>& series) {
  writeXY(path, spec, series, XYStyle::kScatter);
}

void writeBarChart(const std::string& path, const PlotSpec& spec,
                   const std::vector<std::string>& categories,
                   const std::vector<ValueSeries>& series) {
  for (const ValueSeries& s : series) {
    if (s.values.size() != categories.size()) {
      throw InputError(path, 0, "series '" + s.label + "'",
                       "has " + std::to_string(s.values.size()) + " values for " +
                           std::to_string(categories.size()) + " categories");
    }
  }
  Figure fig(path, spec);
  Range ry;
  ry.add(0.0);
  bool any = false;
  for (const ValueSeries& s : series) {
    for (double v : s.values) {
      if (std::isfinite(v)) any = true;
      ry.add(v);
    }
  }
  for (const ReferenceLine& r : spec.y_references) ry.add(r.value);
  auto [y_lo, y_hi] = finalRange(ry, spec.y_min, spec.y_max, 0.0);
  if (!spec.y_max) y_hi += 0.08 * (y_hi - y_lo);  // head room for the legend
  if (!spec.y_min && ry.lo < 0) y_lo -= 0.05 * (y_hi - y_lo);
  const TickSet yt = linearTicks(y_lo, y_hi, 6);
  fig.layout(maxWidth(fig, yt.labels), false, 0);
  fig.setXRange(0.0, std::max<double>(1.0, static_cast<double>(categories.size())));
  fig.setYRange(y_lo, y_hi, false);
  fig.drawFrameAndLabels();
  fig.drawYTicks(yt.at, yt.labels);
  const cv::Rect& plot = fig.plotRect();
  const double group_w = plot.width / std::max<double>(1.0, static_cast<double>(categories.size()));
  const std::size_t n_series = std::max<std::size_t>(1, series.size());
  const double bar_w = group_w * 0.8 / static_cast<double>(n_series);
  // Thin the category labels so that they do not overlap.
  const int label_w = maxWidth(fig, categories) + static_cast<int>(8 * fig.scale());
  const std::size_t every =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(label_w / std::max(1.0, group_w))));
  const double zero_py = fig.yAxis().toPixel(std::clamp(0.0, y_lo, y_hi));
  for (std::size_t i = 0; i < categories.size(); ++i) {
    const double gx = plot.x + group_w * static_cast<double>(i);
    for (std::size_t k = 0; k < series.size(); ++k) {
      const double v = series[k].values[i];
      if (!std::isfinite(v)) continue;
      const double x0 = gx + group_w * 0.1 + bar_w * static_cast<double>(k);
      const double py = fig.yAxis().toPixel(std::clamp(v, y_lo, y_hi));
      const int top = static_cast<int>(std::lround(std::min(py, zero_py)));
      const int bottom = static_cast<int>(std::lround(std::max(py, zero_py)));
      const int left = static_cast<int>(std::lround(x0));
      const int right = std::max(left + 1, static_cast<int>(std::lround(x0 + bar_w)) - 1);
      cv::rectangle(fig.image(), cv::Rect(left, top, right - left, std::max(1, bottom - top)),
                    seriesColour(k), cv::FILLED);
    }
    if (i % every == 0) {
      fig.drawXTickLabel(static_cast<int>(std::lround(gx + group_w / 2)), categories[i], true);
    }
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    fig.addLegend(series[k].label, seriesColour(k), Figure::LegendKind::kBox);
  }
  fig.drawReferences();
  fig.drawBorder();
  if (!any) fig.drawNoData();
  fig.drawLegend();
  fig.write();
}

void writeHistogram(const std::string& path, const PlotSpec& spec,
                    const std::vector<ValueSeries>& series, const HistogramOptions& options) {
  if (options.bins < 1 || options.bins > 10000) {
    throw InputError(path, 0, "histogram bins", "must be 1..10000, got " + std::to_string(options.bins));
  }
  Figure fig(path, spec);
  Range rv;
  for (const ValueSeries& s : series) {
    for (double v : s.values) rv.add(v);
  }
  const bool any = !rv.empty();
  if (!any) rv = Range{0.0, 1.0};
  double lo = options.range_min.value_or(rv.lo);
  double hi = options.range_max.value_or(rv.hi);
  if (!(hi > lo)) {
    const double half = std::abs(lo) > 0 ? 0.05 * std::abs(lo) : 0.5;
    lo -= half;
    hi += half;
  }
  const int bins = options.bins;
  const double width = (hi - lo) / bins;
  std::vector<std::vector<int>> counts(series.size(), std::vector<int>(bins, 0));
  int max_count = 0;
  for (std::size_t k = 0; k < series.size(); ++k) {
    for (double v : series[k].values) {
      if (!std::isfinite(v)) continue;
      const int b = std::clamp(static_cast<int>(std::floor((v - lo) / width)), 0, bins - 1);
      max_count = std::max(max_count, ++counts[k][b]);
    }
  }
  Range rx;
  rx.add(lo);
  rx.add(hi);
  for (const ReferenceLine& r : spec.x_references) rx.add(r.value);
  auto [x_lo, x_hi] = finalRange(rx, spec.x_min, spec.x_max, 0.02);
  const double y_hi = spec.y_max.value_or(std::max(1.0, max_count * 1.12));
  const double y_lo = spec.y_min.value_or(0.0);
  TickSet yt = linearTicks(y_lo, y_hi, 6);
  if (yt.at.size() >= 2 && yt.at[1] - yt.at[0] < 1.0) yt = linearTicks(y_lo, y_hi, static_cast<int>(y_hi - y_lo));
  const TickSet xt = linearTicks(x_lo, x_hi, std::max(3, spec.width_px / 110));
  fig.layout(maxWidth(fig, yt.labels), false, 0);
  fig.setXRange(x_lo, x_hi);
  fig.setYRange(y_lo, y_hi, false);
  fig.drawFrameAndLabels();
  fig.drawYTicks(yt.at, yt.labels);
  fig.drawXTicks(xt.at, xt.labels);
  const Axis& ax = fig.xAxis();
  const Axis& ay = fig.yAxis();
  const double zero = ay.toPixel(std::clamp(0.0, y_lo, y_hi));
  // Light fills first (blended), then the outlines on top.
  for (std::size_t k = 0; k < series.size(); ++k) {
    cv::Mat overlay = fig.image().clone();
    for (int b = 0; b < bins; ++b) {
      if (counts[k][b] == 0) continue;
      const int l = static_cast<int>(std::lround(ax.toPixel(lo + b * width)));
      const int r = static_cast<int>(std::lround(ax.toPixel(lo + (b + 1) * width)));
      const int t = static_cast<int>(std::lround(ay.toPixel(std::min<double>(counts[k][b], y_hi))));
      cv::rectangle(overlay, cv::Rect(l, t, std::max(1, r - l), std::max(1, static_cast<int>(zero) - t)),
                    seriesColour(k), cv::FILLED);
    }
    const double alpha = series.size() > 1 ? 0.3 : 0.55;
    cv::addWeighted(overlay, alpha, fig.image(), 1.0 - alpha, 0.0, fig.image());
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const cv::Scalar c = seriesColour(k);
    double prev = 0.0;
    for (int b = 0; b < bins; ++b) {
      const double x0 = lo + b * width, x1 = lo + (b + 1) * width;
      const double h = counts[k][b];
      // Outline only around non-empty bins: no line along the zero axis.
      if (prev > 0 || h > 0) fig.segment(x0, prev, x0, h, c, fig.thickness() + 1);
      if (h > 0) fig.segment(x0, h, x1, h, c, fig.thickness() + 1);
      prev = h;
    }
    if (prev > 0) fig.segment(hi, prev, hi, 0.0, c, fig.thickness() + 1);
    fig.addLegend(series[k].label, c, Figure::LegendKind::kBox);
  }
  fig.drawReferences();
  fig.drawBorder();
  if (!any) fig.drawNoData();
  fig.drawLegend();
  fig.write();
}

}  // namespace lscan::report
