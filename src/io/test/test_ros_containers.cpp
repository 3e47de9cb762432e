// ROS 1 bags, MCAP and ROS 2 sqlite bags carrying dvs_msgs/EventArray and EventPacket,
// built here (no real file of these kinds is available).

#include <bzlib.h>
#include <gtest/gtest.h>
#include <lz4frame.h>
#include <sqlite3.h>
#include <zstd.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/event_reader.hpp>

#include "test_builders.hpp"

namespace evmocap::io {
namespace {

using test::Bytes;
using test::cdr_event_array;
using test::cdr_string;
using test::mcap_file;

const EventBuffer& kEvents = test::kArrayEvents;

// Message bodies -----------------------------------------------------------------------------
std::vector<std::uint8_t> ros1_event_array(const EventBuffer& events) {
  Bytes b;
  b.u32(0).u32(1).u32(0).u32(4).text("cam0");  // header: seq, stamp, frame_id
  b.u32(260).u32(346).u32(static_cast<std::uint32_t>(events.size()));
  for (const Event& e : events) {
    b.u16(e.x)
        .u16(e.y)
        .u32(static_cast<std::uint32_t>(e.t_us / 1000000))
        .u32(static_cast<std::uint32_t>(e.t_us % 1000000 * 1000))
        .u8(e.polarity);
  }
  return b.data;
}

std::vector<std::uint8_t> cdr_event_packet(const std::string& encoding, std::uint64_t time_base_ns,
                                           const std::vector<std::uint8_t>& payload) {
  Bytes b;
  b.u8(0).u8(1).u8(0).u8(0);
  b.i32(1).u32(0);
  cdr_string(b, "cam0");
  b.align(4).u32(260).u32(346);
  b.align(8).u64(7).u64(time_base_ns);
  cdr_string(b, encoding);
  b.u8(0);
  b.align(4).u32(static_cast<std::uint32_t>(payload.size())).bytes(payload);
  return b.data;
}

/// libcaer polarity records {u32 data, i32 t_us}.
std::vector<std::uint8_t> libcaer_payload(
    const std::vector<std::pair<Event, std::int32_t>>& records) {
  Bytes b;
  for (const auto& [e, t] : records)
    b.u32(std::uint32_t{e.x} << 17 | std::uint32_t{e.y} << 2 | std::uint32_t{e.polarity} << 1 | 1u)
        .i32(t);
  return b.data;
}

// ROS 1 bag ------------------------------------------------------------------------------------
void field(Bytes& b, const std::string& name, const std::vector<std::uint8_t>& value) {
  b.u32(static_cast<std::uint32_t>(name.size() + 1 + value.size())).text(name + "=").bytes(value);
}
std::vector<std::uint8_t> text_value(const std::string& s) {
  return {s.begin(), s.end()};
}
template <typename T>
std::vector<std::uint8_t> number_value(T v) {
  std::vector<std::uint8_t> out(sizeof(T));
  std::memcpy(out.data(), &v, sizeof(T));
  return out;
}

void record(Bytes& out, const Bytes& header, const std::vector<std::uint8_t>& data) {
  out.u32(static_cast<std::uint32_t>(header.data.size())).bytes(header.data);
  out.u32(static_cast<std::uint32_t>(data.size())).bytes(data);
}

void connection(Bytes& out, std::uint32_t conn, const std::string& topic, const std::string& type) {
  Bytes h, d;
  field(h, "op", {0x07});
  field(h, "conn", number_value(conn));
  field(h, "topic", text_value(topic));
  field(d, "topic", text_value(topic));
  field(d, "type", text_value(type));
  field(d, "md5sum", text_value("*"));
  record(out, h, d.data);
}

void message(Bytes& out, std::uint32_t conn, const std::vector<std::uint8_t>& data) {
  Bytes h;
  field(h, "op", {0x02});
  field(h, "conn", number_value(conn));
  field(h, "time", number_value(std::uint64_t{0}));
  record(out, h, data);
}

std::vector<std::uint8_t> ros1_bag(const std::string& compression) {
  Bytes inner;
  connection(inner, 0, "/camera/image", "sensor_msgs/Image");
  connection(inner, 1, "/dvs/events", "dvs_msgs/EventArray");
  message(inner, 0, {1, 2, 3});
  message(inner, 1, ros1_event_array(EventBuffer(kEvents.begin(), kEvents.begin() + 2)));
  message(inner, 1, ros1_event_array(EventBuffer(kEvents.begin() + 2, kEvents.end())));
  std::vector<std::uint8_t> data = inner.data;
  if (compression == "bz2") {
    unsigned length = static_cast<unsigned>(data.size() * 2 + 600);
    std::vector<char> out(length);
    BZ2_bzBuffToBuffCompress(out.data(), &length, reinterpret_cast<char*>(data.data()),
                             static_cast<unsigned>(data.size()), 9, 0, 0);
    data.assign(out.begin(), out.begin() + length);
  } else if (compression == "lz4") {
    std::vector<std::uint8_t> out(LZ4F_compressFrameBound(data.size(), nullptr));
    out.resize(LZ4F_compressFrame(out.data(), out.size(), data.data(), data.size(), nullptr));
    data = out;
  }
  Bytes bag;
  bag.text("#ROSBAG V2.0\n");
  Bytes bag_header;
  field(bag_header, "op", {0x03});
  field(bag_header, "index_pos", number_value(std::uint64_t{0}));
  record(bag, bag_header, std::vector<std::uint8_t>(64, ' '));
  Bytes chunk_header;
  field(chunk_header, "op", {0x05});
  field(chunk_header, "compression", text_value(compression));
  field(chunk_header, "size", number_value(static_cast<std::uint32_t>(inner.data.size())));
  record(bag, chunk_header, data);
  return bag.data;
}

EventRecording read_bytes(const std::vector<std::uint8_t>& bytes, const std::string& name,
                          ReaderOptions options = {}) {
  test::TempDir dir;
  test::write_file(dir / name, bytes);
  return read_all_events(dir / name, options);
}

TEST(Rosbag1, ReadsEventArraysInEveryChunkCompression) {
  for (const std::string compression : {"none", "bz2", "lz4"}) {
    const auto r = read_bytes(ros1_bag(compression), "a.bag");
    EXPECT_EQ(r.info.topic, "/dvs/events") << compression;
    EXPECT_EQ(*r.info.geometry, (SensorGeometry{346, 260}));
    EXPECT_EQ(r.events, kEvents) << compression;
    EXPECT_EQ(r.counters.packets, 2u);
  }
}

TEST(Rosbag1, TopicSelectionAndMissingTopics) {
  ReaderOptions options;
  options.topic = "/dvs/events";
  EXPECT_EQ(read_bytes(ros1_bag("none"), "a.bag", options).events, kEvents);
  options.topic = "/nothing";
  try {
    read_bytes(ros1_bag("none"), "a.bag", options);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("no event topic named '/nothing'"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("/camera/image [sensor_msgs/Image]"), std::string::npos)
        << e.what();
  }
}

TEST(Mcap, ReadsCdrEventArraysInPlainAndZstdChunks) {
  for (const bool zstd : {false, true}) {
    const auto r = read_bytes(mcap_file(zstd), "a.mcap");
    EXPECT_EQ(r.info.format, FileFormat::kRosbag2Mcap);
    EXPECT_EQ(r.info.topic, "/dvs/events");
    EXPECT_EQ(r.events, kEvents) << "zstd " << zstd;
  }
}

// ROS 2 sqlite -------------------------------------------------------------------------------
void sqlite_bag(const std::filesystem::path& path, const std::string& type,
                const std::vector<std::vector<std::uint8_t>>& messages) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_exec(db,
               "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
               " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
               "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
               " timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
               "INSERT INTO topics VALUES(1, '/imu', 'sensor_msgs/msg/Imu', 'cdr', '');",
               nullptr, nullptr, nullptr);
  sqlite3_stmt* topic = nullptr;
  sqlite3_prepare_v2(db, "INSERT INTO topics VALUES(2, '/events', ?, 'cdr', '')", -1, &topic,
                     nullptr);
  sqlite3_bind_text(topic, 1, type.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_step(topic);
  sqlite3_finalize(topic);
  sqlite3_stmt* insert = nullptr;
  sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES(2, 0, ?)", -1,
                     &insert, nullptr);
  for (const auto& m : messages) {
    sqlite3_bind_blob(insert, 1, m.data(), static_cast<int>(m.size()), SQLITE_TRANSIENT);
    sqlite3_step(insert);
    sqlite3_reset(insert);
  }
  sqlite3_finalize(insert);
  sqlite3_close(db);
}

TEST(Rosbag2Sqlite, ReadsLibcaerPacketsWithRolloverInsideAMessage) {
  test::TempDir dir;
  const std::uint64_t base_ns = 1700000000000000000ull;
  const auto first =
      libcaer_payload({{Event{0, 1, 2, kOn}, 2147483000}, {Event{0, 3, 4, kOff}, 100}});
  // The driver carries the high part of sensor time in time_base from message to message.
  const auto second = libcaer_payload({{Event{0, 5, 6, kOn}, 200}});
  const std::uint64_t second_base_ns = base_ns + (std::uint64_t{1} << 31) * 1000u;
  sqlite_bag(dir / "bag.db3", "event_camera_msgs/msg/EventPacket",
             {cdr_event_packet("libcaer", base_ns, first),
              cdr_event_packet("libcaer", second_base_ns, second)});
  const auto r = read_all_events(dir / "bag.db3");
  EXPECT_EQ(r.info.topic, "/events");
  EXPECT_EQ(r.info.encoding, "libcaer");
  ASSERT_EQ(r.events.size(), 3u);
  const std::int64_t base_us = static_cast<std::int64_t>(base_ns / 1000);
  EXPECT_EQ(r.events[0], (Event{base_us + 2147483000, 1, 2, kOn}));
  EXPECT_EQ(r.events[1],
            (Event{base_us + (std::int64_t{1} << 31) + 100, 3, 4, kOff}));  // rolled over
  EXPECT_EQ(r.events[2].t_us, base_us + (std::int64_t{1} << 31) + 200);
}

TEST(Rosbag2Sqlite, Evt3PayloadsKeepTheRawTimesAcrossATimeLowSteppingBack) {
  // As a Gen4.1 camera's driver writes them: the first message ends on a TIME_LOW that ran
  // ahead with no event after it, the second starts behind it. The events' own times are in
  // order and are kept; only one that would go before the one before it is clamped.
  const auto words = [](std::initializer_list<std::uint16_t> list) {
    Bytes b;
    for (const std::uint16_t w : list) b.u16(w);
    return b.data;
  };
  const std::uint16_t high = 0x8000 | 5, y = 0x0000 | 7;
  const auto low = [](std::uint16_t t) { return static_cast<std::uint16_t>(0x6000 | t); };
  const auto x = [](std::uint16_t v) { return static_cast<std::uint16_t>(0x2000 | 0x0800 | v); };
  const auto first = words({high, low(100), y, x(1), low(111)});  // nothing at 111
  const auto second = words({low(103), x(2), low(104), x(3), low(101), x(4)});
  test::TempDir dir;
  sqlite_bag(dir / "bag.db3", "event_camera_msgs/msg/EventPacket",
             {cdr_event_packet("evt3", 0, first), cdr_event_packet("evt3", 0, second)});
  const auto r = read_all_events(dir / "bag.db3");
  ASSERT_EQ(r.events.size(), 4u);
  const std::int64_t base = 5 << 12;
  EXPECT_EQ(r.events[0].t_us, base + 100);
  EXPECT_EQ(r.events[1].t_us, base + 103) << "not 111";
  EXPECT_EQ(r.events[2].t_us, base + 104);
  EXPECT_EQ(r.events[3].t_us, base + 104) << "101 would go back: clamped";
  EXPECT_EQ(r.counters.time_clamped, 1u);
}

TEST(Rosbag2Sqlite, ReadsCdrEventArraysFromFileAndFromMemory) {
  test::TempDir dir;
  sqlite_bag(dir / "bag.db3", "dvs_msgs/msg/EventArray", {cdr_event_array(kEvents)});
  EXPECT_EQ(read_all_events(dir / "bag.db3").events, kEvents);
  const std::vector<std::uint8_t> bytes = test::read_file(dir / "bag.db3");
  const auto reader = open_event_reader(ByteReader::from_memory(bytes, "memory bag"));
  EventBuffer events;
  while (const auto batch = reader->next())
    events.insert(events.end(), batch->events.begin(), batch->events.end());
  EXPECT_EQ(events, kEvents);
  EXPECT_EQ(reader->info().format, FileFormat::kRosbag2Sqlite);
}

TEST(Rosbag2Sqlite, UnsupportedEncodingIsAClearError) {
  test::TempDir dir;
  sqlite_bag(dir / "bag.db3", "event_camera_msgs/msg/EventPacket",
             {cdr_event_packet("mono", 0, {1, 2, 3, 4})});
  try {
    static_cast<void>(read_all_events(dir / "bag.db3"));
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("unsupported event encoding 'mono'"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("(message id 1)"), std::string::npos) << e.what();
  }
}

TEST(Rosbag2Sqlite, NotABagIsAClearError) {
  test::TempDir dir;
  sqlite3* db = nullptr;
  sqlite3_open((dir / "other.db3").c_str(), &db);
  sqlite3_exec(db, "CREATE TABLE t(x INTEGER);", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_THROW(static_cast<void>(read_all_events(dir / "other.db3")), FormatError);
}

}  // namespace
}  // namespace evmocap::io
