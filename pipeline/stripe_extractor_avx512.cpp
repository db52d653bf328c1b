// The AVX-512 instance of the sub-pixel kernel (stripe_extractor_kernels.inc): sixteen lines per
// vector. This file alone is compiled with -mavx512f -mavx512bw and -ffp-contract=off (AVX-512F
// brings FMA, and a fused multiply-add rounds once where the baseline rounds twice: without
// contraction, results equal the baseline's bit for bit); it runs only after detectSimdLevel()
// saw AVX-512F and BW.
#include <immintrin.h>

#include "pipeline/stripe_extractor_kernels.hpp"

namespace lscan::pipeline::detail {

// 16 bytes -> 16 floats: vpmovzxbd, vcvtdq2ps. The zero-masked forms with a full mask: the plain
// intrinsics trip -Wmaybe-uninitialized inside GCC 12's header (_mm512_undefined_*), and GCC 12
// lowers the same conversion written with __builtin_convertvector element by element.
#define LSCAN_REFINE_LOAD(dst, src)                                                   \
  do {                                                                                \
    const __m512 load16_ = _mm512_maskz_cvtepi32_ps(                                  \
        0xffff, _mm512_maskz_cvtepu8_epi32(                                           \
                    0xffff, _mm_loadu_si128(reinterpret_cast<const __m128i*>(src)))); \
    __builtin_memcpy(&(dst), &load16_, sizeof(load16_));                              \
  } while (0)
// The lanes of an int mask vector (0 or -1) as the bits of a mask register: their sign bits.
#define LSCAN_REFINE_MASK(mask) \
  static_cast<int>(signBits16(__builtin_bit_cast(__m512i, (mask))))
// vblendmps by that mask.
#define LSCAN_SELECT(mask, a, b)                                                              \
  __builtin_bit_cast(                                                                         \
      RefineV, _mm512_mask_blend_ps(LSCAN_REFINE_MASK(mask), __builtin_bit_cast(__m512, (b)), \
                                    __builtin_bit_cast(__m512, (a))))
#define LSCAN_REFINE_LINES refineLinesAvx512
#define LSCAN_REFINE_LANES 16

namespace {
// _mm512_movepi32_mask needs AVX-512DQ; a signed compare with zero needs only AVX-512F.
inline __mmask16 signBits16(__m512i x) {
  return _mm512_cmplt_epi32_mask(x, _mm512_setzero_si512());
}
}  // namespace

#include "pipeline/stripe_extractor_kernels.inc"

}  // namespace lscan::pipeline::detail
