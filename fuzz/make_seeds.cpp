// Writes one small valid starting input per fuzz target into DIR/<target>/, from evmocap's own
// writers and the test builders (no real recording is copied).

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <evmocap/io/event_writer.hpp>
#include <iostream>

#include "test_builders.hpp"

namespace {

using namespace evmocap;
using namespace evmocap::io;

void write_with(FileFormat format, const std::filesystem::path& path, const EventBuffer& events,
                SensorGeometry geometry) {
  WriterOptions options;
  options.geometry = geometry;
  options.aedat4_packet_events = 64;
  const auto writer = open_event_writer(path, format, options);
  writer->write_triggers(std::vector<Trigger>{{events[3].t_us, 1, 1}});
  writer->write(events);
  writer->close();
}

std::vector<std::uint8_t> aedat3_seed(const EventBuffer& events) {
  test::Bytes b;
  b.text("#!AER-DAT3.1\r\n#Format: RAW\r\n#Source 1: DAVIS346B\r\n#!END-HEADER\r\n");
  b.u16(1)
      .u16(1)
      .i32(8)
      .i32(4)
      .i32(0)
      .i32(static_cast<std::int32_t>(events.size()))
      .i32(static_cast<std::int32_t>(events.size()))
      .i32(static_cast<std::int32_t>(events.size()));
  for (const Event& e : events) {
    b.u32(std::uint32_t{e.x} << 17 | std::uint32_t{e.y} << 2 | std::uint32_t{e.polarity} << 1 | 1u)
        .i32(static_cast<std::int32_t>(e.t_us));
  }
  b.u16(0).u16(1).i32(8).i32(4).i32(0).i32(1).i32(1).i32(1).u32(2u << 1 | 1u).i32(500);
  return b.data;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: evmocap_fuzz_seeds DIR\n";
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  test::StreamShape shape;
  shape.count = 300;
  shape.geometry = SensorGeometry{346, 260};
  const EventBuffer events = test::random_stream(7, shape);
  const auto seed_dir = [&](const std::string& target) {
    std::filesystem::create_directories(dir / target);
    return dir / target;
  };
  write_with(FileFormat::kText, seed_dir("fuzz_text") / "seed.txt", events, shape.geometry);
  write_with(FileFormat::kText, seed_dir("fuzz_text_simd") / "seed.txt", events, shape.geometry);
  write_with(FileFormat::kEvt3, seed_dir("fuzz_evt3") / "seed.raw", events, shape.geometry);
  write_with(FileFormat::kEvt3, seed_dir("fuzz_evt3_simd") / "seed.raw", events, shape.geometry);
  write_with(FileFormat::kEvt2, seed_dir("fuzz_evt2") / "seed.raw", events, shape.geometry);
  write_with(FileFormat::kDat, seed_dir("fuzz_dat") / "seed.dat", events, shape.geometry);
  write_with(FileFormat::kAedat4, seed_dir("fuzz_aedat4") / "seed.aedat4", events, shape.geometry);
  write_with(FileFormat::kAedat2, seed_dir("fuzz_aedat2") / "seed.aedat", events, shape.geometry);
  test::write_file(seed_dir("fuzz_aedat3") / "seed.aedat3", aedat3_seed(events));
  test::write_file(seed_dir("fuzz_mcap") / "plain.mcap", test::mcap_file(false));
  test::write_file(seed_dir("fuzz_mcap") / "zstd.mcap", test::mcap_file(true));
  test::write_file(
      seed_dir("fuzz_aedat4") / "zstd.aedat4",
      test::aedat4_file(test::fb::CompressionType::Zstd, {{1, 2, 3, true}, {2, 4, 5, false}}));
  // EVT 2.1: a TIME_HIGH and a vector word.
  test::Bytes evt21;
  evt21.text("% evt 2.1\n% format EVT21;height=720;width=1280\n% end\n");
  evt21.u64(std::uint64_t{8} << 60 | std::uint64_t{10} << 32)
      .u64(std::uint64_t{1} << 60 | std::uint64_t{64} << 43 | 0xF0F0F0F0u);
  test::write_file(seed_dir("fuzz_evt21") / "seed.raw", evt21.data);
  // A ROS 1 bag chunk with an EventArray; and the raw message for the message fuzzer.
  std::vector<std::uint8_t> array = test::cdr_event_array(test::kArrayEvents);
  array.insert(array.begin(), 0x03);  // EventArray, CDR
  test::write_file(seed_dir("fuzz_ros_messages") / "array.bin", array);
  test::write_file(seed_dir("fuzz_rosbag1") / "header.bag", std::string("#ROSBAG V2.0\n"));
  // A small ROS 2 sqlite bag with one CDR EventArray message.
  {
    const std::filesystem::path bag = seed_dir("fuzz_rosbag2") / "seed.db3";
    sqlite3* db = nullptr;
    sqlite3_open(bag.c_str(), &db);
    sqlite3_exec(db,
                 "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, "
                 "serialization_format TEXT,"
                 " offered_qos_profiles TEXT);"
                 "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp "
                 "INTEGER, data BLOB);"
                 "INSERT INTO topics VALUES(1, '/events', 'dvs_msgs/msg/EventArray', 'cdr', '');",
                 nullptr, nullptr, nullptr);
    const std::vector<std::uint8_t> message = test::cdr_event_array(test::kArrayEvents);
    sqlite3_stmt* insert = nullptr;
    sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES(1, 0, ?)", -1,
                       &insert, nullptr);
    sqlite3_bind_blob(insert, 1, message.data(), static_cast<int>(message.size()),
                      SQLITE_TRANSIENT);
    sqlite3_step(insert);
    sqlite3_finalize(insert);
    sqlite3_close(db);
  }
  test::write_file(
      seed_dir("fuzz_camera_yaml") / "ros.yaml",
      std::string(
          "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
          "  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\ndistortion_model: plumb_bob\n"
          "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.2, 0.05, 0, 0, 0]\n"));
  // fuzz_tracker: the LEDs' latencies (a byte each, cycled) and then noise events. Small and
  // even latencies; then latencies spread as an exponential of mean 40 us would.
  {
    std::vector<std::uint8_t> even(3000);
    for (std::size_t i = 0; i < even.size(); ++i) even[i] = static_cast<std::uint8_t>(i * 37 % 20);
    test::write_file(seed_dir("fuzz_tracker") / "even.bin", even);
    std::vector<std::uint8_t> spread(24000);
    std::uint32_t state = 12345;
    for (std::uint8_t& b : spread) {
      state = state * 1664525u + 1013904223u;
      const double uniform = (static_cast<double>(state >> 8) + 0.5) / 16777216.0;
      b = static_cast<std::uint8_t>(std::min(255.0, -40.0 * std::log(uniform)));
    }
    test::write_file(seed_dir("fuzz_tracker") / "spread.bin", spread);
  }
  // fuzz_pose: a square hovering 1.2 m over a DVS128, rows of four LEDs every 10 ms, with a
  // stale repeat, a jump and an LED not seen.
  {
    std::string csv = "t_s,body,marker,u_px,v_px\n";
    const double corners[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
    for (int row = 1; row <= 60; ++row) {
      const double t = 0.01 * row;
      for (int led = 0; led < 4; ++led) {
        const double u = 64.0 + 7.5 * corners[led][0] + 2.0 * std::sin(t * 3.0);
        const double v = 64.0 + 7.5 * corners[led][1] + 0.5 * std::cos(t * 5.0);
        csv += std::to_string(t) + ",quad," + std::to_string(led) + "," + std::to_string(u) + "," +
               std::to_string(row == 30 && led == 2 ? v + 25.0 : v) + "\n";
      }
    }
    csv += "0.61,quad,1,nan,nan\n0.62,quad,1,70.0,70.0\n0.63,quad,1,70.0,70.0\n";
    test::write_file(seed_dir("fuzz_pose") / "hover.csv", csv);
  }
  // fuzz_detect: a pixel blinking every 2 ms beside a few others, 4 bytes an event (time
  // step, x, y, polarity), after a first byte choosing settings; and a line of boxes.
  {
    std::vector<std::uint8_t> blink = {0};
    for (int n = 0; n < 400; ++n)
      for (int dx = 0; dx < 3; ++dx)
        blink.insert(blink.end(),
                     {static_cast<std::uint8_t>(dx == 0 ? 200 : 0),
                      static_cast<std::uint8_t>(10 + dx), 12, static_cast<std::uint8_t>(n % 2)});
    test::write_file(seed_dir("fuzz_detect") / "blink.bin", blink);
    test::write_file(seed_dir("fuzz_detect") / "boxes.csv",
                     std::string("0.02,a,1,2,30,40,0.9\n0.04,b,0,0,1,1,0.5\n"));
  }
  // fuzz_tello: a session as a host sends it, then state datagrams (SDK 2.0 and 1.3), a line each.
  test::write_file(seed_dir("fuzz_tello") / "session.txt",
                   std::string("command\ntakeoff\nrc 10 -20 30 -40\nspeed 50\ngo 50 0 20 60\n"
                               "cw 90\nup 20\nbattery?\nstop\nland\nemergency\n"
                               "mid:-1;x:-100;y:-100;z:-100;mpry:0,0,0;pitch:1;roll:-2;yaw:30;"
                               "vgx:3;vgy:0;vgz:-1;templ:60;temph:63;tof:90;h:80;bat:87;"
                               "baro:12.34;time:5;agx:1.00;agy:-2.00;agz:-999.00;\r\n\n"
                               "pitch:0;roll:0;yaw:0;vgx:0;vgy:0;vgz:0;templ:60;temph:63;tof:10;"
                               "h:0;bat:100;baro:0.00;time:0;agx:0.00;agy:0.00;agz:-1000.00;\r\n"));
  std::filesystem::copy_file(EVMOCAP_MISSION_DIR "/crossing-3.yaml",
                             seed_dir("fuzz_mission") / "crossing-3.yaml",
                             std::filesystem::copy_options::overwrite_existing);
  test::write_file(
      seed_dir("fuzz_mission") / "shapes-and-faults.yaml",
      std::string("name: two\nd_safe_m: 0.3\ncorridor_half_width_m: 0.25\n"
                  "max_speed_mps: 1.0\nmocap: markerless\ndrones:\n"
                  "  - name: a\n    start_m: [-0.8, 0.0, 0.0]\n    path: circle\n"
                  "    size_m: 1.0\n    centre_m: [0.0, 0.0, 1.0]\n"
                  "  - name: b\n    start_m: [0.8, 0.0, 0.0]\n    path: spline\n"
                  "    size_m: 1.2\n    centre_m: [0.0, 0.0, 0.9]\n"
                  "faults:\n  - {type: wind, drone: b, at_s: 2, velocity_mps: [0.3, 0, 0]}\n"
                  "  - {type: link_loss, drone: a, at_s: 5, duration_s: 0.5}\n"));
  for (const auto& entry : std::filesystem::directory_iterator(EVMOCAP_SCENARIO_DIR))
    if (entry.path().extension() == ".yaml")
      std::filesystem::copy_file(entry.path(), seed_dir("fuzz_scenario") / entry.path().filename(),
                                 std::filesystem::copy_options::overwrite_existing);
  return 0;
}
