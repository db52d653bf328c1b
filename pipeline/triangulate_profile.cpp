#include "pipeline/triangulate_profile.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace lscan::pipeline {

void ProfilePoints::reserve(int capacity) {
  if (capacity > this->capacity()) {
    points_mm.resize(capacity);
    line.resize(capacity);
    intensity.resize(capacity);
    width_px.resize(capacity);
    scratch_px.resize(capacity);
  }
}

namespace {

using calib::TriangulationStatus;

// calib::intersectRayWithPlane for the table's rays r = (x, y, 1), with the angle test
// asin(|n . r| / |r|) < a written as |n . r| < sin(a) |r| (a <= pi / 2; beyond, every ray grazes):
// the same verdicts and the same bits of p = r d / (n . r), without an asin per point.
struct RayPlane {
  RayPlane(const calib::LaserPlane& plane, const calib::TriangulationOptions& options)
      : n(plane.normal_cam),
        d(plane.distance_mm),
        min_depth(options.min_depth_mm),
        max_depth(options.max_depth_mm),
        all_grazing(!(d > 0.0) || options.min_ray_plane_angle_rad > 0.5 * M_PI),
        sin_a(std::sin(options.min_ray_plane_angle_rad)) {}

  // |n . r| < sin(a) |r|, from the squares when they are clearly apart (no square root: the usual
  // case), else exactly as written. Both squares carry a few ulp of rounding, far below the
  // margin, so the verdict is always the exact one.
  bool grazes(double n_dot_r, const Eigen::Vector3d& ray) const {
    const double lhs = n_dot_r * n_dot_r;
    const double rhs = sin_a * sin_a * ray.squaredNorm();
    if (lhs > rhs * (1.0 + kMargin)) return false;
    if (lhs < rhs * (1.0 - kMargin)) return true;
    return std::abs(n_dot_r) < sin_a * ray.norm();
  }

  /// The verdict for the ray (x, y, 1) and, when kOk, the point p (camera frame).
  TriangulationStatus intersect(const Eigen::Vector2d& xy, Eigen::Vector3d& p) const {
    const Eigen::Vector3d ray(xy.x(), xy.y(), 1.0);
    const double n_dot_r = n.dot(ray);
    if (!xy.allFinite()) return TriangulationStatus::kUndistortFailed;
    if (all_grazing || n_dot_r == 0.0 || grazes(n_dot_r, ray)) return TriangulationStatus::kGrazing;
    p = ray * (d / n_dot_r);  // eq. (15)
    if (!(p.z() > min_depth)) return TriangulationStatus::kBehindCamera;
    if (p.z() > max_depth) return TriangulationStatus::kTooFar;
    return TriangulationStatus::kOk;
  }

  static constexpr double kMargin = 1e-9;
  Eigen::Vector3d n;
  double d, min_depth, max_depth;
  bool all_grazing;
  double sin_a;
};

// The scalar loop over the lines; `finish` maps each kept camera-frame point to the stored one
// (the identity, or the move to the base frame).
template <class Finish>
ProfileTriangulationStats triangulateScalar(const StripeProfile& profile,
                                            const calib::RayTable& rays, const RayPlane& plane,
                                            ProfilePoints& out, const Finish& finish) {
  ProfileTriangulationStats stats;
  const double u_max = rays.width() - 1, v_max = rays.height() - 1;
  const bool per_column = profile.axis == ScanAxis::kPerColumn;
  // Per column, u is a whole pixel column: the table interpolates along v only (same bits).
  const bool in_column = per_column && rays.complete();
  const int slots = profile.slots_per_line;
  int count = 0;
  for (int l = 0, i = 0; l < profile.line_count; ++l, i += slots) {
    if (!profile.valid(i)) continue;
    ++stats.input;
    // profile.pixel(i), without its division by the slot count.
    const double position = profile.position_px[static_cast<std::size_t>(i)];
    const double u = per_column ? static_cast<double>(l) : position;
    const double v = per_column ? position : static_cast<double>(l);
    if (!(u >= 0.0 && u <= u_max && v >= 0.0 && v <= v_max)) {
      ++stats.outside_table;
      continue;
    }
    const Eigen::Vector2d xy = in_column ? rays.interpolateInColumn(l, v) : rays.interpolate(u, v);
    Eigen::Vector3d p;
    const TriangulationStatus status = plane.intersect(xy, p);
    ++stats.by_status[static_cast<int>(status)];
    if (status != TriangulationStatus::kOk) continue;
    out.points_mm[count] = finish(p);
    out.line[count] = static_cast<std::uint16_t>(l);
    out.intensity[count] = profile.peak_intensity[static_cast<std::size_t>(i)];
    out.width_px[count] = profile.width_px[static_cast<std::size_t>(i)];
    ++count;
  }
  out.count = count;
  return stats;
}

#if defined(__SSE2__)
// What the kernels of triangulateColumns need: the gathered candidates, the table, the plane and
// the pose, and the output.
struct ColumnJob {
  const double* v;          // gathered positions
  std::uint16_t* line;      // gathered lines in, kept lines out (compacted in place)
  const double* table;      // RayTable::data()
  std::ptrdiff_t row;       // doubles per table row
  int last_cell_row, last_row;
  const RayPlane* plane;
  const Eigen::Isometry3d* T_base_cam;
  double* points;  // x y z per kept point
};

// Points j, j + 1 in the usual case (see triangulateColumns); false when a lane is not.
inline bool pairSse2(const ColumnJob& job, int j, int count) {
  const RayPlane& plane = *job.plane;
  const int l0 = job.line[j], l1 = job.line[j + 1];
  // interpolateInColumn: v0 = min(floor(v), h - 2), v1 = min(v0 + 1, h - 1), t = v - v0.
  const int v00 = std::min(static_cast<int>(job.v[j]), job.last_cell_row);
  const int v01 = std::min(static_cast<int>(job.v[j + 1]), job.last_cell_row);
  const int v10 = std::min(v00 + 1, job.last_row), v11 = std::min(v01 + 1, job.last_row);
  const __m128d a0 = _mm_loadu_pd(job.table + v00 * job.row + 2 * l0);
  const __m128d a1 = _mm_loadu_pd(job.table + v01 * job.row + 2 * l1);
  const __m128d b0 = _mm_loadu_pd(job.table + v10 * job.row + 2 * l0);
  const __m128d b1 = _mm_loadu_pd(job.table + v11 * job.row + 2 * l1);
  const __m128d one = _mm_set1_pd(1.0);
  const __m128d tv = _mm_sub_pd(_mm_loadu_pd(job.v + j), _mm_set_pd(v01, v00));
  const __m128d w = _mm_sub_pd(one, tv);
  const __m128d x = _mm_add_pd(_mm_mul_pd(w, _mm_unpacklo_pd(a0, a1)),
                               _mm_mul_pd(tv, _mm_unpacklo_pd(b0, b1)));
  const __m128d y = _mm_add_pd(_mm_mul_pd(w, _mm_unpackhi_pd(a0, a1)),
                               _mm_mul_pd(tv, _mm_unpackhi_pd(b0, b1)));
  const __m128d n_dot_r =
      _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_set1_pd(plane.n.x()), x),
                            _mm_mul_pd(_mm_set1_pd(plane.n.y()), y)),
                 _mm_set1_pd(plane.n.z()));
  const __m128d norm2 = _mm_add_pd(_mm_add_pd(_mm_mul_pd(x, x), _mm_mul_pd(y, y)), one);
  const __m128d lhs = _mm_mul_pd(n_dot_r, n_dot_r);
  const __m128d rhs = _mm_mul_pd(_mm_set1_pd(plane.sin_a * plane.sin_a), norm2);
  const __m128d s = _mm_div_pd(_mm_set1_pd(plane.d), n_dot_r);  // z = 1 * s = s
  // Clearly not grazing (so n . r != 0 and nothing is NaN: the table is complete, so x and y are
  // finite), and the depth within the gates.
  __m128d usual = _mm_cmpgt_pd(lhs, _mm_mul_pd(rhs, _mm_set1_pd(1.0 + RayPlane::kMargin)));
  usual = _mm_and_pd(usual, _mm_cmpgt_pd(s, _mm_set1_pd(plane.min_depth)));
  usual = _mm_and_pd(usual, _mm_cmple_pd(s, _mm_set1_pd(plane.max_depth)));
  if (_mm_movemask_pd(usual) != 3) return false;
  const __m128d p[3] = {_mm_mul_pd(x, s), _mm_mul_pd(y, s), s};
  const Eigen::Matrix3d& R = job.T_base_cam->linear();
  const Eigen::Vector3d& t = job.T_base_cam->translation();
  __m128d q[3];
  for (int a = 0; a < 3; ++a) {
    const __m128d sum = _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_set1_pd(R(a, 0)), p[0]),
                                              _mm_mul_pd(_mm_set1_pd(R(a, 1)), p[1])),
                                   _mm_mul_pd(_mm_set1_pd(R(a, 2)), p[2]));
    q[a] = _mm_add_pd(_mm_set1_pd(t(a)), sum);
  }
  double* o = job.points + 3 * static_cast<std::ptrdiff_t>(count);  // x0 y0 z0 x1 y1 z1
  _mm_storeu_pd(o, _mm_unpacklo_pd(q[0], q[1]));
  _mm_storeu_pd(o + 2, _mm_shuffle_pd(q[2], q[0], 2));
  _mm_storeh_pd(o + 4, q[1]);
  _mm_storeh_pd(o + 5, q[2]);
  job.line[count] = static_cast<std::uint16_t>(l0);
  job.line[count + 1] = static_cast<std::uint16_t>(l1);
  return true;
}

#if defined(__x86_64__) && defined(__GNUC__)
#define LSCAN_TRIANGULATE_AVX2 1
// Points j .. j + 3 in the usual case, as pairSse2 with four lanes; false when a lane is not.
__attribute__((target("avx2"))) bool quadAvx2(const ColumnJob& job, int j, int count) {
  const RayPlane& plane = *job.plane;
  int l[4], v0[4];
  __m128d a[4], b[4];
  for (int k = 0; k < 4; ++k) {
    l[k] = job.line[j + k];
    v0[k] = std::min(static_cast<int>(job.v[j + k]), job.last_cell_row);
    const int v1 = std::min(v0[k] + 1, job.last_row);
    a[k] = _mm_loadu_pd(job.table + v0[k] * job.row + 2 * l[k]);
    b[k] = _mm_loadu_pd(job.table + v1 * job.row + 2 * l[k]);
  }
  // [x0 y0 x2 y2] and [x1 y1 x3 y3] -> x = [x0 x1 x2 x3], y = [y0 y1 y2 y3].
  const __m256d a02 = _mm256_insertf128_pd(_mm256_castpd128_pd256(a[0]), a[2], 1);
  const __m256d a13 = _mm256_insertf128_pd(_mm256_castpd128_pd256(a[1]), a[3], 1);
  const __m256d b02 = _mm256_insertf128_pd(_mm256_castpd128_pd256(b[0]), b[2], 1);
  const __m256d b13 = _mm256_insertf128_pd(_mm256_castpd128_pd256(b[1]), b[3], 1);
  const __m256d one = _mm256_set1_pd(1.0);
  const __m256d tv = _mm256_sub_pd(_mm256_loadu_pd(job.v + j),
                                   _mm256_cvtepi32_pd(_mm_set_epi32(v0[3], v0[2], v0[1], v0[0])));
  const __m256d w = _mm256_sub_pd(one, tv);
  const __m256d x = _mm256_add_pd(_mm256_mul_pd(w, _mm256_unpacklo_pd(a02, a13)),
                                  _mm256_mul_pd(tv, _mm256_unpacklo_pd(b02, b13)));
  const __m256d y = _mm256_add_pd(_mm256_mul_pd(w, _mm256_unpackhi_pd(a02, a13)),
                                  _mm256_mul_pd(tv, _mm256_unpackhi_pd(b02, b13)));
  const __m256d n_dot_r =
      _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(plane.n.x()), x),
                                  _mm256_mul_pd(_mm256_set1_pd(plane.n.y()), y)),
                    _mm256_set1_pd(plane.n.z()));
  const __m256d norm2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)), one);
  const __m256d lhs = _mm256_mul_pd(n_dot_r, n_dot_r);
  const __m256d rhs = _mm256_mul_pd(_mm256_set1_pd(plane.sin_a * plane.sin_a), norm2);
  const __m256d s = _mm256_div_pd(_mm256_set1_pd(plane.d), n_dot_r);
  __m256d usual = _mm256_cmp_pd(
      lhs, _mm256_mul_pd(rhs, _mm256_set1_pd(1.0 + RayPlane::kMargin)), _CMP_GT_OQ);
  usual = _mm256_and_pd(usual, _mm256_cmp_pd(s, _mm256_set1_pd(plane.min_depth), _CMP_GT_OQ));
  usual = _mm256_and_pd(usual, _mm256_cmp_pd(s, _mm256_set1_pd(plane.max_depth), _CMP_LE_OQ));
  if (_mm256_movemask_pd(usual) != 15) return false;
  const __m256d p[3] = {_mm256_mul_pd(x, s), _mm256_mul_pd(y, s), s};
  const Eigen::Matrix3d& R = job.T_base_cam->linear();
  const Eigen::Vector3d& t = job.T_base_cam->translation();
  __m256d q[3];
  for (int r = 0; r < 3; ++r) {
    const __m256d sum =
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(R(r, 0)), p[0]),
                                    _mm256_mul_pd(_mm256_set1_pd(R(r, 1)), p[1])),
                      _mm256_mul_pd(_mm256_set1_pd(R(r, 2)), p[2]));
    q[r] = _mm256_add_pd(_mm256_set1_pd(t(r)), sum);
  }
  // x y z of four points: the low halves hold points 0, 1, the high halves points 2, 3.
  double* o = job.points + 3 * static_cast<std::ptrdiff_t>(count);
  for (int half = 0; half < 2; ++half) {
    const __m128d qx = half == 0 ? _mm256_castpd256_pd128(q[0]) : _mm256_extractf128_pd(q[0], 1);
    const __m128d qy = half == 0 ? _mm256_castpd256_pd128(q[1]) : _mm256_extractf128_pd(q[1], 1);
    const __m128d qz = half == 0 ? _mm256_castpd256_pd128(q[2]) : _mm256_extractf128_pd(q[2], 1);
    _mm_storeu_pd(o + 6 * half, _mm_unpacklo_pd(qx, qy));
    _mm_storeu_pd(o + 6 * half + 2, _mm_shuffle_pd(qz, qx, 2));
    _mm_storeh_pd(o + 6 * half + 4, qy);
    _mm_storeh_pd(o + 6 * half + 5, qz);
  }
  for (int k = 0; k < 4; ++k) job.line[count + k] = static_cast<std::uint16_t>(l[k]);
  return true;
}

#endif

// Per column, complete table: the valid in-table points are gathered (line, position), then
// triangulated and moved to the base four (AVX2) or two (SSE2) at a time. Every lane does what
// the scalar code does: (1 - t) a + t b per coordinate (RayTable::interpolateInColumn),
// n . r = (nx x + ny y) + nz, |r|^2 = (x x + y y) + 1, p = r (d / n . r), and Eigen's
// Isometry3d * Vector3d, row i: t_i + ((R_i0 px + R_i1 py) + R_i2 pz) (the test against
// transformPoints checks the bits). A group with a lane outside the usual case (near the grazing
// margin, grazing, a depth gate) goes through the scalar code, point by point.
ProfileTriangulationStats triangulateColumns(const StripeProfile& profile,
                                             const calib::RayTable& rays, const RayPlane& plane,
                                             const Eigen::Isometry3d& T_base_cam,
                                             ProfilePoints& out, SimdLevel simd) {
  ProfileTriangulationStats stats;
  const double v_max = rays.height() - 1;
  const int slots = profile.slots_per_line;
  const int lines = std::min(profile.line_count, rays.width());  // u <= u_max
  // 1. Gather.
  double* gathered_v = out.scratch_px.data();
  std::uint16_t* line = out.line.data();
  int m = 0;
  for (int l = 0, i = 0; l < profile.line_count; ++l, i += slots) {
    if (!profile.valid(i)) continue;
    ++stats.input;
    const double v = profile.position_px[static_cast<std::size_t>(i)];
    if (!(l < lines && v >= 0.0 && v <= v_max)) {
      ++stats.outside_table;
      continue;
    }
    gathered_v[m] = v;
    line[m] = static_cast<std::uint16_t>(l);
    ++m;
  }
  // 2. Triangulate, compacting in place (the output index never passes the input index).
  const ColumnJob job{gathered_v,
                      line,
                      rays.data().data(),
                      2 * static_cast<std::ptrdiff_t>(rays.width()),
                      std::max(rays.height() - 2, 0),
                      rays.height() - 1,
                      &plane,
                      &T_base_cam,
                      out.points_mm.data()->data()};
  int count = 0;
  int& kept = stats.by_status[static_cast<int>(TriangulationStatus::kOk)];
  const auto scalarPoint = [&](int j) {
    const int l = line[j];
    Eigen::Vector3d p;
    const TriangulationStatus status =
        plane.intersect(rays.interpolateInColumn(l, gathered_v[j]), p);
    ++stats.by_status[static_cast<int>(status)];
    if (status != TriangulationStatus::kOk) return;
    out.points_mm[count] = T_base_cam * p;
    line[count] = static_cast<std::uint16_t>(l);
    ++count;
  };
  int j = 0;
  if (!plane.all_grazing) {
#if defined(LSCAN_TRIANGULATE_AVX2)
    if (simd >= SimdLevel::kAvx2) {
      for (; j + 4 <= m; j += 4) {
        if (quadAvx2(job, j, count)) {
          count += 4;
          kept += 4;
        } else {
          for (int k = j; k < j + 4; ++k) scalarPoint(k);
        }
      }
    }
#endif
    for (; j + 2 <= m; j += 2) {
      if (pairSse2(job, j, count)) {
        count += 2;
        kept += 2;
      } else {
        scalarPoint(j);
        scalarPoint(j + 1);
      }
    }
  }
  for (; j < m; ++j) scalarPoint(j);
  // 3. The records of the kept points (through plain pointers: a store to a byte may alias a
  // vector's own pointer, which would then be reloaded at every point).
  const std::uint8_t* peak_intensity = profile.peak_intensity.data();
  const float* peak_width = profile.width_px.data();
  std::uint8_t* out_intensity = out.intensity.data();
  float* out_width = out.width_px.data();
  for (int k = 0; k < count; ++k) {
    const std::size_t i = static_cast<std::size_t>(line[k]) * static_cast<std::size_t>(slots);
    out_intensity[k] = peak_intensity[i];
    out_width[k] = peak_width[i];
  }
  out.count = count;
  return stats;
}
#endif

}  // namespace

ProfileTriangulationStats triangulateProfile(const StripeProfile& profile,
                                             const calib::RayTable& rays,
                                             const calib::LaserPlane& plane, ProfilePoints& out,
                                             const calib::TriangulationOptions& options) {
  assert(out.capacity() >= profile.line_count);
  assert(profile.line_count <= 65536);  // lines are stored as uint16
  return triangulateScalar(profile, rays, RayPlane(plane, options), out,
                           [](const Eigen::Vector3d& p_cam) { return p_cam; });
}

ProfileTriangulationStats triangulateProfileToBase(const StripeProfile& profile,
                                                   const calib::RayTable& rays,
                                                   const calib::LaserPlane& plane,
                                                   const Eigen::Isometry3d& T_base_cam,
                                                   ProfilePoints& out,
                                                   const calib::TriangulationOptions& options,
                                                   SimdLevel simd) {
  assert(out.capacity() >= profile.line_count);
  assert(profile.line_count <= 65536);
  assert(simdLevelSupported(simd));
  const RayPlane ray_plane(plane, options);
#if defined(__SSE2__)
  if (simd != SimdLevel::kScalar && profile.axis == ScanAxis::kPerColumn && rays.complete() &&
      rays.height() >= 2) {
    return triangulateColumns(profile, rays, ray_plane, T_base_cam, out, simd);
  }
#else
  static_cast<void>(simd);
#endif
  // The expression of transformPoints, so the bits are the same.
  return triangulateScalar(profile, rays, ray_plane, out,
                           [&](const Eigen::Vector3d& p_cam) -> Eigen::Vector3d {
                             return T_base_cam * p_cam;
                           });
}

void transformPoints(const Eigen::Isometry3d& T_base_cam, ProfilePoints& points) {
  for (int i = 0; i < points.count; ++i) points.points_mm[i] = T_base_cam * points.points_mm[i];
}

}  // namespace lscan::pipeline
