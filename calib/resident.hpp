#pragma once
/// Buffers whose memory is mapped before a latency-bound loop writes into them. The first touch of
/// a page is a page fault (about 15 us per 4 KiB page on the 2-core VM lscan is measured on);
/// std::vector::reserve() maps nothing, and resize() does not write Eigen's fixed-size types.

#include <cstddef>
#include <vector>

namespace lscan {

/// Gives `buffer` room for at least `count` elements with every page written once (by `fill`),
/// then clears it (the capacity stays). Allocates only when the capacity is below `count`; the old
/// buffer is released first.
template <class T>
void reserveResident(std::vector<T>& buffer, std::size_t count, const T& fill) {
  if (buffer.capacity() >= count) return;
  buffer = {};
  buffer.assign(count, fill);
  buffer.clear();
}

}  // namespace lscan
