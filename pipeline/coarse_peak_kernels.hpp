#pragma once
// Private to lscan_pipeline: the instruction-set specific kernels behind findCoarsePeaks().
// Plain pointers and no templates in the interface, so that the -mavx2 translation unit shares no inline code with
// the others (no ODR-merged AVX2 instantiations reach SSE2-only machines).

#include <cstddef>
#include <cstdint>

namespace lscan::pipeline::detail {

// block_max[b * width + u] = max of column u over rows [b * block_len, min(height, (b+1) *
// block_len)).
void blockMaxScalar(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                    int block_len, std::uint8_t* block_max);
void blockMaxSse2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                  int block_len, std::uint8_t* block_max);
// AVX2: the block maxima and their reduction in one pass, in streaming order: each row of
// a block is read whole into the block's row of block_max (block b at block_max + b *
// block_row_stride), which then updates max_value and block_index while it is in L1. Results
// equal blockMax* followed by reduceBlocks*; with block_row_stride 0 every block reuses the first
// row (the block maxima are not kept).
void blockMaxReduceAvx2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                        int block_len, std::uint8_t* block_max, std::ptrdiff_t block_row_stride,
                        std::uint8_t* max_value, std::uint8_t* block_index);

// max_value[i] = max_b block_max[b * count + i]; block_index[i] = the first b attaining it.
// Precondition: 1 <= block_count <= 255.
void reduceBlocksScalar(const std::uint8_t* block_max, int count, int block_count,
                        std::uint8_t* max_value, std::uint8_t* block_index);
void reduceBlocksSse2(const std::uint8_t* block_max, int count, int block_count,
                      std::uint8_t* max_value, std::uint8_t* block_index);
void reduceBlocksAvx2(const std::uint8_t* block_max, int count, int block_count,
                      std::uint8_t* max_value, std::uint8_t* block_index);

// peak[l] = the first along-line position holding max_value[l] inside block block_index[l] of
// line l (positions [block_index[l] * block_len, min(along_count, (block_index[l] + 1) *
// block_len))); line l starts at data + l * line_step, its pixels along_step bytes apart.
void firstInBlocksScalar(const std::uint8_t* data, std::ptrdiff_t line_step,
                         std::ptrdiff_t along_step, int line_count, int along_count, int block_len,
                         const std::uint8_t* block_index, const std::uint8_t* max_value,
                         std::uint16_t* peak);
// The same per column (line_step 1, along_step stride), 32 columns at a time.
void firstRowsAvx2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                   int block_len, const std::uint8_t* block_index, const std::uint8_t* max_value,
                   std::uint16_t* peak);

// Sum of n bytes.
std::uint64_t sumBytesScalar(const std::uint8_t* data, std::size_t n);
std::uint64_t sumBytesSse2(const std::uint8_t* data, std::size_t n);
std::uint64_t sumBytesAvx2(const std::uint8_t* data, std::size_t n);
std::uint64_t sumBytesAvx512(const std::uint8_t* data, std::size_t n);

}  // namespace lscan::pipeline::detail
