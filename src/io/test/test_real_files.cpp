// Every real recording in ../shared/data/real decodes to exactly the figures of its README.

#include <gtest/gtest.h>

#include <evmocap/core/event_slicing.hpp>
#include <evmocap/core/event_statistics.hpp>
#include <evmocap/io/event_reader.hpp>

#include "test_support.hpp"

namespace evmocap::io {
namespace {

using test::real_file;

struct Decoded {
  EventRecording recording;
  EventStatistics stats;
  std::uint64_t rising_triggers{0};
};

Decoded decode(const std::string& name) {
  Decoded d;
  d.recording = read_all_events(real_file(name));
  d.stats.add(d.recording.events);
  for (const Trigger& t : d.recording.triggers) d.rising_triggers += t.value;
  return d;
}

TEST(RealFiles, ProphesseGen3Evt2) {
  const Decoded d = decode("prophesee-gen3-sparklers.evt2.raw");
  EXPECT_EQ(d.recording.info.format, FileFormat::kEvt2);
  ASSERT_TRUE(d.recording.info.geometry);
  EXPECT_EQ(*d.recording.info.geometry, (SensorGeometry{640, 480}));  // from hal_plugin_gen3_fx3
  EXPECT_EQ(d.stats.count(), 521252u);
  EXPECT_EQ(d.stats.on(), 185861u);
  EXPECT_EQ(d.stats.off(), 335391u);
  EXPECT_EQ(d.stats.t_first_us(), 913716224);
  EXPECT_EQ(d.stats.t_last_us(), 913812095);
  EXPECT_EQ(d.stats.x_min(), 0);
  EXPECT_EQ(d.stats.x_max(), 639);
  EXPECT_EQ(d.stats.y_min(), 0);
  EXPECT_EQ(d.stats.y_max(), 479);
  EXPECT_EQ(d.recording.counters.time_high_words, 5992u);
  EXPECT_EQ(d.recording.counters.dropped(), 0u);
  EXPECT_EQ(d.recording.counters.time_clamped, 0u);  // t is monotonic in the file itself
  EXPECT_TRUE(is_time_ordered(d.recording.events));
}

TEST(RealFiles, Davis346Aedat4) {
  const Decoded d = decode("davis346-multistream.aedat4");
  EXPECT_EQ(d.recording.info.format, FileFormat::kAedat4);
  ASSERT_TRUE(d.recording.info.geometry);
  EXPECT_EQ(*d.recording.info.geometry, (SensorGeometry{346, 260}));
  EXPECT_EQ(d.stats.count(), 117667u);
  EXPECT_EQ(d.stats.on(), 72363u);
  EXPECT_EQ(d.stats.off(), 45304u);
  EXPECT_EQ(d.stats.t_first_us(), 1633953690975950);
  EXPECT_EQ(d.stats.t_last_us(), 1633953691105949);
  EXPECT_EQ(d.stats.x_max(), 345);
  EXPECT_EQ(d.stats.y_max(), 259);
  EXPECT_EQ(d.recording.counters.packets, 13u);
  EXPECT_EQ(d.recording.counters.frame_packets, 3u);
  EXPECT_EQ(d.recording.counters.imu_packets, 13u);
  EXPECT_EQ(d.recording.counters.trigger_packets, 11u);
  EXPECT_EQ(d.recording.counters.dropped(), 0u);
  EXPECT_TRUE(is_time_ordered(d.recording.events));
}

class EventPacketEvt3Bags : public ::testing::TestWithParam<const char*> {};

TEST_P(EventPacketEvt3Bags, DecodeToTheReadmeFigures) {
  const Decoded d = decode(GetParam());
  EXPECT_EQ(d.recording.info.topic, "/event_camera/events");
  EXPECT_EQ(d.recording.info.encoding, "evt3");
  EXPECT_EQ(*d.recording.info.geometry, (SensorGeometry{640, 480}));
  EXPECT_EQ(d.recording.counters.packets, 517u);  // messages
  EXPECT_EQ(d.stats.off(), 218291u);
  EXPECT_EQ(d.stats.on(), 125183u);
  EXPECT_EQ(d.recording.triggers.size(), 4157u);
  EXPECT_EQ(d.rising_triggers, 2079u);
  EXPECT_EQ(d.recording.triggers.size() - d.rising_triggers, 2078u);
  EXPECT_TRUE(is_time_ordered(d.recording.events));
}

INSTANTIATE_TEST_SUITE_P(RealFiles, EventPacketEvt3Bags,
                         ::testing::Values("ros1-eventpacket-evt3.bag",
                                           "ros2-eventpacket-evt3.db3"));

TEST(RealFiles, Ros1AndRos2BagsHoldTheSameEvents) {
  const Decoded a = decode("ros1-eventpacket-evt3.bag");
  const Decoded b = decode("ros2-eventpacket-evt3.db3");
  EXPECT_EQ(a.recording.events, b.recording.events);
  EXPECT_EQ(a.recording.triggers, b.recording.triggers);
}

TEST(RealFiles, McapLibcaerCompressed) {
  const Decoded d = decode("ros2-eventpacket-libcaer.mcap");
  EXPECT_EQ(d.recording.info.format, FileFormat::kRosbag2Mcap);
  EXPECT_EQ(d.recording.info.encoding, "libcaer_cmp");
  EXPECT_EQ(d.recording.counters.packets, 100u);
  EXPECT_EQ(d.stats.off(), 360223u);  // event_camera_py's expected figures
  EXPECT_EQ(d.stats.on(), 211043u);
  EXPECT_EQ(d.recording.counters.dropped(), 0u);
  EXPECT_TRUE(is_time_ordered(d.recording.events));
}

TEST(RealFiles, Ros2Evt3WithTriggers) {
  const Decoded d = decode("ros2-evt3-trigger.db3");
  EXPECT_EQ(d.recording.counters.packets, 105u);
  EXPECT_EQ(d.stats.on(), 41439u);
  EXPECT_EQ(d.stats.off(), 41030u);
  EXPECT_EQ(d.recording.triggers.size(), 2u);
  EXPECT_TRUE(is_time_ordered(d.recording.events));
}

TEST(RealFiles, Ros2LibcaerRolloverStaysMonotonic) {
  const Decoded d = decode("ros2-libcaer-rollover.db3");
  EXPECT_EQ(d.recording.info.encoding, "libcaer");
  EXPECT_EQ(d.recording.counters.packets, 201u);
  EXPECT_EQ(d.stats.on(), 181908u);
  EXPECT_EQ(d.stats.off(), 152423u);
  EXPECT_TRUE(is_time_ordered(d.recording.events));
  EXPECT_EQ(d.recording.counters.time_clamped, 0u);  // monotonic without repairs
  // The rollover of the 31-bit µs counter must not show as a jump either way.
  std::int64_t largest_step = 0;
  for (std::size_t i = 1; i < d.recording.events.size(); ++i) {
    largest_step =
        std::max(largest_step, d.recording.events[i].t_us - d.recording.events[i - 1].t_us);
  }
  EXPECT_LT(largest_step, 100000);
}

}  // namespace
}  // namespace evmocap::io
