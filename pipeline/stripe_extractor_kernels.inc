// The body of detail::refineLines* (see stripe_extractor_kernels.hpp), included once per
// instruction set with LSCAN_REFINE_LINES defined to the function's name, LSCAN_REFINE_LANES to
// the lines per vector (8 for AVX2, 4 for SSE2: native widths) and LSCAN_REFINE_LOAD(dst, src) to
// a macro converting LSCAN_REFINE_LANES bytes at src to the floats of dst. Every lane computes the
// same operations, so the lane count does not change results. Only
// the compiler's vector operations, intrinsics and plain loops: nothing with external linkage is
// instantiated here, so no AVX2 code can be merged into the baseline's inline functions.

namespace {

typedef float RefineV __attribute__((vector_size(4 * LSCAN_REFINE_LANES)));
typedef int RefineVi __attribute__((vector_size(4 * LSCAN_REFINE_LANES)));

}  // namespace

// mask ? a : b per lane for float vectors, as bit operations (the baseline's SSE2 has no blend,
// and GCC lowers a vector ?: there lane by lane). A macro: functions taking 32-byte vectors would
// change the ABI between the two translation units.
#define LSCAN_SELECT(mask, a, b)                                                   \
  __builtin_bit_cast(RefineV, ((mask) & __builtin_bit_cast(RefineVi, (a))) |      \
                                  (~(mask) & __builtin_bit_cast(RefineVi, (b))))

namespace {

}  // namespace

void LSCAN_REFINE_LINES(const RefineParams& p, const std::uint8_t* max_value,
                        const std::uint16_t* peak, int lines, const RefineOutputs& out) {
  constexpr int L = LSCAN_REFINE_LANES;
  constexpr int kWalk = kRefineWidthWalk;
  const int hb = p.window_half;
  const int count = 2 * hb + 1;
  alignas(32) unsigned char raw[kRefineMaxWindow][L];
  static_assert(L <= kRefineMaxLanes);
  RefineV b[kRefineMaxWindow + 8];
  const RefineV zero = {};
  const RefineVi izero = {};

  for (int l0 = 0; l0 < lines; l0 += L) {
    int active = 0;
    int first_min = p.along_count, first_max = -1;
    int first[L];
    for (int c = 0; c < L; ++c) {
      const int line = l0 + c;
      first[c] = -1;
      if (line >= lines) continue;
      if (max_value[line] < p.min_peak_intensity) {
        out.status[line] = kLaneNoPeak;
        continue;
      }
      const int f = peak[line] - hb;
      if (f < 0 || f + count > p.along_count) {
        out.status[line] = kLaneScalar;
        continue;
      }
      first[c] = f;
      active |= 1 << c;
      first_min = f < first_min ? f : first_min;
      first_max = f > first_max ? f : first_max;
    }
    if (active == 0) continue;

    const int spread = first_max - first_min;
    if (p.line_step == 1 && l0 + L <= lines && spread < 8) {
      // L neighbouring columns whose windows start within 8 rows: read the rows they span (L
      // contiguous bytes each), then move every lane up by its own offset d = first - min in
      // three steps of 1, 2 and 4 rows, as b + m (b' - b) with m = 0 or 1 (exact on pixel values,
      // and free of selects). Lanes without a window take d = 0 (ignored below).
      const std::uint8_t* q = p.data + l0 + first_min * p.along_step;
      const int rows = count + spread;
      for (int r = 0; r < rows; ++r, q += p.along_step) {
        LSCAN_REFINE_LOAD(b[r], q);
      }
      RefineVi d;
      for (int c = 0; c < L; ++c) d[c] = first[c] >= 0 ? first[c] - first_min : 0;
      for (int step = 1, left_rows = rows; step < 8; step *= 2) {
        if ((spread & ~(step - 1)) == 0) break;  // no lane moves by this step or more
        const RefineV move = __builtin_convertvector((d & step) != 0, RefineV) * -1.0f;
        left_rows -= step;
        for (int j = 0; j < left_rows; ++j) b[j] += move * (b[j + step] - b[j]);
      }
    } else {
      for (int c = 0; c < L; ++c) {
        if (first[c] < 0) {
          for (int j = 0; j < count; ++j) raw[j][c] = 0;
          continue;
        }
        const std::uint8_t* q = p.data + (l0 + c) * p.line_step + first[c] * p.along_step;
        for (int j = 0; j < count; ++j, q += p.along_step) raw[j][c] = *q;
      }
      for (int j = 0; j < count; ++j) {
        LSCAN_REFINE_LOAD(b[j], raw[j]);
      }
    }

    const RefineV m = b[hb];
    // Plateau of equal maxima after the peak: 3 or more pixels go to the scalar code.
    RefineVi scalar = (b[hb + 1] == m) & (b[hb + 2] == m);

    // FWHM: pixels with 2 I > m on both sides, crossings interpolated linearly.
    RefineVi lon = izero - 1, ron = izero - 1, left = izero, right = izero;
    for (int j = 1; j <= kWalk; ++j) {
      lon &= b[hb - j] * 2.0f > m;
      ron &= b[hb + j] * 2.0f > m;
      left -= lon;
      right -= ron;
    }
    RefineV hi_l = zero, lo_l = zero, hi_r = zero, lo_r = zero;
    for (int j = 0; j < kWalk; ++j) {
      const RefineVi at_l = left == j, at_r = right == j;
      hi_l = LSCAN_SELECT(at_l, b[hb - j], hi_l);
      lo_l = LSCAN_SELECT(at_l, b[hb - j - 1], lo_l);
      hi_r = LSCAN_SELECT(at_r, b[hb + j], hi_r);
      lo_r = LSCAN_SELECT(at_r, b[hb + j + 1], lo_r);
    }
    const RefineV half = m * 0.5f;
    const RefineV left_f = __builtin_convertvector(left, RefineV);
    const RefineV right_f = __builtin_convertvector(right, RefineV);
    const RefineVi left_found = left < kWalk, right_found = right < kWalk;
    const RefineV one = zero + 1.0f;
    const RefineV x_left = LSCAN_SELECT(
        left_found, (-left_f - 1.0f) + (half - lo_l) / LSCAN_SELECT(left_found, hi_l - lo_l, one),
        -left_f - 0.5f);
    const RefineV x_right = LSCAN_SELECT(
        right_found, right_f + (hi_r - half) / LSCAN_SELECT(right_found, hi_r - lo_r, one),
        right_f + 0.5f);
    // No crossing within the walk: unbounded width (+inf), as the scalar code.
    const RefineV width = LSCAN_SELECT(left_found & right_found, x_right - x_left,
                                       zero + std::numeric_limits<float>::infinity());

    // Saturated pixels inside the FWHM run.
    RefineVi saturated = izero;
    const RefineV sat_level = zero + static_cast<float>(p.saturation_level);
    const RefineVi peak_saturated = m >= sat_level;
    bool any_saturated = false;
    for (int c = 0; c < L; ++c) any_saturated |= peak_saturated[c] != 0;
    if (any_saturated) {
      for (int j = -kWalk; j <= kWalk; ++j) {
        const RefineVi inside = (left >= -j) & (right >= j) & peak_saturated;
        saturated -= inside & (b[hb + j] >= sat_level);
      }
    }

    RefineV num = zero, den = one;
    RefineVi failed = izero;
    if (!p.steger) {
      const RefineV threshold = zero + static_cast<float>(p.centroid_threshold);
      RefineV sum_w = zero, sum_wj = zero;  // exact: integers below 2^24
      for (int j = -p.centroid_half; j <= p.centroid_half; ++j) {
        RefineV w = b[hb + j] - threshold;
        w = LSCAN_SELECT(w > zero, w, zero);
        sum_w += w;
        sum_wj += w * static_cast<float>(j);
      }
      failed = sum_w == zero;
      num = sum_wj;
      den = LSCAN_SELECT(failed, one, sum_w);
    } else {
      // r'(c + x) = sum_k (I(c+x+k) - I(c+x-k)) G'(-k), r'' = I(c+x) G''(0) + sum_k (I(c+x+k) +
      // I(c+x-k)) G''(k), k = 1 .. R, for x = -1, 0, 1.
      RefineV d1[3], d2[3];
      for (int x = -1; x <= 1; ++x) {
        const int a = hb + x;
        RefineV s1 = zero, s2 = b[a] * p.g2[0];
        for (int k = 1; k <= p.radius; ++k) {
          s1 += (b[a + k] - b[a - k]) * p.g1[k];
          s2 += (b[a + k] + b[a - k]) * p.g2[k];
        }
        d1[x + 1] = s1;
        d2[x + 1] = s2;
      }
      const RefineVi upper = (d1[1] >= zero) & (d1[2] < zero);             // zero in [c, c + 1]
      const RefineVi lower = ~upper & (d1[0] >= zero) & (d1[1] < zero);    // zero in [c - 1, c]
      scalar |= ~(upper | lower);
      const RefineV y0 = LSCAN_SELECT(upper, d1[1], d1[0]);
      const RefineV y1 = LSCAN_SELECT(upper, d1[2], d1[1]);
      const RefineV m0 = LSCAN_SELECT(upper, d2[1], d2[0]);
      const RefineV m1 = LSCAN_SELECT(upper, d2[2], d2[1]);
      // Root of the Hermite cubic: one Newton step from the secant root (as hermiteRoot()).
      const RefineV dy = y0 - y1;
      RefineV t = y0 / LSCAN_SELECT(dy > zero, dy, one);
      const RefineV t2 = t * t, t3 = t2 * t;
      const RefineV h = (2.0f * t3 - 3.0f * t2 + 1.0f) * y0 + (t3 - 2.0f * t2 + t) * m0 +
                        (-2.0f * t3 + 3.0f * t2) * y1 + (t3 - t2) * m1;
      const RefineV dh = (6.0f * t2 - 6.0f * t) * y0 + (3.0f * t2 - 4.0f * t + 1.0f) * m0 +
                         (-6.0f * t2 + 6.0f * t) * y1 + (3.0f * t2 - 2.0f * t) * m1;
      const RefineVi newton = dh != zero;
      t = LSCAN_SELECT(newton, t - h / LSCAN_SELECT(newton, dh, one), t);
      t = LSCAN_SELECT(t < zero, zero, t);
      t = LSCAN_SELECT(t > one, one, t);
      failed = ~((1.0f - t) * m0 + t * m1 < zero);  // not a ridge
      num = LSCAN_SELECT(upper, zero, zero - 1.0f) + t;
    }

    for (int c = 0; c < L; ++c) {
      if ((active & (1 << c)) == 0) continue;
      const int line = l0 + c;
      out.status[line] = scalar[c] ? kLaneScalar : failed[c] ? kLaneFailed : kLaneOk;
      out.num[line] = num[c];
      out.den[line] = den[c];
      out.width[line] = width[c];
      out.saturated[line] = static_cast<std::uint16_t>(saturated[c]);
    }
  }
}

#undef LSCAN_SELECT
