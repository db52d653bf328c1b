#pragma once
/// The twin's laser sheet across its thickness, shared by the board-scene renderer
/// (sim/image_renderer) and the scan renderer (sim/scan_generator): a Gaussian beam focused at
/// kSheetWaistRangeMm from the emitter, whose power per unit length falls off as 1 / range (a fan
/// of fixed angle). docs/twin.md, "Laser".

#include <cmath>

#include "sim/scenario.hpp"

namespace lscan::sim {

/// Range from the emitter (mm) of the sheet's waist: the reference of
/// LaserSpec::thickness_sigma_mm and LaserSpec::peak_white_dn_at_250mm.
constexpr double kSheetWaistRangeMm = 250.0;

/// 1-sigma thickness of the sheet (mm) at `range_mm` from the emitter. Gaussian beam optics with
/// waist sigma0 = thickness_sigma_mm (1/e^2 radius w0 = 2 sigma0) and Rayleigh range
/// z_R = pi w0^2 / lambda: sigma(r) = sigma0 sqrt(1 + ((r - 250 mm) / z_R)^2). For the defaults
/// (0.147 mm, 635 nm) z_R = 428 mm: 6 % thicker 150 mm from the waist.
inline double sheetSigmaMm(const LaserSpec& laser, double range_mm) {
  const double sigma0 = laser.thickness_sigma_mm;
  if (!(laser.wavelength_nm > 0.0)) return sigma0;
  const double w0 = 2.0 * sigma0;
  const double z_rayleigh = 3.141592653589793 * w0 * w0 / (laser.wavelength_nm * 1e-6);
  const double x = (range_mm - kSheetWaistRangeMm) / z_rayleigh;
  return sigma0 * std::sqrt(1.0 + x * x);
}

/// Irradiance of a point `s_mm` from the laser plane and `range_mm` from the emitter, on a surface
/// facing the emitter, relative to the sheet's centre at the waist: (250 mm / range) (fan) times
/// (sigma0 / sigma(range)) (the same power in a thicker sheet) times exp(-s^2 / 2 sigma(range)^2).
/// Multiply by the cosine of incidence for a tilted surface.
inline double sheetIrradiance(const LaserSpec& laser, double s_mm, double range_mm) {
  const double sigma = sheetSigmaMm(laser, range_mm);
  return (kSheetWaistRangeMm / range_mm) * (laser.thickness_sigma_mm / sigma) *
         std::exp(-0.5 * s_mm * s_mm / (sigma * sigma));
}

}  // namespace lscan::sim
