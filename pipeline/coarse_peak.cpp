#include "pipeline/coarse_peak.hpp"

#include <algorithm>
#include <cassert>

#include "pipeline/coarse_peak_kernels.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace lscan::pipeline {

namespace detail {

void blockMaxScalar(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                    int block_len, std::uint8_t* block_max) {
  for (int r0 = 0, b = 0; r0 < height; r0 += block_len, ++b) {
    const int r1 = std::min(height, r0 + block_len);
    std::uint8_t* out = block_max + static_cast<std::ptrdiff_t>(b) * width;
    std::copy(data + r0 * stride, data + r0 * stride + width, out);
    for (int r = r0 + 1; r < r1; ++r) {
      const std::uint8_t* row = data + r * stride;
      for (int u = 0; u < width; ++u) out[u] = std::max(out[u], row[u]);
    }
  }
}

void reduceBlocksScalar(const std::uint8_t* block_max, int count, int block_count,
                        std::uint8_t* max_value, std::uint8_t* block_index) {
  for (int i = 0; i < count; ++i) {
    std::uint8_t m = block_max[i];
    std::uint8_t idx = 0;
    for (int b = 1; b < block_count; ++b) {
      const std::uint8_t x = block_max[static_cast<std::ptrdiff_t>(b) * count + i];
      if (x > m) {
        m = x;
        idx = static_cast<std::uint8_t>(b);
      }
    }
    max_value[i] = m;
    block_index[i] = idx;
  }
}

void firstInBlocksScalar(const std::uint8_t* data, std::ptrdiff_t line_step,
                         std::ptrdiff_t along_step, int line_count, int along_count, int block_len,
                         const std::uint8_t* block_index, const std::uint8_t* max_value,
                         std::uint16_t* peak) {
  for (int line = 0; line < line_count; ++line) {
    const int a0 = block_index[line] * block_len;
    const int a1 = std::min(along_count, a0 + block_len);
    const std::uint8_t m = max_value[line];
    const std::uint8_t* p = data + line * line_step + a0 * along_step;
    int a = a0;
    while (a < a1 - 1 && *p != m) {
      p += along_step;
      ++a;
    }
    peak[line] = static_cast<std::uint16_t>(a);
  }
}

std::uint64_t sumBytesScalar(const std::uint8_t* data, std::size_t n) {
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += data[i];
  return sum;
}

#if defined(__SSE2__)

std::uint64_t sumBytesSse2(const std::uint8_t* data, std::size_t n) {
  __m128i acc0 = _mm_setzero_si128(), acc1 = _mm_setzero_si128();
  const __m128i zero = _mm_setzero_si128();
  std::size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    acc0 = _mm_add_epi64(
        acc0, _mm_sad_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(data + i)), zero));
    acc1 = _mm_add_epi64(
        acc1, _mm_sad_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(data + i + 16)), zero));
  }
  const __m128i acc = _mm_add_epi64(acc0, acc1);
  return static_cast<std::uint64_t>(_mm_cvtsi128_si64(acc)) +
         static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(acc, acc))) +
         sumBytesScalar(data + i, n - i);
}

namespace {

inline void blockMax16(const std::uint8_t* data, std::ptrdiff_t stride, int r0, int r1, int u,
                       std::uint8_t* out) {
  const std::uint8_t* p = data + r0 * stride + u;
  __m128i acc = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  for (int r = r0 + 1; r < r1; ++r) {
    p += stride;
    acc = _mm_max_epu8(acc, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
  }
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out + u), acc);
}

inline void reduce16(const std::uint8_t* block_max, int count, int block_count, int i,
                     std::uint8_t* max_value, std::uint8_t* block_index) {
  __m128i m = _mm_loadu_si128(reinterpret_cast<const __m128i*>(block_max + i));
  __m128i idx = _mm_setzero_si128();
  for (int b = 1; b < block_count; ++b) {
    const __m128i x = _mm_loadu_si128(
        reinterpret_cast<const __m128i*>(block_max + static_cast<std::ptrdiff_t>(b) * count + i));
    const __m128i mx = _mm_max_epu8(m, x);
    const __m128i not_greater = _mm_cmpeq_epi8(mx, m);  // x <= m: keep the earlier block
    idx = _mm_or_si128(_mm_and_si128(not_greater, idx),
                       _mm_andnot_si128(not_greater, _mm_set1_epi8(static_cast<char>(b))));
    m = mx;
  }
  _mm_storeu_si128(reinterpret_cast<__m128i*>(max_value + i), m);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(block_index + i), idx);
}

}  // namespace

void blockMaxSse2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                  int block_len, std::uint8_t* block_max) {
  if (width < 16) {
    blockMaxScalar(data, stride, width, height, block_len, block_max);
    return;
  }
  for (int r0 = 0, b = 0; r0 < height; r0 += block_len, ++b) {
    const int r1 = std::min(height, r0 + block_len);
    std::uint8_t* out = block_max + static_cast<std::ptrdiff_t>(b) * width;
    int u = 0;
    for (; u + 64 <= width; u += 64) {  // four accumulators: one cache line a row
      const std::uint8_t* p = data + r0 * stride + u;
      __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
      __m128i a1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16));
      __m128i a2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32));
      __m128i a3 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 48));
      for (int r = r0 + 1; r < r1; ++r) {
        p += stride;
        a0 = _mm_max_epu8(a0, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
        a1 = _mm_max_epu8(a1, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16)));
        a2 = _mm_max_epu8(a2, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32)));
        a3 = _mm_max_epu8(a3, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 48)));
      }
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + u), a0);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + u + 16), a1);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + u + 32), a2);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + u + 48), a3);
    }
    for (; u + 16 <= width; u += 16) blockMax16(data, stride, r0, r1, u, out);
    // The tail overlaps the last full chunk: the maxima are recomputed, so writing twice is fine.
    if (u < width) blockMax16(data, stride, r0, r1, width - 16, out);
  }
}

void reduceBlocksSse2(const std::uint8_t* block_max, int count, int block_count,
                      std::uint8_t* max_value, std::uint8_t* block_index) {
  if (count < 16) {
    reduceBlocksScalar(block_max, count, block_count, max_value, block_index);
    return;
  }
  int i = 0;
  for (; i + 16 <= count; i += 16)
    reduce16(block_max, count, block_count, i, max_value, block_index);
  if (i < count) reduce16(block_max, count, block_count, count - 16, max_value, block_index);
}

#else  // no SSE2 (not x86-64): the "SSE2" level is the scalar code

std::uint64_t sumBytesSse2(const std::uint8_t* data, std::size_t n) {
  return sumBytesScalar(data, n);
}

void blockMaxSse2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                  int block_len, std::uint8_t* block_max) {
  blockMaxScalar(data, stride, width, height, block_len, block_max);
}
void reduceBlocksSse2(const std::uint8_t* block_max, int count, int block_count,
                      std::uint8_t* max_value, std::uint8_t* block_index) {
  reduceBlocksScalar(block_max, count, block_count, max_value, block_index);
}

#endif

}  // namespace detail

std::string_view toString(SimdLevel level) {
  switch (level) {
    case SimdLevel::kScalar:
      return "scalar";
    case SimdLevel::kSse2:
      return "sse2";
    case SimdLevel::kAvx2:
      return "avx2";
    case SimdLevel::kAvx512:
      return "avx512";
  }
  return "unknown";
}

bool simdLevelSupported(SimdLevel level) {
  switch (level) {
    case SimdLevel::kScalar:
      return true;
    case SimdLevel::kSse2:
#if defined(__SSE2__)
      return true;
#else
      return false;
#endif
    case SimdLevel::kAvx2:
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
      return __builtin_cpu_supports("avx2");
#else
      return false;
#endif
    case SimdLevel::kAvx512:
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
      // libgcc's check includes the OS saving the ZMM state (XCR0).
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("avx512f") &&
             __builtin_cpu_supports("avx512bw");
#else
      return false;
#endif
  }
  return false;
}

SimdLevel detectSimdLevel() {
  static const SimdLevel level = simdLevelSupported(SimdLevel::kAvx512) ? SimdLevel::kAvx512
                                 : simdLevelSupported(SimdLevel::kAvx2)   ? SimdLevel::kAvx2
                                 : simdLevelSupported(SimdLevel::kSse2)   ? SimdLevel::kSse2
                                                                          : SimdLevel::kScalar;
  return level;
}

void CoarsePeaks::resize(ScanAxis scan_axis, int width, int height, int requested_block_len,
                         bool keep_block_maxima) {
  assert(width >= 1 && width <= 65535 && height >= 1 && height <= 65535);
  assert(requested_block_len >= 1);
  axis = scan_axis;
  keep_block_max = keep_block_maxima;
  line_count = scan_axis == ScanAxis::kPerColumn ? width : height;
  along_count = scan_axis == ScanAxis::kPerColumn ? height : width;
  // At most 255 blocks, so that a block index fits the byte lanes of the reduction.
  block_len = std::max(requested_block_len, (along_count + 254) / 255);
  block_count = (along_count + block_len - 1) / block_len;
  block_max.resize(static_cast<std::size_t>(block_count) * line_count);
  block_index.resize(line_count);
  max_value.resize(line_count);
  peak.resize(line_count);
}

namespace {

// Per row: block_max[b * height + v] = max of row v over columns of block b. Scalar.
void blockMaxAlongRows(const ImageView& image, int block_len, int block_count,
                       std::uint8_t* block_max) {
  for (int v = 0; v < image.height; ++v) {
    const std::uint8_t* row = image.row(v);
    for (int b = 0; b < block_count; ++b) {
      const int u0 = b * block_len;
      const int u1 = std::min(image.width, u0 + block_len);
      block_max[static_cast<std::ptrdiff_t>(b) * image.height + v] =
          *std::max_element(row + u0, row + u1);
    }
  }
}

}  // namespace

void findCoarsePeaks(const ImageView& image, SimdLevel level, CoarsePeaks& peaks) {
  assert(simdLevelSupported(level));
  assert(peaks.line_count == (peaks.axis == ScanAxis::kPerColumn ? image.width : image.height));
  assert(peaks.along_count == (peaks.axis == ScanAxis::kPerColumn ? image.height : image.width));
  std::uint8_t* block_max = peaks.block_max.data();
  std::uint8_t* max_value = peaks.max_value.data();
  std::uint8_t* block_index = peaks.block_index.data();
  const bool per_column = peaks.axis == ScanAxis::kPerColumn;
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
  if (per_column && level >= SimdLevel::kAvx2) {
    // AVX-512 too: 256-bit loads in streaming order read a cold frame fastest (coarse_peak.hpp).
    detail::blockMaxReduceAvx2(image.data, image.stride_bytes, image.width, image.height,
                               peaks.block_len, block_max, peaks.keep_block_max ? image.width : 0,
                               max_value, block_index);
    detail::firstRowsAvx2(image.data, image.stride_bytes, image.width, image.height,
                          peaks.block_len, block_index, max_value, peaks.peak.data());
    return;
  }
#endif
  if (per_column) {
    if (level == SimdLevel::kScalar) {
      detail::blockMaxScalar(image.data, image.stride_bytes, image.width, image.height,
                             peaks.block_len, block_max);
    } else {
      detail::blockMaxSse2(image.data, image.stride_bytes, image.width, image.height,
                           peaks.block_len, block_max);
    }
  } else {
    blockMaxAlongRows(image, peaks.block_len, peaks.block_count, block_max);
  }

  switch (level) {
    case SimdLevel::kScalar:
      detail::reduceBlocksScalar(block_max, peaks.line_count, peaks.block_count, max_value,
                                 block_index);
      break;
    case SimdLevel::kSse2:
      detail::reduceBlocksSse2(block_max, peaks.line_count, peaks.block_count, max_value,
                               block_index);
      break;
    case SimdLevel::kAvx2:
    case SimdLevel::kAvx512:  // a second pass over L2-resident block maxima: AVX2 suffices
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
      detail::reduceBlocksAvx2(block_max, peaks.line_count, peaks.block_count, max_value,
                               block_index);
#endif
      break;
  }

  // First position of the maximum inside its block: block_len bytes per line.
  detail::firstInBlocksScalar(image.data, per_column ? 1 : image.stride_bytes,
                              per_column ? image.stride_bytes : 1, peaks.line_count,
                              peaks.along_count, peaks.block_len, peaks.block_index.data(),
                              peaks.max_value.data(), peaks.peak.data());
}

std::uint64_t sumBytes(const ImageView& image, SimdLevel level) {
  assert(simdLevelSupported(level));
  const auto sum = [level](const std::uint8_t* p, std::size_t n) -> std::uint64_t {
    switch (level) {
      case SimdLevel::kScalar:
        return detail::sumBytesScalar(p, n);
      case SimdLevel::kSse2:
        return detail::sumBytesSse2(p, n);
      case SimdLevel::kAvx2:
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
        return detail::sumBytesAvx2(p, n);
#else
        break;
#endif
      case SimdLevel::kAvx512:
#if defined(LSCAN_PIPELINE_HAVE_AVX2_TU)
        return detail::sumBytesAvx512(p, n);
#else
        break;
#endif
    }
    return 0;
  };
  const std::size_t width = static_cast<std::size_t>(image.width);
  if (image.stride_bytes == image.width) return sum(image.data, width * image.height);
  std::uint64_t total = 0;
  for (int v = 0; v < image.height; ++v) total += sum(image.row(v), width);
  return total;
}

}  // namespace lscan::pipeline
