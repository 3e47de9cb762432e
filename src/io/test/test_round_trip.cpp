// Writing events in any writable format and reading them back gives every event exactly.

#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>
#include <evmocap/io/event_writer.hpp>

#include "test_support.hpp"

namespace evmocap::io {
namespace {

using test::random_stream;
using test::StreamShape;
using test::TempDir;

struct Case {
  const char* name;
  FileFormat format;
  SensorGeometry geometry;
  bool keeps_trigger_values;  ///< false where the format stores triggers without their edge
  bool keeps_triggers;
  bool text_microseconds{false};
};

std::ostream& operator<<(std::ostream& os, const Case& c) {
  return os << c.name;
}

class WriterRoundTrip : public ::testing::TestWithParam<Case> {};

EventRecording write_and_read(const Case& c, const EventBuffer& events,
                              const std::vector<Trigger>& triggers, TempDir& dir,
                              std::size_t batch = 777) {
  WriterOptions options;
  options.geometry = c.geometry;
  options.text_microseconds = c.text_microseconds;
  options.aedat4_packet_events = 1000;
  const auto path = dir / (std::string("out.") + c.name);
  {
    const auto writer = open_event_writer(path, c.format, options);
    writer->write_triggers(triggers);
    for (std::size_t i = 0; i < events.size(); i += batch) {
      writer->write(EventSpan(events).subspan(i, std::min(batch, events.size() - i)));
    }
    writer->close();
    EXPECT_EQ(writer->events_written(), events.size());
  }
  ReaderOptions read_options;
  read_options.batch_events = 1000;  // many batches, to exercise the resumption of decoders
  read_options.format = c.format;
  return read_all_events(path, read_options);
}

TEST_P(WriterRoundTrip, PreservesEveryEventOfGeneratedStreams) {
  const Case c = GetParam();
  TempDir dir;
  const std::vector<StreamShape> shapes = {
      {c.geometry, 0, 30000, 40, 0.2, 0.0, 0},
      {c.geometry, 1633953690975950, 30000, 5, 0.5, 0.0, 0},    // Unix µs, dense bursts
      {c.geometry, -25000000, 8000, 200, 0.1, 0.001, 9000000},  // negative, 9 s gaps
      {c.geometry, 16777000, 8000, 30, 0.3, 0.002, 20000000},   // gaps across 2^24 µs wraps
  };
  std::uint64_t seed = 1;
  for (const StreamShape& shape : shapes) {
    const EventBuffer events = random_stream(seed++, shape);
    const std::vector<Trigger> triggers{
        {events[10].t_us, 0, 1}, {events[5000].t_us, 0, 0}, {events.back().t_us, 0, 1}};
    const EventRecording back = write_and_read(c, events, triggers, dir);
    ASSERT_EQ(back.events.size(), events.size()) << "shape t0 " << shape.t0_us;
    for (std::size_t i = 0; i < events.size(); ++i) {
      ASSERT_EQ(back.events[i], events[i]) << "event " << i << " of shape t0 " << shape.t0_us;
    }
    EXPECT_EQ(back.counters.dropped(), 0u);
    EXPECT_EQ(back.counters.time_clamped, 0u);
    if (c.keeps_triggers) {
      ASSERT_EQ(back.triggers.size(), triggers.size());
      for (std::size_t i = 0; i < triggers.size(); ++i) {
        EXPECT_EQ(back.triggers[i].t_us, triggers[i].t_us);
        if (c.keeps_trigger_values) {
          EXPECT_EQ(back.triggers[i].value, triggers[i].value);
        }
      }
    }
    if (c.format != FileFormat::kText) {
      ASSERT_TRUE(back.info.geometry);
      EXPECT_EQ(*back.info.geometry, c.geometry);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Formats, WriterRoundTrip,
    ::testing::Values(Case{"txt", FileFormat::kText, {640, 480}, false, false},
                      Case{"us.txt", FileFormat::kText, {1280, 720}, false, false, true},
                      Case{"evt3.raw", FileFormat::kEvt3, {1280, 720}, true, true},
                      Case{"evt3_small.raw", FileFormat::kEvt3, {128, 128}, true, true},
                      Case{"evt2.raw", FileFormat::kEvt2, {640, 480}, true, true},
                      Case{"dat", FileFormat::kDat, {640, 480}, false, false},
                      Case{"aedat4", FileFormat::kAedat4, {346, 260}, true, true},
                      Case{"dvs128.aedat", FileFormat::kAedat2, {128, 128}, false, true},
                      Case{"davis.aedat", FileFormat::kAedat2, {346, 260}, true, true}),
    [](const ::testing::TestParamInfo<Case>& parameter) {
      std::string name = parameter.param.name;
      for (char& ch : name)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return name;
    });

TEST(WriterRoundTrip, RealRecordingsSurviveEveryWriter) {
  TempDir dir;
  for (const char* name : {"prophesee-gen3-sparklers.evt2.raw", "davis346-multistream.aedat4",
                           "ros1-eventpacket-evt3.bag"}) {
    const EventRecording original = read_all_events(test::real_file(name));
    for (const Case c :
         {Case{"txt", FileFormat::kText, *original.info.geometry, false, false},
          Case{"raw", FileFormat::kEvt3, *original.info.geometry, true, true},
          Case{"dat", FileFormat::kDat, *original.info.geometry, false, false},
          Case{"aedat4", FileFormat::kAedat4, *original.info.geometry, true, true}}) {
      const EventRecording back = write_and_read(c, original.events, original.triggers, dir, 65536);
      ASSERT_EQ(back.events, original.events) << name << " via " << c.name;
      if (c.keeps_triggers) {
        // AEDAT 4 trigger packets name only signal or generator, not the channel number.
        ASSERT_EQ(back.triggers.size(), original.triggers.size());
        for (std::size_t i = 0; i < back.triggers.size(); ++i) {
          ASSERT_EQ(back.triggers[i].t_us, original.triggers[i].t_us);
          ASSERT_EQ(back.triggers[i].value, original.triggers[i].value);
          if (c.format != FileFormat::kAedat4) {
            ASSERT_EQ(back.triggers[i].channel, original.triggers[i].channel);
          }
        }
      }
    }
  }
}

TEST(EventWriter, RejectsEventsOutOfOrderOrOutsideTheSensor) {
  TempDir dir;
  WriterOptions options;
  options.geometry = SensorGeometry{100, 100};
  for (const FileFormat format : {FileFormat::kText, FileFormat::kEvt3, FileFormat::kEvt2,
                                  FileFormat::kDat, FileFormat::kAedat4}) {
    const auto writer = open_event_writer(dir / "out", format, options);
    writer->write(EventBuffer{{10, 1, 1, kOn}});
    EXPECT_THROW(writer->write(EventBuffer{{9, 1, 1, kOn}}), ConfigError) << to_string(format);
    EXPECT_THROW(writer->write(EventBuffer{{11, 100, 1, kOn}}), ConfigError) << to_string(format);
  }
}

TEST(EventWriter, NeedsASensorSizeThatTheFormatCanHold) {
  TempDir dir;
  EXPECT_THROW(
      static_cast<void>(open_event_writer(dir / "a.raw", FileFormat::kEvt3, WriterOptions{})),
      ConfigError);
  WriterOptions big;
  big.geometry = SensorGeometry{4096, 100};
  EXPECT_THROW(static_cast<void>(open_event_writer(dir / "a.raw", FileFormat::kEvt3, big)),
               ConfigError);
  WriterOptions odd;
  odd.geometry = SensorGeometry{300, 200};
  EXPECT_THROW(static_cast<void>(open_event_writer(dir / "a.aedat", FileFormat::kAedat2, odd)),
               ConfigError);
  EXPECT_THROW(static_cast<void>(open_event_writer(dir / "a.bag", FileFormat::kRosbag1, odd)),
               ConfigError);
  EXPECT_FALSE(can_write(FileFormat::kRosbag2Mcap));
}

TEST(EventWriter, LeavesNothingBehindUnlessClosed) {
  TempDir dir;
  WriterOptions options;
  options.geometry = SensorGeometry{64, 64};
  {
    const auto writer = open_event_writer(dir / "abandoned.raw", FileFormat::kEvt3, options);
    writer->write(EventBuffer{{1, 1, 1, kOn}});
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
  {
    const auto writer = open_event_writer(dir / "kept.raw", FileFormat::kEvt3, options);
    writer->write(EventBuffer{{1, 1, 1, kOn}});
    writer->close();
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "kept.raw"));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST(EventWriter, DropsTriggersOnlyWhereTheFormatHasNone) {
  TempDir dir;
  WriterOptions options;
  options.geometry = SensorGeometry{64, 64};
  const auto dat = open_event_writer(dir / "a.dat", FileFormat::kDat, options);
  dat->write_triggers(std::vector<Trigger>{{5, 0, 1}});
  dat->close();
  EXPECT_EQ(dat->triggers_dropped(), 1u);
  const auto raw = open_event_writer(dir / "a.raw", FileFormat::kEvt3, options);
  raw->write_triggers(std::vector<Trigger>{{5, 0, 1}});
  raw->close();
  EXPECT_EQ(raw->triggers_written(), 1u);
  EXPECT_EQ(read_all_events(dir / "a.raw").triggers.size(), 1u);
}

}  // namespace
}  // namespace evmocap::io
