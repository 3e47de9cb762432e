#include <gtest/gtest.h>
#include <unistd.h>

#include <evmocap/core/error.hpp>
#include <evmocap/eval/event_image.hpp>
#include <evmocap/eval/video.hpp>
#include <filesystem>

extern "C" {
#include <libavformat/avformat.h>
}

namespace evmocap::eval {
namespace {

std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("evmocap-video-" + std::to_string(::getpid()) + "-" + name);
}

// The frames and picture size of an MP4, read back by libavformat.
struct Probe {
  int frames{0};
  int width{0};
  int height{0};
};
Probe probe(const std::filesystem::path& path) {
  AVFormatContext* format = nullptr;
  Probe p;
  if (avformat_open_input(&format, path.string().c_str(), nullptr, nullptr) < 0) return p;
  if (avformat_find_stream_info(format, nullptr) >= 0 && format->nb_streams == 1) {
    p.width = format->streams[0]->codecpar->width;
    p.height = format->streams[0]->codecpar->height;
    AVPacket* packet = av_packet_alloc();
    while (av_read_frame(format, packet) >= 0) {
      ++p.frames;
      av_packet_unref(packet);
    }
    av_packet_free(&packet);
  }
  avformat_close_input(&format);
  return p;
}

TEST(Video, WritesAnMp4ThatReadsBackFrameForFrame) {
  const auto path = temp_file("moving.mp4");
  {
    Mp4Writer video(path, 101, 61, 25.0);  // odd sizes are padded to even ones
    for (int k = 0; k < 12; ++k) {
      RgbImage picture(101, 61, 30);
      for (int y = 20; y < 40; ++y)
        for (int x = 5 * k; x < 5 * k + 20; ++x) picture.set(x, y, 250, 200, 40);
      video.write(picture);
    }
    EXPECT_THROW(video.write(RgbImage(100, 60, 0)), ConfigError);
    video.close();
    EXPECT_FALSE(video.codec().empty());
  }
  const Probe p = probe(path);
  EXPECT_EQ(p.frames, 12);
  EXPECT_EQ(p.width, 102);
  EXPECT_EQ(p.height, 62);
  std::filesystem::remove(path);
}

TEST(Video, AnUnwritablePathIsAnIoError) {
  EXPECT_THROW(Mp4Writer("/nonexistent-folder/x.mp4", 64, 64, 25.0), IoError);
  EXPECT_THROW(Mp4Writer(temp_file("bad.mp4"), 0, 64, 25.0), ConfigError);
}

TEST(Overlay, ShapesAreDrawnWhereAsked) {
  RgbImage picture(40, 40, 0);
  draw_overlay(picture, 20.0, 20.0, OverlayShape::kCross, {0, 255, 0}, 8);
  EXPECT_GT(picture.pixels[picture.offset(20, 20) + 1], 100);  // the cross's centre
  EXPECT_EQ(picture.pixels[picture.offset(5, 5) + 1], 0);
  draw_overlay(picture, 10.0, 30.0, OverlayShape::kSquare, {255, 0, 0}, 6);
  EXPECT_GT(picture.pixels[picture.offset(7, 30)], 100);  // the square's left edge
  EXPECT_EQ(picture.pixels[picture.offset(10, 30)], 0);   // hollow
}

}  // namespace
}  // namespace evmocap::eval
