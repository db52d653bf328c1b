// The AVX2 instance of the sub-pixel kernel (stripe_extractor_kernels.inc). This file alone is
// compiled with -mavx2 (no FMA, so results equal the baseline's bit for bit); it runs only after
// detectSimdLevel() saw AVX2.
#include <immintrin.h>

#include "pipeline/stripe_extractor_kernels.hpp"

namespace lscan::pipeline::detail {

// 8 bytes -> 8 floats: vpmovzxbd, vcvtdq2ps.
#define LSCAN_REFINE_LOAD(dst, src)                                                             \
  do {                                                                                          \
    const __m256 load8_ = _mm256_cvtepi32_ps(                                                   \
        _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(src))));          \
    __builtin_memcpy(&(dst), &load8_, sizeof(load8_));                                          \
  } while (0)
// vblendvps: by the mask's sign bits, which are its lanes' bits (0 or -1).
#define LSCAN_SELECT(mask, a, b) _mm256_blendv_ps((b), (a), __builtin_bit_cast(__m256, (mask)))
#define LSCAN_REFINE_MASK(mask) _mm256_movemask_ps(__builtin_bit_cast(__m256, (mask)))
#define LSCAN_REFINE_LINES refineLinesAvx2
#define LSCAN_REFINE_LANES 8
#include "pipeline/stripe_extractor_kernels.inc"

}  // namespace lscan::pipeline::detail
