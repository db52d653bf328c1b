#pragma once
/// 8-bit gray images as plain data (no OpenCV in public headers), and loading/saving them.
/// Colour files are converted to gray as docs/formats.md ("Images") says: luma
/// (0.299 R + 0.587 G + 0.114 B) by default, or one channel (e.g. red for a 635 nm laser).
/// 16-bit files are scaled to 8 bits by the file's bit depth (value >> 8).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace lscan {

/// A non-owning view of a row-major 8-bit image; stride_bytes >= width.
struct ImageView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride_bytes = 0;

  const std::uint8_t* row(int v) const { return data + v * stride_bytes; }
  std::uint8_t at(int u, int v) const { return row(v)[u]; }
};

/// An owning 8-bit gray image, rows packed (stride == width).
struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;

  GrayImage() = default;
  GrayImage(int w, int h, std::uint8_t fill = 0)
      : width(w), height(h), pixels(static_cast<std::size_t>(w) * h, fill) {}
  ImageView view() const { return {pixels.data(), width, height, width}; }
  std::uint8_t* row(int v) { return pixels.data() + static_cast<std::size_t>(v) * width; }
};

enum class GrayConversion { kLuma, kRed, kGreen, kBlue };

/// Loads any image OpenCV reads (PNG, TIFF, BMP, JPEG, ...) as 8-bit gray.
/// Throws InputError naming the file when it is missing or unreadable.
GrayImage loadGrayImage(const std::filesystem::path& path,
                        GrayConversion conversion = GrayConversion::kLuma);

/// Writes a PNG atomically (temporary file, then rename). Throws InputError on failure.
void saveGrayPng(const std::filesystem::path& path, const ImageView& image);

}  // namespace lscan
