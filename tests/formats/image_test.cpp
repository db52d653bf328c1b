// Loading images as 8-bit gray: colour to luma or one channel (OpenCV loads BGR), 16-bit >> 8,
// alpha ignored; saving PNG atomically; the pixel convention (u = column, v = row).
#include "calib/image.hpp"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "format_test_util.hpp"

namespace lscan {
namespace {

using test::expectInputError;
using test::expectNames;
using test::TempDir;

/// A colour image whose channels all differ: R = 200 - 3u, G = 5v, B = 17 (u = column, v = row).
cv::Mat colourPattern() {
  cv::Mat bgr(16, 24, CV_8UC3);
  for (int v = 0; v < bgr.rows; ++v) {
    for (int u = 0; u < bgr.cols; ++u) bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(17, 5 * v, 200 - 3 * u);
  }
  return bgr;
}

TEST(Image, ColourToLumaMatchesOpenCvAndDiffersFromRed) {
  TempDir dir;
  const cv::Mat bgr = colourPattern();
  ASSERT_TRUE(cv::imwrite((dir / "c.png").string(), bgr));
  cv::Mat luma;
  cv::cvtColor(bgr, luma, cv::COLOR_BGR2GRAY);
  const GrayImage gray = loadGrayImage(dir / "c.png");
  const GrayImage red = loadGrayImage(dir / "c.png", GrayConversion::kRed);
  const GrayImage green = loadGrayImage(dir / "c.png", GrayConversion::kGreen);
  const GrayImage blue = loadGrayImage(dir / "c.png", GrayConversion::kBlue);
  ASSERT_EQ(gray.width, 24);
  ASSERT_EQ(gray.height, 16);
  int red_differs_from_luma = 0;
  for (int v = 0; v < 16; ++v) {
    for (int u = 0; u < 24; ++u) {
      EXPECT_EQ(gray.view().at(u, v), luma.at<std::uint8_t>(v, u));
      EXPECT_EQ(red.view().at(u, v), 200 - 3 * u);
      EXPECT_EQ(green.view().at(u, v), 5 * v);
      EXPECT_EQ(blue.view().at(u, v), 17);
      red_differs_from_luma += red.view().at(u, v) != gray.view().at(u, v);
      // luma = 0.299 R + 0.587 G + 0.114 B, to OpenCV's fixed-point rounding.
      EXPECT_NEAR(gray.view().at(u, v), 0.299 * (200 - 3 * u) + 0.587 * 5 * v + 0.114 * 17, 1.0);
    }
  }
  EXPECT_GT(red_differs_from_luma, 300);
}

TEST(Image, AlphaIsIgnored) {
  TempDir dir;
  const cv::Mat bgr = colourPattern();
  cv::Mat bgra;
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  for (int v = 0; v < bgra.rows; ++v) {
    for (int u = 0; u < bgra.cols; ++u)
      bgra.at<cv::Vec4b>(v, u)[3] = static_cast<std::uint8_t>(u * 10);
  }
  ASSERT_TRUE(cv::imwrite((dir / "bgr.png").string(), bgr));
  ASSERT_TRUE(cv::imwrite((dir / "bgra.png").string(), bgra));
  EXPECT_EQ(loadGrayImage(dir / "bgra.png").pixels, loadGrayImage(dir / "bgr.png").pixels);
  EXPECT_EQ(loadGrayImage(dir / "bgra.png", GrayConversion::kRed).pixels,
            loadGrayImage(dir / "bgr.png", GrayConversion::kRed).pixels);
}

TEST(Image, SixteenBitIsScaledByTheTopByte) {
  TempDir dir;
  cv::Mat g16(2, 3, CV_16UC1);
  const std::uint16_t values[] = {0, 255, 256, 0x01FF, 0x8080, 0xFFFF};
  for (int i = 0; i < 6; ++i) g16.at<std::uint16_t>(i / 3, i % 3) = values[i];
  ASSERT_TRUE(cv::imwrite((dir / "g16.png").string(), g16));
  const GrayImage g = loadGrayImage(dir / "g16.png");
  ASSERT_EQ(g.pixels.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(g.pixels[i], values[i] >> 8) << i;
  // 16-bit colour: channel selection after >> 8.
  cv::Mat c16(1, 1, CV_16UC3, cv::Scalar(0x1000, 0x2000, 0xF0FF));  // B, G, R
  ASSERT_TRUE(cv::imwrite((dir / "c16.png").string(), c16));
  EXPECT_EQ(loadGrayImage(dir / "c16.png", GrayConversion::kRed).pixels[0], 0xF0);
  EXPECT_EQ(loadGrayImage(dir / "c16.png", GrayConversion::kBlue).pixels[0], 0x10);
}

TEST(Image, SaveThenLoadRoundTripsWithStrideAndPixelConvention) {
  TempDir dir;
  std::mt19937 rng(3);
  std::vector<std::uint8_t> padded(13 * 9);
  for (auto& p : padded) p = static_cast<std::uint8_t>(rng());
  const ImageView view{padded.data(), 11, 9, 13};
  saveGrayPng(dir / "s.png", view);
  EXPECT_FALSE(test::hasTemporaryFiles(dir.path()));
  const GrayImage back = loadGrayImage(dir / "s.png");
  ASSERT_EQ(back.width, 11);
  ASSERT_EQ(back.height, 9);
  for (int v = 0; v < 9; ++v) {
    for (int u = 0; u < 11; ++u) EXPECT_EQ(back.view().at(u, v), view.at(u, v));
  }
  // (u, v) = (column, row): OpenCV sees pixel (u = 7, v = 2) at row 2, column 7.
  const cv::Mat cv_image = cv::imread((dir / "s.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(cv_image.type(), CV_8UC1);
  EXPECT_EQ(cv_image.at<std::uint8_t>(2, 7), view.at(7, 2));
}

TEST(Image, MissingAndCorruptFilesAreErrors) {
  TempDir dir;
  expectNames(expectInputError([&] { loadGrayImage(dir / "none.png"); }), "none.png", 0, "");
  test::writeText(dir / "bad.png", "this is not a png");
  const InputError e = expectInputError([&] { loadGrayImage(dir / "bad.png"); });
  expectNames(e, "bad.png", 0, "");
  expectNames(
      expectInputError([&] { saveGrayPng(dir / "no_dir" / "x.png", GrayImage(2, 2).view()); }),
      "x.png", 0, "");
}

}  // namespace
}  // namespace lscan
