// The scan recording directory: writer -> reader -> FrameReader round trips (raw and PNG), and
// every inconsistent recording rejected naming file, line and field.
#include "calib/scan_recording.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <string>

#include "calib/pose.hpp"
#include "format_test_util.hpp"

namespace lscan::calib {
namespace {

using test::expectInputError;
using test::expectNames;
using test::TempDir;
using test::writeText;

constexpr int kWidth = 37;  // odd sizes catch stride mistakes
constexpr int kHeight = 23;
constexpr int kFrames = 6;

GrayImage randomImage(std::mt19937& rng) {
  GrayImage image(kWidth, kHeight);
  std::uniform_int_distribution<int> byte(0, 255);
  for (auto& p : image.pixels) p = static_cast<std::uint8_t>(byte(rng));
  return image;
}

struct Truth {
  std::vector<GrayImage> frames;
  std::vector<std::int64_t> t_ns;
  std::vector<RobotSample> robot;
};

Truth writeRecording(const std::filesystem::path& dir, FrameStorage storage, PoseFormat format,
                     LengthUnit unit) {
  std::mt19937 rng(7);
  Truth truth;
  SequenceInfo info;
  info.width = kWidth;
  info.height = kHeight;
  info.frame_rate_hz = 200.0;
  info.storage = storage;
  info.robot_pose_format = format;
  info.robot_pose_unit = unit;
  info.robot_clock_offset_ns = -1'234'567;
  ScanRecordingWriter writer(dir, info);
  for (int i = 0; i < kFrames; ++i) {
    truth.frames.push_back(randomImage(rng));
    truth.t_ns.push_back(1'700'000'000'000'000'000 + i * 5'000'000LL);
    writer.addFrame(truth.frames.back().view(), truth.t_ns.back());
  }
  for (int i = 0; i < 3 * kFrames; ++i) {
    const RobotSample s{
        1'700'000'000'000'000'000 + i * 2'000'000LL,
        isometryFromAxisAngle({400.0 + 0.5 * i, -100.0, 600.0}, {0.0, 3.1, 0.01 * i})};
    truth.robot.push_back(s);
    writer.addRobotSample(s);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "sequence.yaml"));  // written last
  writer.finish();
  return truth;
}

void expectRecordingMatches(const std::filesystem::path& dir, const Truth& truth,
                            FrameStorage storage, PoseFormat format, LengthUnit unit) {
  const ScanRecording rec = readScanRecording(dir);
  EXPECT_EQ(rec.info.format_version, 1);
  EXPECT_EQ(rec.info.width, kWidth);
  EXPECT_EQ(rec.info.height, kHeight);
  EXPECT_EQ(rec.info.frame_count, kFrames);
  EXPECT_EQ(rec.info.frame_rate_hz, 200.0);
  EXPECT_EQ(rec.info.storage, storage);
  EXPECT_EQ(rec.info.robot_pose_format, format);
  EXPECT_EQ(rec.info.robot_pose_unit, unit);
  EXPECT_EQ(rec.info.robot_clock_offset_ns, -1'234'567);
  EXPECT_EQ(rec.frame_t_ns, truth.t_ns);
  ASSERT_EQ(rec.robot.size(), truth.robot.size());
  for (std::size_t i = 0; i < truth.robot.size(); ++i) {
    EXPECT_EQ(rec.robot[i].t_ns, truth.robot[i].t_ns);
    const PoseDifference d = poseDifference(rec.robot[i].T_base_end, truth.robot[i].T_base_end);
    EXPECT_LT(d.translation_mm, 1e-9);
    EXPECT_LT(d.rotation_rad, 1e-12);
  }
  FrameReader reader(rec);
  ASSERT_EQ(reader.frameCount(), kFrames);
  for (int i : {3, 0, 5, 1, 2, 4}) {  // random access
    const ImageView v = reader.frame(i);
    ASSERT_EQ(v.width, kWidth);
    ASSERT_EQ(v.height, kHeight);
    int differing = 0;
    for (int r = 0; r < kHeight; ++r) {
      for (int c = 0; c < kWidth; ++c) differing += v.at(c, r) != truth.frames[i].view().at(c, r);
    }
    EXPECT_EQ(differing, 0) << "frame " << i;
  }
}

TEST(ScanRecording, RawRoundTripEveryPoseFormat) {
  for (PoseFormat f : {PoseFormat::kAxisAngle, PoseFormat::kEulerZyxDeg,
                       PoseFormat::kQuaternionWxyz, PoseFormat::kMatrix}) {
    TempDir dir;
    const Truth truth = writeRecording(dir.path(), FrameStorage::kRaw, f, LengthUnit::kMillimetre);
    EXPECT_EQ(std::filesystem::file_size(dir / "frames.raw"),
              static_cast<std::uintmax_t>(kFrames * kWidth * kHeight));
    expectRecordingMatches(dir.path(), truth, FrameStorage::kRaw, f, LengthUnit::kMillimetre);
  }
}

TEST(ScanRecording, PngRoundTripInMetres) {
  TempDir dir;
  const Truth truth = writeRecording(dir.path(), FrameStorage::kPngDirectory,
                                     PoseFormat::kAxisAngle, LengthUnit::kMetre);
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "frames/000000.png"));
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "frames/000005.png"));
  EXPECT_NE(test::readText(dir / "sequence.yaml").find("frames: frames/\n"), std::string::npos);
  expectRecordingMatches(dir.path(), truth, FrameStorage::kPngDirectory, PoseFormat::kAxisAngle,
                         LengthUnit::kMetre);
}

TEST(ScanRecording, WriterHonoursImageStride) {
  TempDir dir;
  SequenceInfo info;
  info.width = 3;
  info.height = 2;
  ScanRecordingWriter writer(dir.path(), info);
  const std::uint8_t padded[] = {1, 2, 3, 99, 4, 5, 6, 99};
  writer.addFrame(ImageView{padded, 3, 2, 4}, 10);
  writer.finish();
  EXPECT_EQ(test::readText(dir / "frames.raw"), std::string("\x01\x02\x03\x04\x05\x06"));
  const ScanRecording rec = readScanRecording(dir.path());
  EXPECT_TRUE(rec.robot.empty());
  FrameReader reader(rec);
  EXPECT_EQ(reader.frame(0).at(2, 1), 6);  // u = column 2, v = row 1
}

TEST(ScanRecording, WriterRejectsBrokenPreconditions) {
  TempDir dir;
  SequenceInfo info;
  info.width = 4;
  info.height = 3;
  ScanRecordingWriter writer(dir.path(), info);
  const GrayImage good(4, 3), wrong(3, 4);
  EXPECT_THROW(writer.addFrame(wrong.view(), 1), std::invalid_argument);
  writer.addFrame(good.view(), 10);
  EXPECT_THROW(writer.addFrame(good.view(), 10), std::invalid_argument);  // not increasing
  writer.addRobotSample({5, Eigen::Isometry3d::Identity()});
  EXPECT_THROW(writer.addRobotSample({5, Eigen::Isometry3d::Identity()}), std::invalid_argument);
  writer.finish();
  EXPECT_THROW(writer.addFrame(good.view(), 20), std::logic_error);
  EXPECT_EQ(readScanRecording(dir.path()).info.frame_count, 1);
  info.width = 0;
  expectNames(expectInputError([&] { ScanRecordingWriter w(dir / "other", info); }),
              "sequence.yaml", 0, "width");
}

TEST(ScanRecording, WriterRefusesToOverwriteAFinishedRecording) {
  TempDir dir;
  writeRecording(dir.path(), FrameStorage::kRaw, PoseFormat::kAxisAngle, LengthUnit::kMillimetre);
  SequenceInfo info;
  info.width = kWidth;
  info.height = kHeight;
  expectNames(expectInputError([&] { ScanRecordingWriter w(dir.path(), info); }), "sequence.yaml",
              0, "");
}

class RecordingErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    writeRecording(dir_.path(), FrameStorage::kRaw, PoseFormat::kAxisAngle,
                   LengthUnit::kMillimetre);
  }
  void edit(const std::string& file, const std::string& from, const std::string& to) {
    std::string text = test::readText(dir_ / file);
    const std::size_t pos = text.find(from);
    ASSERT_NE(pos, std::string::npos) << from << " in\n" << text;
    text.replace(pos, from.size(), to);
    writeText(dir_ / file, text);
  }
  /// Swaps the contents of two 1-based lines.
  void swapLines(const std::string& file, int a, int b) {
    std::vector<std::string> lines;
    std::string text = test::readText(dir_ / file);
    for (std::size_t pos = 0; pos < text.size();) {
      const std::size_t end = text.find('\n', pos);
      lines.push_back(text.substr(pos, end - pos));
      pos = end + 1;
    }
    std::swap(lines[a - 1], lines[b - 1]);
    std::string out;
    for (const auto& l : lines) out += l + "\n";
    writeText(dir_ / file, out);
  }
  InputError readError() {
    return expectInputError([&] { readScanRecording(dir_.path()); });
  }
  TempDir dir_;
};

TEST_F(RecordingErrors, MissingSequenceYaml) {
  std::filesystem::remove(dir_ / "sequence.yaml");
  const InputError e = readError();
  expectNames(e, "sequence.yaml", 0, "");
  EXPECT_NE(e.reason().find("unfinished"), std::string::npos);
}

TEST_F(RecordingErrors, TruncatedRawFileGivesSizesAndWholeFrames) {
  const std::uintmax_t frame = kWidth * kHeight;
  std::filesystem::resize_file(dir_ / "frames.raw", 4 * frame + 100);
  const InputError e = readError();
  expectNames(e, "frames.raw", 0, "");
  const std::string why = e.reason();
  EXPECT_NE(why.find("size " + std::to_string(4 * frame + 100) + " bytes"), std::string::npos)
      << why;
  EXPECT_NE(why.find("expected " + std::to_string(kFrames * frame)), std::string::npos) << why;
  EXPECT_NE(why.find("holds 4 whole frames"), std::string::npos) << why;
}

TEST_F(RecordingErrors, FrameCountDisagreesWithFramesCsv) {
  edit("frames.csv", "5,1700000000025000000\n", "");
  const InputError e = readError();
  expectNames(e, "frames.csv", 0, "frame_count");
  EXPECT_NE(e.reason().find("lists 5 frames"), std::string::npos) << e.what();
  EXPECT_NE(e.reason().find("frame_count 6"), std::string::npos) << e.what();
}

TEST_F(RecordingErrors, NonMonotonicFrameTimesNameTheLine) {
  edit("frames.csv", "3,1700000000015000000", "3,1700000000005000000");
  expectNames(readError(), "frames.csv", 5, "column t_ns");
}

TEST_F(RecordingErrors, FrameIdsOutOfOrderNameTheLine) {
  swapLines("frames.csv", 3, 4);
  expectNames(readError(), "frames.csv", 3, "column frame");
}

TEST_F(RecordingErrors, NonMonotonicRobotTimesNameTheLine) {
  swapLines("robot.csv", 6, 7);
  expectNames(readError(), "robot.csv", 7, "column t_ns");
}

TEST_F(RecordingErrors, BadRobotRowsNameLineAndColumn) {
  std::string text = test::readText(dir_ / "robot.csv");
  std::size_t line3 = text.find('\n', text.find('\n') + 1) + 1;  // start of line 3
  const std::size_t end = text.find('\n', line3);
  const std::string row = text.substr(line3, end - line3);
  writeText(dir_ / "robot.csv",
            text.substr(0, line3) + row.substr(0, row.rfind(',')) + ",nan" + text.substr(end));
  expectNames(readError(), "robot.csv", 3, "column rz");
  writeText(dir_ / "robot.csv",
            text.substr(0, line3) + row.substr(0, row.rfind(',')) + "," + text.substr(end));
  expectNames(readError(), "robot.csv", 3, "column rz");
}

TEST_F(RecordingErrors, SequenceYamlKeysAndValues) {
  edit("sequence.yaml", "pixel_format: mono8", "pixel_format: mono16");
  expectNames(readError(), "sequence.yaml", 5, "pixel_format");
  edit("sequence.yaml", "pixel_format: mono16", "pixel_format: mono8\nexposure_us: 100");
  const InputError e = readError();
  expectNames(e, "sequence.yaml", 6, "exposure_us");
  EXPECT_NE(e.reason().find("robot_clock_offset_ns"), std::string::npos);
  edit("sequence.yaml", "\nexposure_us: 100", "");
  edit("sequence.yaml", "robot_pose_unit: mm\n", "");
  expectNames(readError(), "sequence.yaml", 2, "robot_pose_unit");
  edit("sequence.yaml", "robot_pose_format: axis_angle",
       "robot_pose_format: euler\nrobot_pose_unit: mm");
  expectNames(readError(), "sequence.yaml", 9, "robot_pose_format");
}

TEST_F(RecordingErrors, RawFramesNamedAsADirectory) {
  edit("sequence.yaml", "frames: frames.raw", "frames: frames");
  std::filesystem::create_directories(dir_ / "frames");
  expectNames(readError(), "sequence.yaml", 0, "frames");
}

TEST(ScanRecordingPng, MissingAndExtraPngFrames) {
  TempDir dir;
  writeRecording(dir.path(), FrameStorage::kPngDirectory, PoseFormat::kAxisAngle,
                 LengthUnit::kMillimetre);
  std::filesystem::copy_file(dir / "frames/000000.png", dir / "frames/000006.png");
  expectNames(expectInputError([&] { readScanRecording(dir.path()); }), "000006.png", 0, "");
  std::filesystem::remove(dir / "frames/000006.png");
  std::filesystem::remove(dir / "frames/000004.png");
  const InputError e = expectInputError([&] { readScanRecording(dir.path()); });
  expectNames(e, "frames/000004.png", 0, "");
  EXPECT_NE(e.reason().find("frame 4 missing"), std::string::npos);
}

TEST(ScanRecordingPng, FrameOfTheWrongSizeIsAnError) {
  TempDir dir;
  writeRecording(dir.path(), FrameStorage::kPngDirectory, PoseFormat::kAxisAngle,
                 LengthUnit::kMillimetre);
  const GrayImage small(5, 5, 9);
  saveGrayPng(dir / "frames/000002.png", small.view());
  const ScanRecording rec = readScanRecording(dir.path());
  FrameReader reader(rec);
  EXPECT_NO_THROW(reader.frame(1));
  expectNames(expectInputError([&] { reader.frame(2); }), "000002.png", 0, "");
}

TEST(ScanRecordingUnfinished, WriterWithoutFinishLeavesNoSequenceYaml) {
  TempDir dir;
  {
    SequenceInfo info;
    info.width = 4;
    info.height = 4;
    ScanRecordingWriter writer(dir.path(), info);
    const GrayImage image(4, 4, 1);
    writer.addFrame(image.view(), 1);
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "frames.raw"));
  expectNames(expectInputError([&] { readScanRecording(dir.path()); }), "sequence.yaml", 0, "");
}

// The optional scan_id column of robot.csv (the cell's scan signal): written when asked for, read
// back per sample, absent from today's files (which read as before, every sample kNoScan).
TEST(ScanRecordingScanId, RoundTripAndAbsentColumn) {
  TempDir dir;
  SequenceInfo info;
  info.width = 4;
  info.height = 3;
  info.robot_scan_id = true;
  const std::vector<std::int32_t> ids{0, 0, 7, 7, 7, 0, 8, 8, 2147483647};
  {
    ScanRecordingWriter writer(dir.path(), info);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      writer.addRobotSample({static_cast<std::int64_t>(10 + 8 * i),
                             isometryFromAxisAngle({1.0 * i, 2.0, 3.0}, {0.0, 0.1, 0.0}), ids[i]});
    }
    writer.finish();
  }
  const std::string csv = test::readText(dir / "robot.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t_ns,x,y,z,rx,ry,rz,scan_id");
  const ScanRecording rec = readScanRecording(dir.path());
  EXPECT_TRUE(rec.info.robot_scan_id);
  ASSERT_EQ(rec.robot.size(), ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) {
    EXPECT_EQ(rec.robot[i].scan_id, ids[i]);
    EXPECT_EQ(rec.robot[i].t_ns, static_cast<std::int64_t>(10 + 8 * i));
    EXPECT_NEAR(rec.robot[i].T_base_end.translation().x(), 1.0 * i, 1e-12);
  }

  TempDir old;
  writeRecording(old.path(), FrameStorage::kRaw, PoseFormat::kQuaternionWxyz,
                 LengthUnit::kMillimetre);
  const ScanRecording without = readScanRecording(old.path());
  EXPECT_FALSE(without.info.robot_scan_id);
  for (const RobotSample& s : without.robot) EXPECT_EQ(s.scan_id, kNoScan);
  const std::string old_csv = test::readText(old / "robot.csv");
  EXPECT_EQ(old_csv.substr(0, old_csv.find('\n')), "t_ns,x,y,z,qw,qx,qy,qz");
}

TEST(ScanRecordingScanId, WriterRejectsANegativeId) {
  TempDir dir;
  SequenceInfo info;
  info.width = 2;
  info.height = 2;
  info.robot_scan_id = true;
  ScanRecordingWriter writer(dir.path(), info);
  EXPECT_THROW(writer.addRobotSample({5, Eigen::Isometry3d::Identity(), -1}),
               std::invalid_argument);
}

TEST_F(RecordingErrors, BadScanIdsNameLineAndColumn) {
  std::string text = test::readText(dir_ / "robot.csv");
  std::string with_id;
  int line = 0;
  for (std::size_t pos = 0; pos < text.size(); ++line) {
    const std::size_t end = text.find('\n', pos);
    with_id += text.substr(pos, end - pos) + (line == 0 ? ",scan_id" : ",3") + "\n";
    pos = end + 1;
  }
  writeText(dir_ / "robot.csv", with_id);
  EXPECT_TRUE(readScanRecording(dir_.path()).info.robot_scan_id);
  EXPECT_EQ(readScanRecording(dir_.path()).robot[4].scan_id, 3);
  for (const char* bad : {"-1", "1.5", "", "x", "4294967296"}) {
    std::string edited = with_id;
    const std::size_t line4 = [&] {
      std::size_t p = 0;
      for (int k = 0; k < 3; ++k) p = edited.find('\n', p) + 1;
      return p;
    }();
    const std::size_t end = edited.find('\n', line4);
    edited.replace(end - 1, 1, bad);  // the last field of line 4 was "3"
    writeText(dir_ / "robot.csv", edited);
    expectNames(readError(), "robot.csv", 4, "column scan_id");
  }
  // A column of another name after the pose is a header error, not a scan id.
  edit("robot.csv", "rz,scan_id", "rz,scan");
  expectNames(readError(), "robot.csv", 1, "header column 8");
}

}  // namespace
}  // namespace lscan::calib
