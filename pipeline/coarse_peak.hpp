#pragma once
/// The coarse stripe peak of every image line: the brightest pixel of each column (or row), found
/// in one pass that reads every byte once.
///
/// Per column (the default, for a near-horizontal stripe) the pass runs over rows and processes
/// all columns of a row together, so it vectorises with unsigned byte max: the image is cut into
/// blocks of `block_len` rows, and block_max[b][u] is the maximum of column u inside block b.
/// The blocks are reduced to the column maximum and the first block holding it, then the first row
/// with that value inside that block is found (block_len bytes per column). With AVX2 the frame is
/// read in streaming order (every row whole, one after the other, into the block's row of
/// block_max, which stays in L1 and is reduced there), and the first rows are found 32 columns at
/// a time. The result equals a plain running argmax (first row of the maximum). The block maxima
/// stay available for multi-peak searches (reflections).
///
/// Per row (a near-vertical stripe) the same quantities are computed along each row, scalar.
///
/// Instruction sets are chosen at run time (SSE2 is the x86-64 baseline, AVX2 or AVX-512BW when the
/// CPU has them; never -march=native); all levels give identical results.

#include <cstdint>
#include <string_view>
#include <vector>

#include "calib/image.hpp"

namespace lscan::pipeline {

/// Instruction sets, narrowest first. kAvx512 (AVX-512F + BW) has its own sumBytes and sub-pixel
/// kernel (pipeline/stripe_extractor.hpp); the coarse pass uses the AVX2 kernels, whose 256-bit
/// loads read a cold frame faster here than 512-bit ones (measured on Zen 4 and Zen 5).
enum class SimdLevel : std::uint8_t { kScalar, kSse2, kAvx2, kAvx512 };
std::string_view toString(SimdLevel level);

/// The widest level this CPU and this build support.
SimdLevel detectSimdLevel();
/// Whether `level` can run here.
bool simdLevelSupported(SimdLevel level);

/// One point per image column (stripe roughly horizontal) or per image row.
enum class ScanAxis : std::uint8_t { kPerColumn, kPerRow };

/// Coarse peaks of every line, with the block maxima they came from. Sized once with resize();
/// finding peaks afterwards does not allocate.
struct CoarsePeaks {
  ScanAxis axis = ScanAxis::kPerColumn;
  int line_count = 0;   ///< columns (per column) or rows (per row)
  int along_count = 0;  ///< pixels along each line: the image height (per column) or width
  int block_len = 0;    ///< pixels along a line per block (>= requested so that blocks <= 255)
  int block_count = 0;  ///< ceil(along_count / block_len)
  /// Whether block_max is kept for the caller (multi-peak searches read it). Without it the AVX2
  /// pass reduces every block in one L1-resident row and leaves block_max's contents unspecified,
  /// sparing the cache 1 / block_len of the frame in stores.
  bool keep_block_max = true;
  std::vector<std::uint8_t> block_max;    ///< [block * line_count + line]; see keep_block_max
  std::vector<std::uint8_t> block_index;  ///< first block holding the line's maximum
  std::vector<std::uint8_t> max_value;    ///< the line's maximum
  std::vector<std::uint16_t> peak;        ///< first along-line position of the maximum

  /// Sizes the buffers for images of width x height. Precondition: width, height in [1, 65535],
  /// requested_block_len >= 1.
  void resize(ScanAxis scan_axis, int width, int height, int requested_block_len = 8,
              bool keep_block_maxima = true);
};

/// Fills `peaks` (sized for this image's width and height and peaks.axis) from `image`.
/// Precondition: simdLevelSupported(level); the image matches the sizes given to resize().
void findCoarsePeaks(const ImageView& image, SimdLevel level, CoarsePeaks& peaks);

/// The memory-read bound the coarse search is measured against: the sum of every byte of `image`
/// in one vectorised pass (the same instruction sets). Precondition: simdLevelSupported(level).
std::uint64_t sumBytes(const ImageView& image, SimdLevel level);

}  // namespace lscan::pipeline
