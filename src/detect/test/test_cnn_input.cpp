#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_dataset.hpp>
#include <evmocap/detect/cnn_input.hpp>
#include <evmocap/detect/cnn_model_file.hpp>
#include <random>
#include <string>
#include <vector>

namespace evmocap::detect {
namespace {

struct Frame {
  std::int64_t t_end_us;
  std::size_t events;
  int width;
  int height;
  std::vector<float> values;
  [[nodiscard]] float at(int channel, int row, int column) const {
    return values[(static_cast<std::size_t>(channel) * static_cast<std::size_t>(height) +
                   static_cast<std::size_t>(row)) *
                      static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(column)];
  }
};

std::vector<Frame> frames_of(const CnnInputConfig& config, const std::vector<Event>& events) {
  CnnInput input(config);
  std::vector<Frame> frames;
  const auto keep = [&](const CnnFrame& f) {
    frames.push_back({f.t_end_us, f.events, f.width, f.height, {f.values.begin(), f.values.end()}});
  };
  input.push(events, keep);
  input.flush(keep);
  return frames;
}

float expected(double count) {
  return static_cast<float>(std::log1p(count) / std::log(256.0));
}

CnnInputConfig small_config() {
  CnnInputConfig config;
  config.sensor = {64, 48};
  config.window_us = 20000;
  config.downscale = 4;
  return config;
}

TEST(CnnInput, CountsEachPolarityPerCellLogCompressed) {
  std::vector<Event> events;
  for (int i = 0; i < 15; ++i)  // 15 ON events in cell (2, 1), over its 4 x 4 pixels
    events.push_back({1000 + i, static_cast<std::uint16_t>(8 + i % 4),
                      static_cast<std::uint16_t>(4 + i / 4), kOn});
  for (int i = 0; i < 3; ++i)
    events.push_back({2000 + i, 63, 47, kOff});  // the last cell, of a sensor 64 x 48
  const auto frames = frames_of(small_config(), events);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].t_end_us, 20000);
  EXPECT_EQ(frames[0].events, 18u);
  EXPECT_EQ(frames[0].width, 16);
  EXPECT_EQ(frames[0].height, 12);
  EXPECT_FLOAT_EQ(frames[0].at(0, 1, 2), expected(15));
  EXPECT_FLOAT_EQ(frames[0].at(1, 1, 2), 0.0f);
  EXPECT_FLOAT_EQ(frames[0].at(1, 11, 15), expected(3));
  EXPECT_FLOAT_EQ(frames[0].at(0, 11, 15), 0.0f);
}

TEST(CnnInput, AFlickeringPixelChangesPolarityAndRepeatsItsBladePassPeriod) {
  // Pixel (20, 20): a 400 Hz flicker (ON, then OFF 1.25 ms later), 2.5 ms a period, for 20 ms.
  // Pixel (40, 20): an edge passing, eight ON events and no change of polarity.
  std::vector<Event> events;
  for (int k = 0; k < 8; ++k) {
    events.push_back({40000 + k * 2500, 20, 20, kOn});
    events.push_back({40000 + k * 2500 + 10, 40, 20, kOn});
    events.push_back({40000 + k * 2500 + 1250, 20, 20, kOff});
  }
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  const auto frames = frames_of(small_config(), events);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].t_end_us, 60000);
  // 16 events, 15 of them after one of the other polarity.
  EXPECT_FLOAT_EQ(frames[0].at(2, 5, 5), expected(15));
  // A rise is an ON after an OFF: ON events 2 to 8. The first rise's period reaches back to
  // time 0 (out of the band); rises 2 to 6 repeat 2.5 ms, in the band: 5 votes.
  EXPECT_FLOAT_EQ(frames[0].at(3, 5, 5), expected(5));
  EXPECT_FLOAT_EQ(frames[0].at(0, 5, 10), expected(8));
  EXPECT_FLOAT_EQ(frames[0].at(2, 5, 10), 0.0f);
  EXPECT_FLOAT_EQ(frames[0].at(3, 5, 10), 0.0f);
}

TEST(CnnInput, CountsAreScaledToATwentyMillisecondWindow) {
  CnnInputConfig config = small_config();
  config.window_us = 10000;
  std::vector<Event> events;
  for (int i = 0; i < 5; ++i) events.push_back({100 + i, 0, 0, kOn});
  const auto frames = frames_of(config, events);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_FLOAT_EQ(frames[0].at(0, 0, 0), expected(10));
}

TEST(CnnInput, WindowsWithoutEventsMakeNoFrameAndAGapIsSkipped) {
  std::vector<Event> events{{5000, 1, 1, kOn}, {1'000'005'000, 2, 2, kOff}};
  const auto frames = frames_of(small_config(), events);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].t_end_us, 20000);
  EXPECT_EQ(frames[1].t_end_us, 1'000'020'000);
  // The second frame holds only its own event: counts are cleared between windows.
  EXPECT_FLOAT_EQ(frames[1].at(0, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(frames[1].at(1, 0, 0), expected(1));
}

TEST(CnnInput, APhaseShiftsTheWindows) {
  CnnInputConfig config = small_config();
  config.phase_us = 10000;
  std::vector<Event> events{
      {5000, 1, 1, kOn}, {15000, 1, 1, kOn}, {29999, 1, 1, kOn}, {30000, 1, 1, kOn}};
  const auto frames = frames_of(config, events);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].t_end_us, 10000);
  EXPECT_EQ(frames[1].t_end_us, 30000);
  EXPECT_EQ(frames[1].events, 2u);
  EXPECT_EQ(frames[2].t_end_us, 50000);
  config.phase_us = config.window_us;
  EXPECT_THROW(CnnInput{config}, ConfigError);
}

TEST(CnnInput, EventsOffTheSensorAreCountedAndLeftOut) {
  CnnInput input(small_config());
  std::vector<Event> events{{10, 64, 0, kOn}, {11, 0, 48, kOn}, {12, 3, 3, kOn}};
  std::size_t frames = 0;
  const auto count = [&](const CnnFrame& f) {
    ++frames;
    EXPECT_EQ(f.events, 1u);
  };
  input.push(events, count);
  input.flush(count);
  EXPECT_EQ(frames, 1u);
  EXPECT_EQ(input.off_sensor_events(), 2u);
}

TEST(CnnInput, RefusesSettingsThatAreNotOnes) {
  CnnInputConfig config = small_config();
  config.sensor = {};
  EXPECT_THROW(CnnInput{config}, ConfigError);
  config = small_config();
  config.window_us = 0;
  EXPECT_THROW(CnnInput{config}, ConfigError);
  config = small_config();
  config.downscale = 0;
  EXPECT_THROW(CnnInput{config}, ConfigError);
  config = small_config();
  config.max_blade_pass_hz = config.min_blade_pass_hz;
  EXPECT_THROW(CnnInput{config}, ConfigError);
}

TEST(CnnDataset, WindowsTakeTheTruthOfTheirEndAndHiddenDronesAreIgnored) {
  // Truth at 50 Hz from 0 to 0.1 s; a drone in view until 0.06 s, half hidden at 0.04 s.
  std::vector<TruthBox> truths;
  for (int k = 0; k <= 3; ++k)
    truths.push_back({k * 20000, "a", {10, 10, 30, 30}, k == 2 ? 0.3 : 1.0});
  truths.push_back({100000, "b", {40, 10, 50, 20}, 1.0});
  std::vector<Event> events;
  for (std::int64_t t = 0; t < 140000; t += 500) events.push_back({t, 12, 12, kOn});
  CnnDataset dataset;
  CnnDatasetBuilder builder(dataset, small_config(), truths);
  builder.push(events);
  builder.flush();
  // Windows end at 20, 40, ..., 140 ms; the truth spans 0-100 ms (up to 110 ms with the half
  // window), so 120 and 140 ms are left out.
  ASSERT_EQ(builder.added(), 5u);
  ASSERT_EQ(dataset.samples.size(), 5u);
  EXPECT_EQ(dataset.width, 16);
  EXPECT_EQ(dataset.samples[0].boxes.size(), 1u);
  EXPECT_EQ(dataset.samples[1].boxes.size(), 0u);
  EXPECT_EQ(dataset.samples[1].ignored.size(), 1u);
  EXPECT_EQ(dataset.samples[2].boxes.size(), 1u);
  EXPECT_EQ(dataset.samples[3].boxes.size(), 0u);  // 80 ms: nobody in view
  EXPECT_EQ(dataset.samples[4].boxes.size(), 1u);
  EXPECT_EQ(dataset.samples[4].boxes[0].x_min_px, 40.0);
  EXPECT_EQ(dataset.samples[0].input.size(), 4u * 16u * 12u);
  // 40 ON events at one pixel: log(41) / log(256) x 200.
  EXPECT_EQ(dataset.samples[0].input[3 * 16 + 3], 134);

  CnnInputConfig other = small_config();
  other.sensor = {128, 128};
  EXPECT_THROW(CnnDatasetBuilder(dataset, other, truths), ConfigError);
}

TEST(CnnModelFile, HeaderRoundTripsAndBadHeadersAreClearErrors) {
  CnnModelHeader header;
  header.sensor = {640, 480};
  header.training_json = R"({"seed":3})";
  const std::string bytes = serialise_cnn_model_header(header) + "WEIGHTS";
  std::size_t offset = 0;
  const CnnModelHeader back = parse_cnn_model_header(bytes, "m", offset);
  EXPECT_EQ(back.sensor, header.sensor);
  EXPECT_EQ(back.downscale, 4);
  EXPECT_EQ(back.window_us, 20000);
  EXPECT_EQ(back.width, 24);
  EXPECT_EQ(back.training_json, R"({"seed":3})");
  EXPECT_EQ(bytes.substr(offset), "WEIGHTS");

  const auto message_of = [](const std::string& text) {
    std::size_t unused = 0;
    try {
      (void)parse_cnn_model_header(text, "model.bin", unused);
    } catch (const FormatError& e) {
      EXPECT_EQ(e.file(), "model.bin");
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message_of("PK\x03\x04 a zip").find("not an evmocap CNN detector model"),
            std::string::npos);
  EXPECT_NE(message_of("").find("not an evmocap CNN detector model"), std::string::npos);
  EXPECT_NE(message_of("evmocap-cnn-detector\n{\"format_version\": 1").find("cut short"),
            std::string::npos);
  EXPECT_NE(message_of("evmocap-cnn-detector\n{nope}\n").find("not JSON"), std::string::npos);
  std::string other_version = serialise_cnn_model_header(header);
  other_version.replace(other_version.find("\"format_version\":1"), 18, "\"format_version\":7");
  EXPECT_NE(message_of(other_version).find("format version 7; this evmocap reads version 1"),
            std::string::npos);
  std::string no_size = serialise_cnn_model_header(header);
  no_size.replace(no_size.find("\"sensor_width_px\""), 17, "\"sensor_wide_px\"");
  EXPECT_NE(message_of(no_size).find("no 'sensor_width_px'"), std::string::npos);
  std::string float_size = serialise_cnn_model_header(header);
  float_size.replace(float_size.find("\"downscale\":4"), 13, "\"downscale\":1e300");
  EXPECT_NE(message_of(float_size).find("bad 'downscale'"), std::string::npos);
}

}  // namespace
}  // namespace evmocap::detect
