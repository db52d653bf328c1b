#include "calib/image.hpp"

#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "calib/detail/file_io.hpp"
#include "calib/input_error.hpp"

namespace lscan {
namespace {

/// 16-bit to 8-bit by the top byte (value >> 8), exactly.
cv::Mat topByte(const cv::Mat& image16) {
  cv::Mat out(image16.rows, image16.cols, CV_MAKETYPE(CV_8U, image16.channels()));
  const int values_per_row = image16.cols * image16.channels();
  for (int r = 0; r < image16.rows; ++r) {
    const auto* src = image16.ptr<std::uint16_t>(r);
    auto* dst = out.ptr<std::uint8_t>(r);
    for (int i = 0; i < values_per_row; ++i) dst[i] = static_cast<std::uint8_t>(src[i] >> 8);
  }
  return out;
}

/// Index of a colour channel in OpenCV's BGR(A) order.
int channelIndex(GrayConversion conversion) {
  switch (conversion) {
    case GrayConversion::kBlue:
      return 0;
    case GrayConversion::kGreen:
      return 1;
    case GrayConversion::kRed:
      return 2;
    case GrayConversion::kLuma:
      break;
  }
  return -1;
}

}  // namespace

GrayImage loadGrayImage(const std::filesystem::path& path, GrayConversion conversion) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(path.string(), 0, "", "image file not found");
  }
  cv::Mat image;
  try {
    image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(path.string(), 0, "", std::string("cannot decode the image: ") + e.what());
  }
  if (image.empty()) {
    throw InputError(path.string(), 0, "", "cannot decode the image (unknown or corrupt format)");
  }
  if (image.depth() == CV_16U) {
    image = topByte(image);
  } else if (image.depth() != CV_8U) {
    throw InputError(path.string(), 0, "",
                     "unsupported pixel depth (only 8-bit and 16-bit images are read)");
  }
  cv::Mat gray;
  switch (image.channels()) {
    case 1:
      gray = image;
      break;
    case 2:
      cv::extractChannel(image, gray, 0);
      break;  // gray + alpha: alpha ignored
    case 3:
    case 4:
      if (conversion == GrayConversion::kLuma) {
        cv::cvtColor(image, gray, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
      } else {
        cv::extractChannel(image, gray, channelIndex(conversion));
      }
      break;
    default:
      throw InputError(path.string(), 0, "",
                       "unsupported channel count " + std::to_string(image.channels()));
  }
  GrayImage out(gray.cols, gray.rows);
  for (int r = 0; r < gray.rows; ++r) {
    std::memcpy(out.row(r), gray.ptr<std::uint8_t>(r), static_cast<std::size_t>(gray.cols));
  }
  return out;
}

void saveGrayPng(const std::filesystem::path& path, const ImageView& image) {
  if (image.data == nullptr || image.width <= 0 || image.height <= 0 ||
      image.stride_bytes < image.width) {
    throw InputError(path.string(), 0, "", "cannot save an empty or malformed image view");
  }
  const cv::Mat header(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.data),
                       static_cast<std::size_t>(image.stride_bytes));
  std::vector<std::uint8_t> png;
  bool ok = false;
  try {
    ok = cv::imencode(".png", header, png);
  } catch (const cv::Exception& e) {
    throw InputError(path.string(), 0, "", std::string("cannot encode PNG: ") + e.what());
  }
  if (!ok) throw InputError(path.string(), 0, "", "cannot encode PNG");
  calib::detail::writeFileAtomically(
      path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace lscan
