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
void blockMaxAvx2(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                  int block_len, std::uint8_t* block_max);
// AVX-512BW: up to 1280 columns (20 registers) per visit of a row, so that every row of a block is
// read as one contiguous run (streaming order; the 128-column AVX2 visits read 8 rows in turn).
void blockMaxAvx512(const std::uint8_t* data, std::ptrdiff_t stride, int width, int height,
                    int block_len, std::uint8_t* block_max);

// max_value[i] = max_b block_max[b * count + i]; block_index[i] = the first b attaining it.
// Precondition: 1 <= block_count <= 255.
void reduceBlocksScalar(const std::uint8_t* block_max, int count, int block_count,
                        std::uint8_t* max_value, std::uint8_t* block_index);
void reduceBlocksSse2(const std::uint8_t* block_max, int count, int block_count,
                      std::uint8_t* max_value, std::uint8_t* block_index);
void reduceBlocksAvx2(const std::uint8_t* block_max, int count, int block_count,
                      std::uint8_t* max_value, std::uint8_t* block_index);

// Sum of n bytes.
std::uint64_t sumBytesScalar(const std::uint8_t* data, std::size_t n);
std::uint64_t sumBytesSse2(const std::uint8_t* data, std::size_t n);
std::uint64_t sumBytesAvx2(const std::uint8_t* data, std::size_t n);
std::uint64_t sumBytesAvx512(const std::uint8_t* data, std::size_t n);

}  // namespace lscan::pipeline::detail
