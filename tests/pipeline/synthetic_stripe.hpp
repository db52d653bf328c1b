#pragma once
// Test helper: analytic laser stripes. A Gaussian cross-section of standard deviation sigma_px is
// integrated over each pixel's extent [a - 0.5, a + 0.5] (pixel centres at integers), so the true
// centre is known exactly; then background, Gaussian noise, rounding and clipping to 0..255.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "calib/image.hpp"

namespace lscan::pipeline::test {

/// Float image being composed, row-major.
struct Canvas {
  int width = 0;
  int height = 0;
  std::vector<double> value;
  Canvas(int w, int h, double background = 0.0)
      : width(w), height(h), value(static_cast<std::size_t>(w) * h, background) {}
  double& at(int u, int v) { return value[static_cast<std::size_t>(v) * width + u]; }
};

/// Mean intensity over [a - 0.5, a + 0.5] of amplitude * exp(-(x - c)^2 / (2 sigma^2)).
inline double integratedGaussian(double a, double c, double sigma, double amplitude) {
  const double k = 1.0 / (std::sqrt(2.0) * sigma);
  const double mass = 0.5 * (std::erf((a + 0.5 - c) * k) - std::erf((a - 0.5 - c) * k));
  return amplitude * std::sqrt(2.0 * M_PI) * sigma * mass;
}

/// Adds a stripe with centre row centre_row[u] in column u (NaN: none in that column).
inline void addStripeAcrossColumns(Canvas& canvas, const std::vector<double>& centre_row,
                                   double sigma_px, double amplitude) {
  for (int u = 0; u < canvas.width; ++u) {
    const double c = centre_row[u];
    if (!std::isfinite(c)) continue;
    const int v0 = std::max(0, static_cast<int>(std::floor(c - 8 * sigma_px)));
    const int v1 = std::min(canvas.height - 1, static_cast<int>(std::ceil(c + 8 * sigma_px)));
    for (int v = v0; v <= v1; ++v) canvas.at(u, v) += integratedGaussian(v, c, sigma_px, amplitude);
  }
}

/// Rounds to 8 bits after adding noise of the given standard deviation (DN); clips to 0..255.
inline GrayImage quantize(const Canvas& canvas, double noise_dn, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_dn > 0 ? noise_dn : 1.0);
  GrayImage image(canvas.width, canvas.height);
  for (std::size_t i = 0; i < canvas.value.size(); ++i) {
    const double x = canvas.value[i] + (noise_dn > 0 ? noise(rng) : 0.0);
    image.pixels[i] = static_cast<std::uint8_t>(std::clamp(std::lround(x), 0L, 255L));
  }
  return image;
}

/// The transpose (a near-horizontal stripe becomes near-vertical).
inline GrayImage transpose(const GrayImage& image) {
  GrayImage t(image.height, image.width);
  for (int v = 0; v < image.height; ++v)
    for (int u = 0; u < image.width; ++u) t.row(u)[v] = image.pixels[v * image.width + u];
  return t;
}

/// Random sub-pixel centre per column, uniform in [lo, hi).
inline std::vector<double> randomCentres(int width, double lo, double hi, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<double> c(width);
  for (double& x : c) x = u(rng);
  return c;
}

}  // namespace lscan::pipeline::test
