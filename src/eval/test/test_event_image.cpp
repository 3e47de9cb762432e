#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/eval/event_image.hpp>
#include <filesystem>
#include <fstream>

namespace evmocap::eval {
namespace {

TEST(EventFrame, OnAndOffPixelsGetDistinctColours) {
  EventFrame frame(SensorGeometry{4, 3});
  const std::vector<Event> events = {{1, 0, 0, kOn}, {2, 0, 0, kOn}, {3, 3, 2, kOff}};
  frame.add(events);
  EXPECT_EQ(frame.events(), 3u);
  const RgbImage image = frame.draw(2);
  ASSERT_EQ(image.width, 8);
  ASSERT_EQ(image.height, 6);
  const auto at = [&](int x, int y, int c) {
    return image.pixels[image.offset(x, y) + static_cast<std::size_t>(c)];
  };
  EXPECT_GT(at(0, 0, 0), at(0, 0, 2));  // ON: red over blue
  EXPECT_GT(at(7, 5, 2), at(7, 5, 0));  // OFF: blue over red
  EXPECT_EQ(at(3, 0, 0), 30);           // nothing: background grey
  frame.clear();
  EXPECT_EQ(frame.events(), 0u);
}

TEST(EventFrame, WritesAPng) {
  EventFrame frame(SensorGeometry{16, 16});
  const auto path = std::filesystem::temp_directory_path() / "evmocap_event_frame_test.png";
  write_png(frame.draw(1), path);
  std::ifstream in(path, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  std::filesystem::remove(path);
  EXPECT_THROW(write_png(frame.draw(1), "/nonexistent-folder/x.png"), IoError);
}

}  // namespace
}  // namespace evmocap::eval
