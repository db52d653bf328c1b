// AVX2 kernels of the coarse peak search. This file alone is compiled with -mavx2; its functions
// run only after detectSimdLevel() saw AVX2 (see coarse_peak.cpp). The AVX-512BW kernels at the end
// carry their instruction set as a function attribute and run only after it saw AVX-512BW.
#include <immintrin.h>

#include "pipeline/coarse_peak_kernels.hpp"

namespace lscan::pipeline::detail {

namespace {

// Column maxima of rows [r0, r1) for the 32 columns starting at u.
inline void blockMax32(const std::uint8_t* data, std::ptrdiff_t stride, int r0, int r1, int u,
                       std::uint8_t* out) {
  const std::uint8_t* p = data + r0 * stride + u;
  __m256i acc = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  for (int r = r0 + 1; r < r1; ++r) {
    p += stride;
    acc = _mm256_max_epu8(acc, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
  }
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + u), acc);
}

}  // namespace

void blockMaxAvx2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                  int block_len, std::uint8_t* block_max) {
  if (width < 32) {
    blockMaxSse2(data, stride, width, height, block_len, block_max);
    return;
  }
  for (int r0 = 0, b = 0; r0 < height; r0 += block_len, ++b) {
    const int r1 = r0 + block_len < height ? r0 + block_len : height;
    std::uint8_t* out = block_max + static_cast<std::ptrdiff_t>(b) * width;
    int u = 0;
    // Four independent accumulators (128 columns, two cache lines a row) per trip.
    for (; u + 128 <= width; u += 128) {
      const std::uint8_t* p = data + r0 * stride + u;
      __m256i a0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
      __m256i a1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32));
      __m256i a2 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 64));
      __m256i a3 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 96));
      for (int r = r0 + 1; r < r1; ++r) {
        p += stride;
        a0 = _mm256_max_epu8(a0, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
        a1 = _mm256_max_epu8(a1, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32)));
        a2 = _mm256_max_epu8(a2, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 64)));
        a3 = _mm256_max_epu8(a3, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 96)));
      }
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + u), a0);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + u + 32), a1);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + u + 64), a2);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + u + 96), a3);
    }
    for (; u + 32 <= width; u += 32) blockMax32(data, stride, r0, r1, u, out);
    // The tail overlaps the last full chunk: the maxima are recomputed, so writing twice is fine.
    if (u < width) blockMax32(data, stride, r0, r1, width - 32, out);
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

namespace {

// Column maxima of rows [r0, r1) for the 64 * N columns starting at u: N accumulators, so that each
// row is read as 64 * N contiguous bytes.
template <int N>
LSCAN_AVX512 inline void blockMaxChunk512(const std::uint8_t* data, std::ptrdiff_t stride, int r0,
                                          int r1, int u, std::uint8_t* out) {
  const std::uint8_t* p = data + r0 * stride + u;
  __m512i acc[N];
#pragma GCC unroll 32
  for (int k = 0; k < N; ++k) acc[k] = _mm512_loadu_si512(p + 64 * k);
  for (int r = r0 + 1; r < r1; ++r) {
    p += stride;
#pragma GCC unroll 32
    for (int k = 0; k < N; ++k) acc[k] = _mm512_max_epu8(acc[k], _mm512_loadu_si512(p + 64 * k));
  }
#pragma GCC unroll 32
  for (int k = 0; k < N; ++k) _mm512_storeu_si512(out + u + 64 * k, acc[k]);
}

}  // namespace

LSCAN_AVX512 void blockMaxAvx512(const std::uint8_t* data, std::ptrdiff_t stride, int width,
                                 int height, int block_len, std::uint8_t* block_max) {
  if (width < 64) {
    blockMaxAvx2(data, stride, width, height, block_len, block_max);
    return;
  }
  constexpr int kWide = 20;  // 1280 columns: 20 of the 32 registers hold maxima
  for (int r0 = 0, b = 0; r0 < height; r0 += block_len, ++b) {
    const int r1 = r0 + block_len < height ? r0 + block_len : height;
    std::uint8_t* out = block_max + static_cast<std::ptrdiff_t>(b) * width;
    int u = 0;
    for (; u + 64 * kWide <= width; u += 64 * kWide)
      blockMaxChunk512<kWide>(data, stride, r0, r1, u, out);
    for (; u + 256 <= width; u += 256) blockMaxChunk512<4>(data, stride, r0, r1, u, out);
    for (; u + 64 <= width; u += 64) blockMaxChunk512<1>(data, stride, r0, r1, u, out);
    // The tail overlaps the last full chunk: the maxima are recomputed, so writing twice is fine.
    if (u < width) blockMaxChunk512<1>(data, stride, r0, r1, width - 64, out);
  }
}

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
