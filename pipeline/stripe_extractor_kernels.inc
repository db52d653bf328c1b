// The body of detail::refineLines* (see stripe_extractor_kernels.hpp), included once per
// instruction set with these macros defined:
//   LSCAN_REFINE_LINES         the function's name;
//   LSCAN_REFINE_LANES         lines per vector (16 for AVX-512, 8 for AVX2, 4 for SSE2: native
//                              widths);
//   LSCAN_REFINE_LOAD(dst, s)  LSCAN_REFINE_LANES bytes at s to the floats of dst;
//   LSCAN_SELECT(mask, a, b)   mask ? a : b per lane (mask lanes 0 or -1) for float vectors;
//   LSCAN_REFINE_MASK(mask)    the lanes of an int mask vector as the bits of an int.
// It undefines the five at its end.
// Every lane computes the same operations, so the lane count does not change results. Only the
// compiler's vector operations, intrinsics and plain loops: nothing with external linkage is
// instantiated here, so no AVX2 code can be merged into the baseline's inline functions.

namespace {

typedef float RefineV __attribute__((vector_size(4 * LSCAN_REFINE_LANES)));
typedef int RefineVi __attribute__((vector_size(4 * LSCAN_REFINE_LANES)));
typedef double RefineVd __attribute__((vector_size(8 * LSCAN_REFINE_LANES)));
typedef std::uint16_t RefineVu16 __attribute__((vector_size(2 * LSCAN_REFINE_LANES)));
typedef std::uint8_t RefineVu8 __attribute__((vector_size(LSCAN_REFINE_LANES)));

}  // namespace

// Horizontal minimum and maximum of an int vector, by halving.
#if LSCAN_REFINE_LANES == 16
#define LSCAN_REFINE_OCTETS(v) \
  __builtin_shufflevector((v), (v), 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7)
#define LSCAN_REFINE_HALVES(v) \
  __builtin_shufflevector((v), (v), 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11)
#define LSCAN_REFINE_PAIRS(v) \
  __builtin_shufflevector((v), (v), 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13)
#define LSCAN_REFINE_NEIGHBOURS(v) \
  __builtin_shufflevector((v), (v), 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14)
#elif LSCAN_REFINE_LANES == 8
#define LSCAN_REFINE_OCTETS(v) (v)
#define LSCAN_REFINE_HALVES(v) __builtin_shufflevector((v), (v), 4, 5, 6, 7, 0, 1, 2, 3)
#define LSCAN_REFINE_HALVES(v) __builtin_shufflevector((v), (v), 4, 5, 6, 7, 0, 1, 2, 3)
#define LSCAN_REFINE_PAIRS(v) __builtin_shufflevector((v), (v), 2, 3, 0, 1, 6, 7, 4, 5)
#define LSCAN_REFINE_NEIGHBOURS(v) __builtin_shufflevector((v), (v), 1, 0, 3, 2, 5, 4, 7, 6)
#elif LSCAN_REFINE_LANES == 4
#define LSCAN_REFINE_OCTETS(v) (v)
#define LSCAN_REFINE_HALVES(v) (v)
#define LSCAN_REFINE_PAIRS(v) __builtin_shufflevector((v), (v), 2, 3, 0, 1)
#define LSCAN_REFINE_NEIGHBOURS(v) __builtin_shufflevector((v), (v), 1, 0, 3, 2)
#endif
#define LSCAN_REFINE_REDUCE(v, op)                     \
  [](RefineVi x_) {                                    \
    RefineVi y_ = LSCAN_REFINE_OCTETS(x_);             \
    RefineVi keep_ = x_ op y_;                         \
    x_ = (keep_ & x_) | (~keep_ & y_);                 \
    y_ = LSCAN_REFINE_HALVES(x_);                      \
    keep_ = x_ op y_;                                  \
    x_ = (keep_ & x_) | (~keep_ & y_);                 \
    y_ = LSCAN_REFINE_PAIRS(x_);                       \
    keep_ = x_ op y_;                                  \
    x_ = (keep_ & x_) | (~keep_ & y_);                 \
    y_ = LSCAN_REFINE_NEIGHBOURS(x_);                  \
    keep_ = x_ op y_;                                  \
    return static_cast<int>(keep_[0] ? x_[0] : y_[0]); \
  }(v)
#define LSCAN_REFINE_HMIN(v) LSCAN_REFINE_REDUCE(v, <)
#define LSCAN_REFINE_HMAX(v) LSCAN_REFINE_REDUCE(v, >)

int LSCAN_REFINE_LINES(const RefineParams& p, const std::uint8_t* max_value,
                       const std::uint16_t* peak, int lines, const RefineOutputs& out) {
  constexpr int L = LSCAN_REFINE_LANES;
  constexpr int kWalk = kRefineWidthWalk;
  static_assert(L <= kRefineMaxLanes);
  const int hb = p.window_half;
  const int a = p.reach;  // b[a] is the peak
  const int count = 2 * a + 1;
  alignas(32) unsigned char raw[kRefineMaxWindow][L];
  RefineV b[kRefineMaxWindow + kRefineMaxSpread];
  const RefineV zero = {};
  const RefineVi izero = {};
  const RefineV one = zero + 1.0f;
  const RefineV sat_level = zero + static_cast<float>(p.saturation_level);
  int scalar_count = 0;

  for (int l0 = 0; l0 < lines; l0 += L) {
    // Lanes with a window (active), their first pixels (-1 for the others) and the range of
    // those. Lines whose scalar window leaves the image go to the scalar list.
    int active = 0;
    RefineVi first;
    const bool full = l0 + L <= lines;
    if (full) {
      RefineVu8 max8;
      RefineVu16 peak16;
      __builtin_memcpy(&max8, max_value + l0, sizeof(max8));
      __builtin_memcpy(&peak16, peak + l0, sizeof(peak16));
      const RefineVi pk = __builtin_convertvector(peak16, RefineVi);
      const RefineVi has_peak = __builtin_convertvector(max8, RefineVi) >= p.min_peak_intensity;
      const RefineVi go = has_peak & (pk >= hb) & (pk + hb < p.along_count);
      const RefineVu8 candidates = (max8 >= static_cast<std::uint8_t>(p.min_peak_intensity)) & 1;
      __builtin_memcpy(out.candidate_count + l0, &candidates, sizeof(candidates));  // 0: as reset
      const int border = LSCAN_REFINE_MASK(has_peak & ~go);
      if (border != 0) {
        for (int c = 0; c < L; ++c) {
          if (border & (1 << c))
            out.scalar_lines[scalar_count++] = static_cast<std::uint16_t>(l0 + c);
        }
      }
      active = LSCAN_REFINE_MASK(go);
      first = ((pk - a) & go) | ~go;
    } else {
      for (int c = 0; c < L; ++c) {
        const int line = l0 + c;
        first[c] = -1;
        if (line >= lines || max_value[line] < p.min_peak_intensity) continue;
        out.candidate_count[line] = 1;
        const int pk = peak[line];
        if (pk < hb || pk + hb >= p.along_count) {  // the scalar path's window leaves the image
          out.scalar_lines[scalar_count++] = static_cast<std::uint16_t>(line);
          continue;
        }
        first[c] = pk - a;
        active |= 1 << c;
      }
    }
    if (active == 0) continue;
    const RefineVi on = first >= 0;
    const int first_min = LSCAN_REFINE_HMIN((first & on) | (~on & p.along_count));
    const int first_max = LSCAN_REFINE_HMAX(first);

    const int spread = first_max - first_min;
    if (p.line_step == 1 && full && spread < kRefineMaxSpread) {
      // L neighbouring columns whose windows start within kRefineMaxSpread rows: read the rows
      // they span (L contiguous bytes each) and move every lane up by its own offset
      // d = first - min in steps of 1, 2, 4 and 8 rows, each a select of whole pixel values
      // (lanes without a window take d = 0 and are ignored below). The steps of 1 and 2 happen
      // as the rows are read, up to three rows past the span (inside the image: the scalar
      // window reaches H >= A + 4 past every peak). After the step s, b[j] = row j + (d mod 2s)
      // for the j < count + (d - d mod 2s) that the later steps use; those read only
      // b[j] for j < n2 = count + (spread & ~3), which the first pass writes.
      const std::ptrdiff_t step_bytes = p.along_step;
      const std::uint8_t* q = p.data + l0 + first_min * step_bytes;
      const RefineVi d = (first - first_min) & on;
      const int n2 = count + (spread & ~3);
      if (spread == 0) {
        for (int r = 0; r < count; ++r, q += step_bytes) {
          LSCAN_REFINE_LOAD(b[r], q);
        }
      } else {
        const RefineVi move1 = (d & 1) != 0, move2 = (d & 2) != 0;
        RefineV r0, r1, r2;
        LSCAN_REFINE_LOAD(r0, q);
        LSCAN_REFINE_LOAD(r1, q + step_bytes);
        LSCAN_REFINE_LOAD(r2, q + 2 * step_bytes);
        q += 3 * step_bytes;
        RefineV t0 = LSCAN_SELECT(move1, r1, r0), t1 = LSCAN_SELECT(move1, r2, r1);
        for (int j = 0; j < n2; ++j, q += step_bytes) {
          RefineV r3;
          LSCAN_REFINE_LOAD(r3, q);
          const RefineV t2 = LSCAN_SELECT(move1, r3, r2);
          b[j] = LSCAN_SELECT(move2, t2, t0);
          t0 = t1;
          t1 = t2;
          r2 = r3;
        }
      }
      for (int step = 4; step <= spread; step *= 2) {
        const RefineVi move = (d & step) != 0;
        const int needed = count + (spread & ~(2 * step - 1));
        const int end = needed < n2 - step ? needed : n2 - step;
        for (int j = 0; j < end; ++j) b[j] = LSCAN_SELECT(move, b[j + step], b[j]);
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

    const RefineV m = b[a];
    // Plateau of equal maxima after the peak: 3 or more pixels go to the scalar code.
    RefineVi scalar = (b[a + 1] == m) & (b[a + 2] == m);

    // FWHM: pixels with 2 I > m on both sides, crossings interpolated linearly. While a lane's
    // run goes on, (hi, lo) follow the last pixel inside it and the next one outside. Saturated
    // pixels inside the run: m is the line's maximum, so only lanes with m >= saturation_level
    // count any.
    const RefineVi peak_saturated = m >= sat_level;
    const bool any_saturated = LSCAN_REFINE_MASK(peak_saturated) != 0;
    RefineVi saturated = peak_saturated & 1;  // the peak itself
    RefineVi lon = izero - 1, ron = izero - 1, left = izero, right = izero;
    RefineV hi_l = m, lo_l = b[a - 1], hi_r = m, lo_r = b[a + 1];
    for (int j = 1; j <= kWalk; ++j) {
      lon &= b[a - j] * 2.0f > m;
      ron &= b[a + j] * 2.0f > m;
      if (LSCAN_REFINE_MASK(lon | ron) == 0) break;  // every run has ended: nothing changes further
      left -= lon;
      right -= ron;
      hi_l = LSCAN_SELECT(lon, b[a - j], hi_l);
      lo_l = LSCAN_SELECT(lon, b[a - j - 1], lo_l);
      hi_r = LSCAN_SELECT(ron, b[a + j], hi_r);
      lo_r = LSCAN_SELECT(ron, b[a + j + 1], lo_r);
      if (any_saturated) {
        saturated -= lon & (b[a - j] >= sat_level);
        saturated -= ron & (b[a + j] >= sat_level);
      }
    }
    const RefineV half = m * 0.5f;
    const RefineV left_f = __builtin_convertvector(left, RefineV);
    const RefineV right_f = __builtin_convertvector(right, RefineV);
    const RefineVi left_found = left < kWalk, right_found = right < kWalk;
    const RefineV x_left = LSCAN_SELECT(
        left_found, (-left_f - 1.0f) + (half - lo_l) / LSCAN_SELECT(left_found, hi_l - lo_l, one),
        -left_f - 0.5f);
    const RefineV x_right = LSCAN_SELECT(
        right_found, right_f + (hi_r - half) / LSCAN_SELECT(right_found, hi_r - lo_r, one),
        right_f + 0.5f);
    // No crossing within the walk: unbounded width (+inf), as the scalar code.
    const RefineV width = LSCAN_SELECT(left_found & right_found, x_right - x_left,
                                       zero + std::numeric_limits<float>::infinity());

    RefineV num = zero, den = one;
    RefineVi failed = izero;
    if (!p.steger) {
      const RefineV threshold = zero + static_cast<float>(p.centroid_threshold);
      RefineV sum_w = zero, sum_wj = zero;  // exact: integers below 2^24
      for (int j = -p.centroid_half; j <= p.centroid_half; ++j) {
        RefineV w = b[a + j] - threshold;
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
      // The three positions share each tap's coefficients; every sum still adds its terms in
      // the order k = 1 .. R.
      RefineV d1[3] = {zero, zero, zero};
      RefineV d2[3] = {b[a - 1] * p.g2[0], b[a] * p.g2[0], b[a + 1] * p.g2[0]};
      for (int k = 1; k <= p.radius; ++k) {
        const float g1 = p.g1[k], g2 = p.g2[k];
        const RefineV lo_m = b[a - 1 - k], lo_0 = b[a - k], lo_p = b[a + 1 - k];
        const RefineV hi_m = b[a - 1 + k], hi_0 = b[a + k], hi_p = b[a + 1 + k];
        d1[0] += (hi_m - lo_m) * g1;
        d2[0] += (hi_m + lo_m) * g2;
        d1[1] += (hi_0 - lo_0) * g1;
        d2[1] += (hi_0 + lo_0) * g2;
        d1[2] += (hi_p - lo_p) * g1;
        d2[2] += (hi_p + lo_p) * g2;
      }
      const RefineVi upper = (d1[1] >= zero) & (d1[2] < zero);           // zero in [c, c + 1]
      const RefineVi lower = ~upper & (d1[0] >= zero) & (d1[1] < zero);  // zero in [c - 1, c]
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

    // The profile: position = peak + num / den in double, as the scalar code's results.
    if (active == (1 << L) - 1 && LSCAN_REFINE_MASK(scalar | failed) == 0) {
      // Every lane a point (the usual case): whole-vector stores.
      RefineVu16 peak_u16;
      __builtin_memcpy(&peak_u16, peak + l0, sizeof(peak_u16));
      // Steger's den is 1, and x / 1 is x: no division.
      const RefineVd fraction = p.steger ? __builtin_convertvector(num, RefineVd)
                                         : __builtin_convertvector(num, RefineVd) /
                                               __builtin_convertvector(den, RefineVd);
      const RefineVd position = __builtin_convertvector(peak_u16, RefineVd) + fraction;
      const RefineVu16 saturated_u16 = __builtin_convertvector(saturated, RefineVu16);
      __builtin_memcpy(out.position + l0, &position, sizeof(position));
      __builtin_memcpy(out.width + l0, &width, sizeof(width));
      __builtin_memcpy(out.intensity + l0, max_value + l0, L);
      __builtin_memcpy(out.saturated + l0, &saturated_u16, sizeof(saturated_u16));
      __builtin_memset(out.status + l0, kProfileValid, L);
      continue;
    }
    for (int c = 0; c < L; ++c) {
      if ((active & (1 << c)) == 0) continue;
      const int line = l0 + c;
      if (scalar[c]) {
        out.scalar_lines[scalar_count++] = static_cast<std::uint16_t>(line);
      } else if (failed[c]) {
        out.status[line] = kProfileRefineFailed;
      } else {
        out.position[line] = peak[line] + static_cast<double>(num[c]) / den[c];
        out.width[line] = width[c];
        out.intensity[line] = max_value[line];
        out.saturated[line] = static_cast<std::uint16_t>(saturated[c]);
        out.status[line] = kProfileValid;
      }
    }
  }
  return scalar_count;
}

#undef LSCAN_REFINE_OCTETS
#undef LSCAN_REFINE_HALVES
#undef LSCAN_REFINE_PAIRS
#undef LSCAN_REFINE_NEIGHBOURS
#undef LSCAN_REFINE_REDUCE
#undef LSCAN_REFINE_HMIN
#undef LSCAN_REFINE_HMAX
// The includer's macros, so that the next instance starts clean.
#undef LSCAN_REFINE_LINES
#undef LSCAN_REFINE_LANES
#undef LSCAN_REFINE_LOAD
#undef LSCAN_SELECT
#undef LSCAN_REFINE_MASK
