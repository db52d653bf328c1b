// AVX2 kernels of the coarse peak search. This file alone is compiled with -mavx2; its functions
// run only after detectSimdLevel() saw AVX2 (see coarse_peak.cpp). sumBytesAvx512 at the end carries
// its instruction set as a function attribute and runs only after it saw AVX-512BW.
#include <immintrin.h>

#include "pipeline/coarse_peak_kernels.hpp"

namespace lscan::pipeline::detail {

namespace {

inline __m256i load32(const std::uint8_t* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}
inline void store32(std::uint8_t* p, __m256i x) {
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), x);
}

// Software prefetch distance of the streaming read: 4 KiB ahead (measured: the cold frame's block
// maxima about a fifth faster; the plain sumBytes read, the bound, gains nothing from it).
// Prefetches never fault, so running past the image's end is harmless.
constexpr int kPrefetchBytes = 4096;

// out[u] = max(out[u], row[u]) for u in [0, width), width >= 32 (or a copy when kFirst). The tail
// overlaps the last full chunk: max is idempotent, so computing it twice is fine.
template <bool kFirst>
inline void maxRowInto(const std::uint8_t* row, int width, std::uint8_t* out) {
  int u = 0;
  for (; u + 128 <= width; u += 128) {
    _mm_prefetch(reinterpret_cast<const char*>(row + u + kPrefetchBytes), _MM_HINT_T0);
    _mm_prefetch(reinterpret_cast<const char*>(row + u + kPrefetchBytes + 64), _MM_HINT_T0);
    if (kFirst) {
      store32(out + u, load32(row + u));
      store32(out + u + 32, load32(row + u + 32));
      store32(out + u + 64, load32(row + u + 64));
      store32(out + u + 96, load32(row + u + 96));
    } else {
      store32(out + u, _mm256_max_epu8(load32(out + u), load32(row + u)));
      store32(out + u + 32, _mm256_max_epu8(load32(out + u + 32), load32(row + u + 32)));
      store32(out + u + 64, _mm256_max_epu8(load32(out + u + 64), load32(row + u + 64)));
      store32(out + u + 96, _mm256_max_epu8(load32(out + u + 96), load32(row + u + 96)));
    }
  }
  for (; u + 32 <= width; u += 32) {
    store32(out + u, kFirst ? load32(row + u) : _mm256_max_epu8(load32(out + u), load32(row + u)));
  }
  if (u < width) {
    const int t = width - 32;
    store32(out + t, kFirst ? load32(row + t) : _mm256_max_epu8(load32(out + t), load32(row + t)));
  }
}

}  // namespace

// Streaming order: the rows of a block are read whole, one after the other, into the block's row
// of block_max (1280 bytes for a 1280-pixel frame: L1-resident), so that the frame is read as one
// sequential stream of 256-bit loads (on Zen 4 a cold frame reads faster this way than with 512-bit
// loads or with 8-row column strips); each finished block row then updates the running maxima
// and first blocks while it is still in L1 (no second pass over the block maxima).
void blockMaxReduceAvx2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                        int block_len, std::uint8_t* block_max, std::ptrdiff_t block_row_stride,
                        std::uint8_t* max_value, std::uint8_t* block_index) {
  if (width < 32) {
    blockMaxSse2(data, stride, width, height, block_len, block_max);
    reduceBlocksSse2(block_max, width, (height + block_len - 1) / block_len, max_value,
                     block_index);
    return;
  }
  for (int r0 = 0, b = 0; r0 < height; r0 += block_len, ++b) {
    const int r1 = r0 + block_len < height ? r0 + block_len : height;
    std::uint8_t* out = block_max + b * block_row_stride;
    maxRowInto<true>(data + r0 * stride, width, out);
    for (int r = r0 + 1; r < r1; ++r) maxRowInto<false>(data + r * stride, width, out);
    const __m256i bv = _mm256_set1_epi8(static_cast<char>(b));
    if (b == 0) {
      for (int u = 0; u < width; u += 32) {
        const int c = u + 32 <= width ? u : width - 32;
        store32(max_value + c, load32(out + c));
        store32(block_index + c, _mm256_setzero_si256());
      }
      continue;
    }
    for (int u = 0; u < width; u += 32) {
      const int c = u + 32 <= width ? u : width - 32;
      const __m256i m = load32(max_value + c);
      const __m256i mx = _mm256_max_epu8(m, load32(out + c));
      const __m256i not_greater = _mm256_cmpeq_epi8(mx, m);
      store32(block_index + c, _mm256_blendv_epi8(bv, load32(block_index + c), not_greater));
      store32(max_value + c, mx);
    }
  }
}

namespace {

inline void reduce32(const std::uint8_t* block_max, int count, int block_count, int i,
                     std::uint8_t* max_value, std::uint8_t* block_index) {
  __m256i m = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(block_max + i));
  __m256i idx = _mm256_setzero_si256();
  for (int b = 1; b < block_count; ++b) {
    const __m256i x = _mm256_loadu_si256(
        reinterpret_cast<const __m256i*>(block_max + static_cast<std::ptrdiff_t>(b) * count + i));
    const __m256i mx = _mm256_max_epu8(m, x);
    const __m256i not_greater = _mm256_cmpeq_epi8(mx, m);  // x <= m: keep the earlier block
    idx = _mm256_blendv_epi8(_mm256_set1_epi8(static_cast<char>(b)), idx, not_greater);
    m = mx;
  }
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(max_value + i), m);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(block_index + i), idx);
}

}  // namespace

void reduceBlocksAvx2(const std::uint8_t* block_max, int count, int block_count,
                      std::uint8_t* max_value, std::uint8_t* block_index) {
  if (count < 32) {
    reduceBlocksSse2(block_max, count, block_count, max_value, block_index);
    return;
  }
  int i = 0;
  for (; i + 32 <= count; i += 32)
    reduce32(block_max, count, block_count, i, max_value, block_index);
  if (i < count) reduce32(block_max, count, block_count, count - 32, max_value, block_index);
}

namespace {

inline int horizontalMin(__m256i x) {
  __m128i m = _mm_min_epu8(_mm256_castsi256_si128(x), _mm256_extracti128_si256(x, 1));
  m = _mm_min_epu8(m, _mm_srli_si128(m, 8));
  m = _mm_min_epu8(m, _mm_srli_si128(m, 4));
  m = _mm_min_epu8(m, _mm_srli_si128(m, 2));
  m = _mm_min_epu8(m, _mm_srli_si128(m, 1));
  return _mm_cvtsi128_si32(m) & 0xff;
}
// max(x) = 255 - min(255 - x), and 255 - x is x with every bit flipped.
inline int horizontalMax(__m256i x) {
  return 255 - horizontalMin(_mm256_xor_si256(x, _mm256_set1_epi8(-1)));
}

// The 32 columns from u: their blocks span at most kFirstRowSpan + 1 blocks, read row by row
// from the last to the first, each lane keeping the latest (so the first) row of its own block
// that holds its maximum.
constexpr int kFirstRowSpan = 1;

inline void firstRows32(const std::uint8_t* data, std::ptrdiff_t stride, int height, int block_len,
                        int b_min, int b_max, int u, const std::uint8_t* block_index,
                        const std::uint8_t* max_value, std::uint16_t* peak) {
  const __m256i bi = load32(block_index + u);
  const __m256i m = load32(max_value + u);
  __m256i off = _mm256_setzero_si256();  // every lane finds its maximum in its block
  const int a_end = (b_max + 1) * block_len < height ? (b_max + 1) * block_len : height;
  for (int b = b_max; b >= b_min; --b) {
    const __m256i mine = _mm256_cmpeq_epi8(bi, _mm256_set1_epi8(static_cast<char>(b)));
    const int a0 = b * block_len;
    const int a1 = a0 + block_len < a_end ? a0 + block_len : a_end;
    for (int a = a1 - 1; a >= a0; --a) {
      const __m256i hit = _mm256_and_si256(mine, _mm256_cmpeq_epi8(load32(data + a * stride + u), m));
      off = _mm256_blendv_epi8(off, _mm256_set1_epi8(static_cast<char>(a - a0)), hit);
    }
  }
  // peak = block * block_len + offset, in 16-bit lanes.
  const __m256i len = _mm256_set1_epi16(static_cast<short>(block_len));
  const __m256i lo = _mm256_add_epi16(
      _mm256_mullo_epi16(_mm256_cvtepu8_epi16(_mm256_castsi256_si128(bi)), len),
      _mm256_cvtepu8_epi16(_mm256_castsi256_si128(off)));
  const __m256i hi = _mm256_add_epi16(
      _mm256_mullo_epi16(_mm256_cvtepu8_epi16(_mm256_extracti128_si256(bi, 1)), len),
      _mm256_cvtepu8_epi16(_mm256_extracti128_si256(off, 1)));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(peak + u), lo);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(peak + u + 16), hi);
}

}  // namespace

void firstRowsAvx2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                   int block_len, const std::uint8_t* block_index, const std::uint8_t* max_value,
                   std::uint16_t* peak) {
  if (width < 32 || block_len > 255) {
    firstInBlocksScalar(data, 1, stride, width, height, block_len, block_index, max_value, peak);
    return;
  }
  for (int u = 0; u < width; u += 32) {
    const int c = u + 32 <= width ? u : width - 32;  // the tail overlaps: same results again
    const __m256i bi = load32(block_index + c);
    const int b_min = horizontalMin(bi), b_max = horizontalMax(bi);
    if (b_max - b_min <= kFirstRowSpan) {
      firstRows32(data, stride, height, block_len, b_min, b_max, c, block_index, max_value, peak);
    } else {
      firstInBlocksScalar(data + c, 1, stride, 32, height, block_len, block_index + c,
                          max_value + c, peak + c);
    }
  }
}

std::uint64_t sumBytesAvx2(const std::uint8_t* data, std::size_t n) {
  __m256i acc0 = _mm256_setzero_si256(), acc1 = _mm256_setzero_si256();
  const __m256i zero = _mm256_setzero_si256();
  std::size_t i = 0;
  for (; i + 64 <= n; i += 64) {
    acc0 = _mm256_add_epi64(
        acc0,
        _mm256_sad_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(data + i)), zero));
    acc1 = _mm256_add_epi64(
        acc1,
        _mm256_sad_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(data + i + 32)), zero));
  }
  const __m256i acc = _mm256_add_epi64(acc0, acc1);
  const __m128i half =
      _mm_add_epi64(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
  return static_cast<std::uint64_t>(_mm_cvtsi128_si64(half)) +
         static_cast<std::uint64_t>(_mm_extract_epi64(half, 1)) + sumBytesScalar(data + i, n - i);
}

// ---- AVX-512BW (function attributes; called only when the CPU has it) ----

#define LSCAN_AVX512 __attribute__((target("avx512f,avx512bw")))

LSCAN_AVX512 std::uint64_t sumBytesAvx512(const std::uint8_t* data, std::size_t n) {
  __m512i acc0 = _mm512_setzero_si512(), acc1 = _mm512_setzero_si512();
  const __m512i zero = _mm512_setzero_si512();
  std::size_t i = 0;
  for (; i + 128 <= n; i += 128) {
    acc0 = _mm512_add_epi64(acc0, _mm512_sad_epu8(_mm512_loadu_si512(data + i), zero));
    acc1 = _mm512_add_epi64(acc1, _mm512_sad_epu8(_mm512_loadu_si512(data + i + 64), zero));
  }
  // The horizontal sum through memory: GCC 12's _mm512_reduce_add_epi64 trips -Wuninitialized
  // inside its own header (_mm256_undefined_si256).
  alignas(64) std::uint64_t lanes[8];
  _mm512_store_si512(lanes, _mm512_add_epi64(acc0, acc1));
  std::uint64_t sum = 0;
  for (const std::uint64_t lane : lanes) sum += lane;
  return sum + sumBytesAvx2(data + i, n - i);
}

#undef LSCAN_AVX512

}  // namespace lscan::pipeline::detail
