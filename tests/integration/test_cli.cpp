// The evmocap command line, run as a user runs it: output contracts, errors and exit codes.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct CommandResult {
  int exit_code{-1};
  std::string out;
  std::string err;
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

CommandResult evmocap(const std::vector<std::string>& args) {
  const std::filesystem::path err_file = std::filesystem::temp_directory_path() /
                                         ("evmocap-cli-" + std::to_string(::getpid()) + ".err");
  std::string command = quote(EVMOCAP_BINARY);
  for (const std::string& a : args) command += " " + quote(a);
  command += " 2>" + quote(err_file.string());
  CommandResult run;
  FILE* pipe = ::popen(command.c_str(), "r");
  char buffer[4096];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) run.out.append(buffer, n);
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream err(err_file);
  run.err.assign(std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>());
  std::filesystem::remove(err_file);
  return run;
}

std::string with_separators(std::uintmax_t n) {
  const std::string digits = std::to_string(n);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

std::string real(const std::string& name) {
  return std::string(EVMOCAP_REAL_DATA_DIR) + "/" + name;
}

class TempDir {
 public:
  TempDir()
      : path_(std::filesystem::temp_directory_path() /
              ("evmocap-cli-dir-" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

TEST(Cli, InfoJsonIsExactlyTheContractObject) {
  const CommandResult run = evmocap({"info", real("prophesee-gen3-sparklers.evt2.raw"), "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err, "");
  const auto j = nlohmann::ordered_json::parse(run.out);
  std::vector<std::string> keys;
  for (const auto& item : j.items()) keys.push_back(item.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"format", "width", "height", "events", "on", "off",
                                            "t_first_us", "t_last_us", "x_min", "x_max", "y_min",
                                            "y_max", "triggers"}));
  EXPECT_EQ(j["format"], "evt2");
  EXPECT_EQ(j["width"], 640);
  EXPECT_EQ(j["height"], 480);
  EXPECT_EQ(j["events"], 521252);
  EXPECT_EQ(j["on"], 185861);
  EXPECT_EQ(j["off"], 335391);
  EXPECT_EQ(j["t_first_us"], 913716224);
  EXPECT_EQ(j["t_last_us"], 913812095);
  EXPECT_EQ(j["triggers"], 0);
  EXPECT_EQ(std::count(run.out.begin(), run.out.end(), '\n'), 1);
}

TEST(Cli, InfoSurveysManyFilesOneLineEachInTheOrderGiven) {
  // A dataset survey: every file in the order given, one JSON object a line, its file first;
  // a file that cannot be read is an error line (and an object saying so), the rest go on.
  TempDir dir;
  std::ofstream(dir / "empty.raw").close();
  const std::vector<std::string> files = {real("davis346-multistream.aedat4"), dir / "empty.raw",
                                          real("prophesee-gen3-sparklers.evt2.raw"),
                                          real("davis346-multistream.aedat4")};
  std::vector<std::string> args = {"info", "--json"};
  args.insert(args.end(), files.begin(), files.end());
  const CommandResult run = evmocap(args);
  EXPECT_EQ(run.exit_code, 1);
  std::istringstream lines(run.out);
  std::vector<nlohmann::ordered_json> objects;
  for (std::string line; std::getline(lines, line);)
    objects.push_back(nlohmann::ordered_json::parse(line));
  ASSERT_EQ(objects.size(), files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    EXPECT_EQ(objects[i].begin().key(), "file");
    EXPECT_EQ(objects[i]["file"], files[i]);
  }
  EXPECT_EQ(objects[0]["events"], 117667);
  EXPECT_TRUE(objects[1].contains("error"));
  EXPECT_FALSE(objects[1].contains("events"));
  EXPECT_EQ(objects[2]["events"], 521252);
  EXPECT_EQ(objects[2]["on"], 185861);
  EXPECT_EQ(objects[3], objects[0]);
  EXPECT_NE(run.err.find("evmocap: error: " + (dir / "empty.raw")), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("1 of 4 files could not be read"), std::string::npos) << run.err;
  // One file: exactly the single object of the contract, as before.
  const CommandResult one = evmocap({"info", "--json", real("davis346-multistream.aedat4")});
  EXPECT_EQ(one.out.find("\"file\""), std::string::npos);
  EXPECT_EQ(nlohmann::ordered_json::parse(one.out).dump(), [&] {
    auto j = objects[0];
    j.erase("file");
    return j.dump();
  }());
  // Text: one block a file.
  const CommandResult text = evmocap({"info", files[0], files[2]});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("117,667"), std::string::npos);
  EXPECT_NE(text.out.find("521,252"), std::string::npos);
}

TEST(Cli, InfoTextDescribesTheFile) {
  const CommandResult run = evmocap({"info", real("davis346-multistream.aedat4")});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("AEDAT 4.0"), std::string::npos);
  EXPECT_NE(run.out.find("117,667"), std::string::npos);
  EXPECT_NE(run.out.find("346 x 260"), std::string::npos);
  EXPECT_NE(run.out.find("3 frame, 13 IMU, 11 trigger"), std::string::npos);
}

TEST(Cli, ErrorsAreOneLineWithFileAndByteAndExitOne) {
  TempDir dir;
  const std::string garbage("#!AER-DAT4.0\r\n\x10\x00\x00\x00short", 23);
  std::ofstream(dir / "garbage.aedat4", std::ios::binary)
      .write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  const CommandResult run = evmocap({"info", dir / "garbage.aedat4", "--json"});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_EQ(run.out, "");
  EXPECT_EQ(run.err, "evmocap: error: " + (dir / "garbage.aedat4") +
                         ": truncated AEDAT 4 header: needs 16 bytes, 5 left at byte 18\n");
  const CommandResult missing = evmocap({"info", "/nonexistent.raw"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_EQ(missing.err,
            "evmocap: error: /nonexistent.raw: cannot open: No such file or directory\n");
}

TEST(Cli, UsageErrorsExitNonZero) {
  EXPECT_NE(evmocap({}).exit_code, 0);
  EXPECT_NE(evmocap({"info"}).exit_code, 0);
  EXPECT_NE(evmocap({"frobnicate"}).exit_code, 0);
  EXPECT_EQ(evmocap({"--help"}).exit_code, 0);
  EXPECT_EQ(evmocap({"--version"}).exit_code, 0);
}

TEST(Cli, ConvertRoundTripsAndReportsWhatItWrote) {
  TempDir dir;
  const CommandResult run =
      evmocap({"convert", real("ros1-eventpacket-evt3.bag"), dir / "out.raw"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.out, "wrote 343,474 events and 4,157 triggers to " + (dir / "out.raw") +
                         " [evt3, " + with_separators(std::filesystem::file_size(dir / "out.raw")) +
                         " bytes]\n");
  const CommandResult info = evmocap({"info", dir / "out.raw", "--json"});
  const auto j = nlohmann::json::parse(info.out);
  EXPECT_EQ(j["on"], 125183);
  EXPECT_EQ(j["off"], 218291);
  EXPECT_EQ(j["triggers"], 4157);
  const CommandResult text = evmocap({"convert", dir / "out.raw", dir / "out.txt"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.err.find("4,157 triggers not written"), std::string::npos);
}

TEST(Cli, ConvertFailureLeavesNoOutput) {
  TempDir dir;
  // A declared sensor smaller than the events: the reader drops and reports the rest.
  const CommandResult run = evmocap(
      {"convert", real("davis346-multistream.aedat4"), dir / "small.raw", "--geometry", "100x100"});
  EXPECT_EQ(run.exit_code, 0);  // the reader drops the events outside the declared 100x100 sensor
  EXPECT_NE(run.err.find("events outside the 100x100 sensor dropped"), std::string::npos);
  const CommandResult bad =
      evmocap({"convert", real("davis346-multistream.aedat4"), dir / "x.mcap"});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("cannot tell the output format"), std::string::npos);
  const CommandResult unknown =
      evmocap({"convert", real("davis346-multistream.aedat4"), dir / "y.raw", "--to", "mp4"});
  EXPECT_EQ(unknown.exit_code, 1);
  const CommandResult broken = evmocap({"convert", "/nonexistent.raw", dir / "z.raw"});
  EXPECT_EQ(broken.exit_code, 1);
  // An error deep in the input, after the output was started: nothing is left behind.
  {
    std::ofstream text(dir / "late-error.txt");
    for (int i = 0; i < 200000; ++i) text << i << " 1 2 1\n";
    text << "5 1 2 1\n";  // 0.2 s back in time
  }
  const CommandResult late =
      evmocap({"convert", dir / "late-error.txt", dir / "late.raw", "--geometry", "640x480"});
  EXPECT_EQ(late.exit_code, 1);
  EXPECT_NE(late.err.find("time goes backwards"), std::string::npos) << late.err;
  std::filesystem::remove(dir / "late-error.txt");
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    files += entry.path().filename() == "small.raw" ? 0u : 1u;
  }
  EXPECT_EQ(files, 0u);
}

}  // namespace

// ---- evmocap simulate -------------------------------------------------------------------

namespace {

/// The folders fresh_folder made, removed when the test process ends (ctest runs one test per
/// process, so a failed test's files stay until then and no run leaves any in the temp folder).
struct FreshFolders {
  std::vector<std::filesystem::path> made;
  ~FreshFolders() {
    std::error_code ignored;
    for (const auto& folder : made) std::filesystem::remove_all(folder, ignored);
  }
};

std::filesystem::path fresh_folder(const std::string& name) {
  static FreshFolders folders;
  const auto folder = std::filesystem::temp_directory_path() /
                      ("evmocap-sim-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(folder);
  folders.made.push_back(folder);
  return folder;
}

std::string file_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The comma-separated fields of one CSV row.
std::vector<std::string> csv_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream split(line);
  for (std::string f; std::getline(split, f, ',');) fields.push_back(f);
  return fields;
}

std::string scenario(const std::string& name) {
  return std::string(EVMOCAP_SCENARIO_DIR) + "/" + name + ".yaml";
}

}  // namespace

TEST(CliSimulate, WritesEventsCalibrationMarkersAndGroundTruth) {
  const auto out = fresh_folder("flip");
  const CommandResult run =
      evmocap({"simulate", scenario("thesis-flip"), "--out", out.string(), "--duration", "0.3"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* file :
       {"events.aedat", "camera.yaml", "markers.yaml", "scenario.yaml", "summary.json",
        "gt/ardrone_world.tum", "gt/ardrone_camera.tum", "gt/leds.csv", "gt/boxes.csv"})
    EXPECT_TRUE(std::filesystem::exists(out / file)) << file;
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  const CommandResult info = evmocap({"info", (out / "events.aedat").string(), "--json"});
  ASSERT_EQ(info.exit_code, 0) << info.err;
  const auto decoded = nlohmann::json::parse(info.out);
  EXPECT_EQ(decoded["format"], "aedat2");
  EXPECT_EQ(decoded["width"], 128);
  EXPECT_EQ(decoded["events"], summary["events"]);
  EXPECT_GT(decoded["events"].get<long>(), 10000);
  EXPECT_EQ(file_text(out / "scenario.yaml"), file_text(scenario("thesis-flip")));
  // 0.3 s of 1 kHz ground truth for four LEDs.
  const std::string leds = file_text(out / "gt/leds.csv");
  EXPECT_EQ(leds.substr(0, leds.find('\n')), "t_s,body,marker,u_px,v_px,visible");
  EXPECT_EQ(std::count(leds.begin(), leds.end(), '\n'), 1 + 300 * 4);
  const std::string markers = file_text(out / "markers.yaml");
  EXPECT_NE(markers.find("frequency_hz: 1610"), std::string::npos);
  std::filesystem::remove_all(out);
}

TEST(CliSimulate, SameSeedSameBytes) {
  const auto a = fresh_folder("a");
  const auto b = fresh_folder("b");
  const auto c = fresh_folder("c");
  for (const auto& [folder, seed] : {std::pair{a, "5"}, std::pair{b, "5"}, std::pair{c, "6"}}) {
    const CommandResult run = evmocap({"simulate", scenario("thesis-hover"), "--out",
                                       folder.string(), "--duration", "0.2", "--seed", seed});
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  EXPECT_EQ(file_text(a / "events.aedat"), file_text(b / "events.aedat"));
  EXPECT_EQ(file_text(a / "gt/leds.csv"), file_text(b / "gt/leds.csv"));
  EXPECT_NE(file_text(a / "events.aedat"), file_text(c / "events.aedat"));
  for (const auto& folder : {a, b, c}) std::filesystem::remove_all(folder);
}

TEST(CliSimulate, BadScenarioNamesTheKeyAndWritesNothing) {
  const auto folder = fresh_folder("bad");
  std::filesystem::create_directories(folder);
  std::string text = file_text(scenario("thesis-hover"));
  text.replace(text.find("frequency_hz: 1030"), 18, "frequency_hz: -1030");
  std::ofstream(folder / "bad.yaml") << text;
  const auto out = folder / "out";
  const CommandResult run =
      evmocap({"simulate", (folder / "bad.yaml").string(), "--out", out.string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("bodies[0].leds[1].frequency_hz"), std::string::npos) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  // Nothing else was left beside it either.
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(folder)) ++entries;
  EXPECT_EQ(entries, 1u);
  std::filesystem::remove_all(folder);
}

TEST(CliSimulate, RefusesToOverwriteUnlessForced) {
  const auto out = fresh_folder("keep");
  std::filesystem::create_directories(out);
  std::ofstream(out / "precious.txt") << "data";
  const CommandResult refused =
      evmocap({"simulate", scenario("thesis-hover"), "--out", out.string(), "--duration", "0.05"});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_TRUE(std::filesystem::exists(out / "precious.txt"));
  const CommandResult forced = evmocap({"simulate", scenario("thesis-hover"), "--out", out.string(),
                                        "--duration", "0.05", "--force", "--format", "text"});
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_FALSE(std::filesystem::exists(out / "precious.txt"));
  EXPECT_TRUE(std::filesystem::exists(out / "events.txt"));
  std::filesystem::remove_all(out);
}

// ---- evmocap track ----------------------------------------------------------------------

TEST(CliTrack, TracksASimulatedFlightIntoTheContractFiles) {
  const auto sim = fresh_folder("track-sim");
  const auto out = fresh_folder("track-out");
  ASSERT_EQ(
      evmocap({"simulate", scenario("thesis-hover"), "--out", sim.string(), "--duration", "0.5"})
          .exit_code,
      0);
  const CommandResult run =
      evmocap({"track", (sim / "events.aedat").string(), "--camera", (sim / "camera.yaml").string(),
               "--markers", (sim / "markers.yaml").string(), "--out", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  for (const char* key : {"events", "events_per_s", "latency_us", "poses", "gaps"})
    EXPECT_TRUE(summary.contains(key)) << key;
  EXPECT_TRUE(summary["latency_us"].contains("p50"));
  EXPECT_TRUE(summary["latency_us"].contains("p99"));
  EXPECT_GT(summary["poses"]["ardrone"].get<int>(), 400);            // 0.5 s at about 1 kHz
  EXPECT_EQ(summary["timestamp_resolution_us"].get<double>(), 1.0);  // a sensor's clock
  EXPECT_EQ(run.err.find("tick"), std::string::npos);
  // The simulator's latency jitter (6 us an event) spreads intervals by about 8.5 us: measured
  // at the LEDs, below the floor, which stays.
  EXPECT_GT(summary["interval_spread_us"].get<double>(), 4.0);
  EXPECT_LT(summary["interval_spread_us"].get<double>(), 16.0);
  EXPECT_EQ(summary["period_floor_us"].get<double>(), 20.0);
  EXPECT_EQ(run.err.find("latency"), std::string::npos);
  const std::string observations = file_text(out / "observations.csv");
  EXPECT_EQ(observations.substr(0, observations.find('\n')),
            "t_s,body,marker,u_px,v_px,quality,distance_px");
  EXPECT_EQ(std::count(observations.begin(), observations.end(), '\n') - 1,
            summary["observations"].get<int>());
  const std::string rejected = file_text(out / "rejected_observations.csv");
  EXPECT_EQ(rejected.substr(0, rejected.find('\n')),
            "t_s,body,marker,u_px,v_px,quality,distance_px");
  EXPECT_EQ(std::count(rejected.begin(), rejected.end(), '\n') - 1,
            summary["rejected_observations"].get<int>());
  EXPECT_EQ(summary["rejected_observations"].get<int>(), 0);
  const std::string tum = file_text(out / "ardrone.tum");
  EXPECT_GT(std::count(tum.begin(), tum.end(), '\n'), 400);
  // One quality row per pose: LEDs used, reprojection error, uncertainty, hypotheses.
  const std::string quality = file_text(out / "pose_quality.csv");
  EXPECT_EQ(quality.substr(0, quality.find('\n')),
            "t_s,body,leds,reprojection_rms_px,sigma_x_m,sigma_y_m,sigma_z_m,sigma_rx_deg,"
            "sigma_ry_deg,sigma_rz_deg,hypotheses");
  EXPECT_EQ(std::count(quality.begin(), quality.end(), '\n') - 1,
            summary["poses"]["ardrone"].get<int>());
  std::istringstream rows(quality.substr(quality.find('\n') + 1));
  std::string row;
  std::getline(rows, row);
  std::vector<std::string> fields;
  for (std::size_t begin = 0, comma = 0; comma != std::string::npos; begin = comma + 1) {
    comma = row.find(',', begin);
    fields.push_back(row.substr(begin, comma - begin));
  }
  ASSERT_EQ(fields.size(), 11u) << row;
  EXPECT_EQ(fields[1], "ardrone");
  EXPECT_GE(std::stoi(fields[2]), 3);
  EXPECT_LT(std::stod(fields[3]), 2.0);
  EXPECT_GT(std::stod(fields[6]), 0.0);
  std::filesystem::remove_all(sim);
  std::filesystem::remove_all(out);
}

// A square of four LEDs 1 m in front of a 346x260 camera, still (LED 0 at (198, 155), 1 at
// (148, 155), 2 at (148, 105), 3 at (198, 105)), drawn as lamps of 3x3 pixels, each blinking
// at its frequency from from_us to to_us.
struct Lamp {
  int x, y;
  double frequency_hz;
  double from_us, to_us;
};

void write_lamp_scene(const std::filesystem::path& dir, const std::vector<Lamp>& lamps) {
  std::filesystem::create_directories(dir);
  std::ofstream camera(dir / "camera.yaml");
  camera << "image_width: 346\nimage_height: 260\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
            "  data: [250, 0, 172.5, 0, 250, 129.5, 0, 0, 1]\ndistortion_model: plumb_bob\n"
            "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n";
  std::ofstream markers(dir / "markers.yaml");
  markers << "bodies:\n  - name: square\n    markers:\n"
             "      - {id: 0, frequency_hz: 900, position_m: [0.1, 0.1, 0.0]}\n"
             "      - {id: 1, frequency_hz: 1300, position_m: [-0.1, 0.1, 0.0]}\n"
             "      - {id: 2, frequency_hz: 1700, position_m: [-0.1, -0.1, 0.0]}\n"
             "      - {id: 3, frequency_hz: 2100, position_m: [0.1, -0.1, 0.0]}\n";
  std::vector<std::array<long, 4>> events;  // t_us, x, y, polarity
  for (const Lamp& lamp : lamps) {
    const double period_us = 1e6 / lamp.frequency_hz;
    for (double t_us = lamp.from_us; t_us < lamp.to_us; t_us += period_us)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          events.push_back({std::lround(t_us), lamp.x + dx, lamp.y + dy, 1});
          events.push_back({std::lround(t_us + 0.5 * period_us), lamp.x + dx, lamp.y + dy, 0});
        }
  }
  std::sort(events.begin(), events.end());
  std::ofstream text(dir / "events.txt");
  for (const auto& e : events) text << e[0] << ' ' << e[1] << ' ' << e[2] << ' ' << e[3] << '\n';
}

CommandResult track_lamp_scene(const std::filesystem::path& dir) {
  return evmocap({"track", (dir / "events.txt").string(), "--camera",
                  (dir / "camera.yaml").string(), "--markers", (dir / "markers.yaml").string(),
                  "--out", (dir / "out").string()});
}

// Rows of an observations file for `marker` after `after_s`, within 2 px of column u_px.
int rows_at(const std::string& text, int marker, double after_s, double u_px) {
  int rows = 0;
  std::istringstream lines(text.substr(text.find('\n') + 1));
  std::string line;
  while (std::getline(lines, line)) {
    std::vector<std::string> fields;
    for (std::size_t begin = 0, comma = 0; comma != std::string::npos; begin = comma + 1) {
      comma = line.find(',', begin);
      fields.push_back(line.substr(begin, comma - begin));
    }
    if (fields.size() >= 5 && std::stoi(fields[2]) == marker && std::stod(fields[0]) > after_s &&
        std::abs(std::stod(fields[3]) - u_px) < 2.0)
      ++rows;
  }
  return rows;
}

TEST(CliTrack, AnLedReadWhereItsBodysPoseCannotPutItIsRejected) {
  // LED 3 goes dark at 150 ms, and at 200 ms a lamp blinking at its frequency lights 40 px
  // away: the marker stage takes it for LED 3, while the other three keep the pose, which puts
  // LED 3 where it was.
  const auto dir = fresh_folder("track-decoy");
  write_lamp_scene(dir, {{198, 155, 900.0, 0.0, 500000.0},
                         {148, 155, 1300.0, 0.0, 500000.0},
                         {148, 105, 1700.0, 0.0, 500000.0},
                         {198, 105, 2100.0, 0.0, 150000.0},
                         {238, 105, 2100.0, 200000.0, 500000.0}});  // the decoy
  const CommandResult run = track_lamp_scene(dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const int kept = rows_at(file_text(dir / "out" / "observations.csv"), 3, 0.21, 238.0);
  const int rejected =
      rows_at(file_text(dir / "out" / "rejected_observations.csv"), 3, 0.21, 238.0);
  std::printf("LED 3 at the decoy: %d rows rejected, %d kept\n", rejected, kept);
  EXPECT_GT(rejected, 100);
  EXPECT_LE(kept, 2);
  const auto summary = nlohmann::json::parse(file_text(dir / "out" / "summary.json"));
  EXPECT_GT(summary["poses"]["square"].get<int>(), 450);
  std::filesystem::remove_all(dir);
}

TEST(CliTrack, LedsTheGateRefusesAreRejectedInAWindowWithoutAPose) {
  // From 200 to 215 ms only LED 0 is lit, and lamps at LED 1's and LED 2's frequencies light
  // 40 px from them: the marker stage reads them as LEDs 1 and 2, the pose filter's gate
  // refuses both, and one LED gives no pose. Those windows' LEDs are judged by the pose the
  // filter holds, predicted from the last.
  const auto dir = fresh_folder("track-gated");
  write_lamp_scene(dir, {{198, 155, 900.0, 0.0, 400000.0},
                         {148, 155, 1300.0, 0.0, 200000.0},
                         {148, 155, 1300.0, 215000.0, 400000.0},
                         {148, 105, 1700.0, 0.0, 200000.0},
                         {148, 105, 1700.0, 215000.0, 400000.0},
                         {198, 105, 2100.0, 0.0, 200000.0},
                         {198, 105, 2100.0, 215000.0, 400000.0},
                         {108, 155, 1300.0, 200000.0, 215000.0},  // decoys
                         {108, 105, 1700.0, 200000.0, 215000.0}});
  const CommandResult run = track_lamp_scene(dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string observations = file_text(dir / "out" / "observations.csv");
  const std::string rejected = file_text(dir / "out" / "rejected_observations.csv");
  const int kept_decoys =
      rows_at(observations, 1, 0.2, 108.0) + rows_at(observations, 2, 0.2, 108.0);
  const int rejected_decoys = rows_at(rejected, 1, 0.2, 108.0) + rows_at(rejected, 2, 0.2, 108.0);
  std::printf("decoys: %d rows rejected, %d kept\n", rejected_decoys, kept_decoys);
  EXPECT_GT(rejected_decoys, 15);
  EXPECT_EQ(kept_decoys, 0);
  // The real LEDs are kept, before and after.
  EXPECT_GT(rows_at(observations, 0, 0.0, 198.0), 380);
  EXPECT_EQ(rows_at(rejected, 0, 0.0, 198.0), 0);
  EXPECT_GT(rows_at(observations, 1, 0.22, 148.0), 150);
  std::filesystem::remove_all(dir);
}

TEST(CliTrack, EventsWrittenOutOfOrderArePutBackInOrderFirst) {
  // The square, still, written as a frame-based generator would: the events of each 250 us in
  // reverse time order. Its LEDs' intervals are only measured once the events are in order.
  const auto dir = fresh_folder("track-disorder");
  write_lamp_scene(dir, {{198, 155, 900.0, 0.0, 300000.0},
                         {148, 155, 1300.0, 0.0, 300000.0},
                         {148, 105, 1700.0, 0.0, 300000.0},
                         {198, 105, 2100.0, 0.0, 300000.0}});
  const CommandResult in_order = track_lamp_scene(dir);
  ASSERT_EQ(in_order.exit_code, 0) << in_order.err;
  EXPECT_EQ(in_order.err.find("not in time order"), std::string::npos) << in_order.err;
  const auto ordered_summary = nlohmann::json::parse(file_text(dir / "out" / "summary.json"));
  EXPECT_EQ(ordered_summary["reorder_us"].get<int>(), 0);
  const int ordered_poses = ordered_summary["poses"]["square"].get<int>();
  EXPECT_GT(ordered_poses, 280);
  {
    std::vector<std::pair<long, std::string>> lines;
    std::istringstream text(file_text(dir / "events.txt"));
    for (std::string line; std::getline(text, line);) lines.emplace_back(std::stol(line), line);
    std::stable_sort(lines.begin(), lines.end(), [](const auto& a, const auto& b) {
      return a.first / 250 != b.first / 250 ? a.first < b.first : a.first > b.first;
    });
    std::ofstream out(dir / "events.txt");
    for (const auto& [t_us, line] : lines) out << line << '\n';
  }
  std::filesystem::remove_all(dir / "out");
  const CommandResult reordered = track_lamp_scene(dir);
  ASSERT_EQ(reordered.exit_code, 0) << reordered.err;
  EXPECT_NE(reordered.err.find("not in time order"), std::string::npos) << reordered.err;
  const auto summary = nlohmann::json::parse(file_text(dir / "out" / "summary.json"));
  EXPECT_GE(summary["reorder_us"].get<int>(), 1000);
  EXPECT_GE(summary["poses"]["square"].get<int>(), ordered_poses - 2);
  // Asked not to, it clamps them, and says so; the square then has few poses, if any.
  const CommandResult clamped =
      evmocap({"track", (dir / "events.txt").string(), "--camera", (dir / "camera.yaml").string(),
               "--markers", (dir / "markers.yaml").string(), "--out", (dir / "clamped").string(),
               "--reorder-us", "0"});
  ASSERT_EQ(clamped.exit_code, 0) << clamped.err;
  EXPECT_NE(clamped.err.find("clamped"), std::string::npos) << clamped.err;
  const auto clamped_summary = nlohmann::json::parse(file_text(dir / "clamped" / "summary.json"));
  EXPECT_EQ(clamped_summary["reorder_us"].get<int>(), 0);
  std::printf("poses: %d in order, %d put back in order within %d us, %d clamped\n", ordered_poses,
              summary["poses"]["square"].get<int>(), summary["reorder_us"].get<int>(),
              clamped_summary["poses"]["square"].get<int>());
  EXPECT_LT(clamped_summary["poses"]["square"].get<int>(), ordered_poses / 2);
  std::filesystem::remove_all(dir);
}

TEST(CliTrack, BadInputGivesOneClearError) {
  const auto sim = fresh_folder("track-bad");
  ASSERT_EQ(
      evmocap({"simulate", scenario("thesis-hover"), "--out", sim.string(), "--duration", "0.05"})
          .exit_code,
      0);
  // A camera whose size differs from the events.
  std::string camera = file_text(sim / "camera.yaml");
  camera.replace(camera.find("image_width: 128"), 16, "image_width: 346");
  std::ofstream(sim / "wrong_camera.yaml") << camera;
  const CommandResult size = evmocap(
      {"track", (sim / "events.aedat").string(), "--camera", (sim / "wrong_camera.yaml").string(),
       "--markers", (sim / "markers.yaml").string(), "--out", (sim / "out").string()});
  EXPECT_EQ(size.exit_code, 1);
  EXPECT_NE(size.err.find("346x128"), std::string::npos) << size.err;
  // Two markers at one frequency, and a duplicate id.
  std::string markers = file_text(sim / "markers.yaml");
  std::string same_frequency = markers;
  same_frequency.replace(same_frequency.find("frequency_hz: 1030"), 18, "frequency_hz: 740");
  std::ofstream(sim / "same_frequency.yaml") << same_frequency;
  const CommandResult frequency = evmocap(
      {"track", (sim / "events.aedat").string(), "--camera", (sim / "camera.yaml").string(),
       "--markers", (sim / "same_frequency.yaml").string(), "--out", (sim / "out").string()});
  EXPECT_EQ(frequency.exit_code, 1);
  EXPECT_NE(frequency.err.find("740"), std::string::npos) << frequency.err;
  std::string same_id = markers;
  same_id.replace(same_id.find("id: 1,"), 6, "id: 0,");
  std::ofstream(sim / "same_id.yaml") << same_id;
  const CommandResult id =
      evmocap({"track", (sim / "events.aedat").string(), "--camera", (sim / "camera.yaml").string(),
               "--markers", (sim / "same_id.yaml").string(), "--out", (sim / "out").string()});
  EXPECT_EQ(id.exit_code, 1);
  EXPECT_NE(id.err.find("markers[1].id"), std::string::npos) << id.err;
  // Events beyond the camera's sensor, in a file that states no size.
  std::ofstream(sim / "outside.txt") << "0.000001 5 5 1\n0.000002 500 3 0\n";
  const CommandResult outside =
      evmocap({"track", (sim / "outside.txt").string(), "--camera", (sim / "camera.yaml").string(),
               "--markers", (sim / "markers.yaml").string(), "--out", (sim / "out").string()});
  EXPECT_EQ(outside.exit_code, 1);
  EXPECT_NE(outside.err.find("x=500, y=3 lies outside the 128x128 sensor"), std::string::npos)
      << outside.err;
  for (const CommandResult* r : {&size, &frequency, &id, &outside})
    EXPECT_EQ(std::count(r->err.begin(), r->err.end(), '\n'), 1) << r->err;
  EXPECT_FALSE(std::filesystem::exists(sim / "out"));
  std::filesystem::remove_all(sim);
}

TEST(CliTrack, EventsOutOfTimeOrderAreReported) {
  const auto sim = fresh_folder("track-unordered");
  ASSERT_EQ(
      evmocap({"simulate", scenario("thesis-hover"), "--out", sim.string(), "--duration", "0.05"})
          .exit_code,
      0);
  // Written frame by frame (500 us), each frame's events in pixel order: times (integer
  // microseconds) step back within every frame.
  {
    std::ofstream text(sim / "unordered.txt");
    for (int frame = 0; frame < 20; ++frame)
      for (int pixel = 0; pixel < 200; ++pixel)
        text << frame * 500 + (pixel * 37) % 500 << " " << pixel % 128 << " " << pixel / 128 << " "
             << pixel % 2 << "\n";
  }
  const CommandResult run = evmocap(
      {"track", (sim / "unordered.txt").string(), "--camera", (sim / "camera.yaml").string(),
       "--markers", (sim / "markers.yaml").string(), "--out", (sim / "out").string()});
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("the events are not in time order"), std::string::npos) << run.err;
  // Put back in order as they are read, they are not clamped.
  const CommandResult reordered =
      evmocap({"track", (sim / "unordered.txt").string(), "--camera",
               (sim / "camera.yaml").string(), "--markers", (sim / "markers.yaml").string(),
               "--out", (sim / "out3").string(), "--reorder-us", "1000"});
  EXPECT_EQ(reordered.exit_code, 0) << reordered.err;
  EXPECT_EQ(reordered.err.find("clamped"), std::string::npos) << reordered.err;
  EXPECT_NE(reordered.err.find("events put back in time order"), std::string::npos)
      << reordered.err;
  // The simulated stream, in order, gives no such warning.
  const CommandResult ordered =
      evmocap({"track", (sim / "events.aedat").string(), "--camera", (sim / "camera.yaml").string(),
               "--markers", (sim / "markers.yaml").string(), "--out", (sim / "out2").string()});
  EXPECT_EQ(ordered.exit_code, 0) << ordered.err;
  EXPECT_EQ(ordered.err.find("time order"), std::string::npos) << ordered.err;
  std::filesystem::remove_all(sim);
}

// ---- evmocap pose -----------------------------------------------------------------------

namespace {

std::vector<std::vector<double>> tum_rows(const std::filesystem::path& path) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(file_text(path));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> row(8);
    for (double& v : row) fields >> v;
    rows.push_back(row);
  }
  return rows;
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// A TUM file of a moving body, `shift_s` later and `offset_m` away from the base motion.
std::string moving_tum(double t0_s, double t1_s, double rate_hz, double shift_s, double offset_m) {
  std::ostringstream out;
  out.precision(10);
  for (double t = t0_s; t <= t1_s; t += 1.0 / rate_hz) {
    const double u = t - shift_s;
    const double yaw = 0.4 * std::sin(0.7 * u);
    out << t << ' ' << 0.5 * std::sin(1.1 * u) + offset_m << ' ' << 0.3 * std::cos(1.7 * u) << ' '
        << 1.0 + 0.2 * std::sin(2.3 * u) << " 0 0 " << std::sin(yaw / 2) << ' ' << std::cos(yaw / 2)
        << '\n';
  }
  return out.str();
}

TEST(CliEval, WritesTheSummaryPlotsAndReport) {
  const auto dir = fresh_folder("eval-in");
  const auto out = fresh_folder("eval-out");
  write_file(dir / "ref.tum", moving_tum(0.0, 6.0, 120.0, 0.0, 0.0));
  // The estimate is 2 cm off in x and its clock runs 0.25 s late.
  write_file(dir / "est.tum", moving_tum(0.5, 5.5, 500.0, 0.25, 0.02));
  const CommandResult run =
      evmocap({"eval", "--est", (dir / "est.tum").string(), "--ref", (dir / "ref.tum").string(),
               "--out", out.string(), "--align", "none", "--sync", "auto"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("translation"), std::string::npos) << run.out;
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  for (const char* key : {"poses", "translation_m", "rotation_deg", "roll_deg", "pitch_deg",
                          "yaw_deg", "coverage", "gaps", "time_offset_s"})
    EXPECT_TRUE(summary.contains(key)) << key;
  for (const char* stat : {"mean", "std", "median", "rmse", "max"})
    EXPECT_TRUE(summary["translation_m"].contains(stat)) << stat;
  EXPECT_NEAR(summary["time_offset_s"].get<double>(), 0.25, 1e-3);
  EXPECT_NEAR(summary["translation_m"]["mean"].get<double>(), 0.02, 5e-4);
  EXPECT_LT(summary["yaw_deg"]["max"].get<double>(), 0.1);
  for (const char* name : {"positions", "errors_translation", "errors_rotation", "downtime"}) {
    EXPECT_TRUE(std::filesystem::exists(out / (std::string(name) + ".png"))) << name;
    EXPECT_NE(file_text(out / (std::string(name) + ".svg")).find("<svg"), std::string::npos);
  }
  const std::string html = file_text(out / "report.html");
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_EQ(html.find("src=\""), std::string::npos);  // self-contained: nothing linked
  // evo's names: --t_offset moves the estimate's times (the other way round), -s fits a scale.
  const auto evo = fresh_folder("eval-evo");
  const CommandResult evo_run =
      evmocap({"eval", "--est", (dir / "est.tum").string(), "--ref", (dir / "ref.tum").string(),
               "--out", evo.string(), "--align", "none", "--t_offset", "-0.25"});
  ASSERT_EQ(evo_run.exit_code, 0) << evo_run.err;
  const auto evo_summary = nlohmann::json::parse(file_text(evo / "summary.json"));
  EXPECT_NEAR(evo_summary["time_offset_s"].get<double>(), 0.25, 1e-12);
  EXPECT_NEAR(evo_summary["translation_m"]["mean"].get<double>(), 0.02, 5e-4);
  std::filesystem::remove_all(evo);
  // Pairs with their own offsets, pooled: the thesis' convention (zero start, then offset).
  const auto pooled = fresh_folder("eval-pooled");
  const CommandResult pairs =
      evmocap({"eval", "--pair", (dir / "est.tum").string(), (dir / "ref.tum").string(), "--pair",
               (dir / "est.tum").string(), (dir / "ref.tum").string(), "--time-offset", "-0.25",
               "--time-offset", "-0.25", "--zero-start", "--align", "l1", "--rpy-offsets", "--out",
               pooled.string()});
  ASSERT_EQ(pairs.exit_code, 0) << pairs.err;
  const auto pooled_summary = nlohmann::json::parse(file_text(pooled / "summary.json"));
  EXPECT_EQ(pooled_summary["pairs"].size(), 2u);
  EXPECT_EQ(pooled_summary["poses"].get<int>(), 2 * summary["poses"].get<int>());
  // Zero start moves the estimate 0.5 s earlier: 0.25 s late becomes 0.25 s early.
  EXPECT_LT(pooled_summary["translation_m"]["max"].get<double>(), 1e-3);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(pooled);
}

TEST(CliEval, BadInputGivesOneClearError) {
  const auto dir = fresh_folder("eval-bad");
  write_file(dir / "ref.tum", moving_tum(0.0, 2.0, 100.0, 0.0, 0.0));
  write_file(dir / "late.tum", moving_tum(10.0, 12.0, 100.0, 0.0, 0.0));
  write_file(dir / "unsorted.tum", "1 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n");
  write_file(dir / "duplicate.tum", "1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  write_file(dir / "nan.tum", "1 0 nan 0 0 0 0 1\n");
  write_file(dir / "quaternion.tum", "1 0 0 0 0 0 0 2\n");
  const auto expect_error = [&](const std::vector<std::string>& args, const std::string& part) {
    const auto out = fresh_folder("eval-bad-out");
    std::vector<std::string> all{"eval"};
    all.insert(all.end(), args.begin(), args.end());
    all.insert(all.end(), {"--out", out.string()});
    const CommandResult run = evmocap(all);
    EXPECT_NE(run.exit_code, 0) << part;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_NE(run.err.find(part), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(out / "summary.json"));
    std::filesystem::remove_all(out);
  };
  const std::string ref = (dir / "ref.tum").string();
  expect_error({"--est", (dir / "late.tum").string(), "--ref", ref}, "do not overlap");
  expect_error({"--est", (dir / "unsorted.tum").string(), "--ref", ref}, "not later");
  expect_error({"--est", (dir / "duplicate.tum").string(), "--ref", ref}, "not later");
  expect_error({"--est", (dir / "nan.tum").string(), "--ref", ref}, "nan.tum");
  expect_error({"--est", (dir / "quaternion.tum").string(), "--ref", ref}, "unit length");
  expect_error({"--est", ref, "--ref", ref, "--align", "sim4"}, "sim4");
  expect_error({"--pair", ref, ref, "--time-offset", "1", "--time-offset", "2"},
               "one --time-offset per pair");
  std::filesystem::remove_all(dir);
}

TEST(CliDemo, RunsTheMainJobAndBeatsTheThesis) {
  const auto out = fresh_folder("demo");
  const CommandResult run = evmocap({"demo", "--out", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("8.9 +- 12.6 cm"), std::string::npos) << run.out;
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  EXPECT_LT(summary["translation_m"]["mean"].get<double>(), 0.03);
  EXPECT_LT(summary["yaw_deg"]["mean"].get<double>(), 1.0);
  EXPECT_EQ(summary["gaps"].size(), 6u);  // the six flips
  EXPECT_TRUE(std::filesystem::exists(out / "report.html"));
  EXPECT_TRUE(std::filesystem::exists(out / "clip" / "frame_000.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "clip" / "clip.mp4"));
  // The marker-less part: the six drones found and kept beside the paper.
  EXPECT_NE(run.out.find("paper (YOLOv5, 0.1 s frames)"), std::string::npos) << run.out;
  const auto markerless = nlohmann::json::parse(file_text(out / "markerless" / "summary.json"));
  EXPECT_GT(markerless["detection"]["precision"].get<double>(), 0.9);
  EXPECT_GT(markerless["detection"]["recall"].get<double>(), 0.8);
#ifdef EVMOCAP_WITH_TORCH
  // The shipped CNN beside the rotor detector (measured 0.985 and 0.978).
  EXPECT_GT(markerless["cnn_detection"]["precision"].get<double>(), 0.95);
  EXPECT_GT(markerless["cnn_detection"]["recall"].get<double>(), 0.95);
  EXPECT_NE(run.out.find(" (CNN 0."), std::string::npos) << run.out;
#endif
  // On these 2 s IDTrack holds too (measured: IDF1 0.978 and 0.980, no switches); where drones
  // cross longer it does not (docs/mot.md).
  EXPECT_EQ(markerless["kalman"]["id_switches"].get<int>(), 0);
  EXPECT_GT(markerless["kalman"]["idf1"].get<double>(), 0.95);
  EXPECT_GE(markerless["kalman"]["idf1"].get<double>(),
            markerless["idtrack"]["idf1"].get<double>() - 0.01);
  EXPECT_EQ(markerless["kalman"]["drones"].get<int>(), 6);
  EXPECT_TRUE(std::filesystem::exists(out / "markerless" / "frame.png"));
  // The flight part: three drones at each other on the LED mocap, closed loop.
  const auto flight = nlohmann::json::parse(file_text(out / "flight" / "summary.json"));
  EXPECT_TRUE(flight["completed"].get<bool>());
  EXPECT_EQ(flight["d_safe_violations"].get<int>(), 0);
  EXPECT_EQ(flight["collisions"].get<int>(), 0);
  EXPECT_LE(flight["boundary_violation_rate"].get<double>(), 0.02);
  EXPECT_NE(run.out.find("flight: crossing-3"), std::string::npos) << run.out;
  EXPECT_TRUE(std::filesystem::exists(out / "flight" / "report.html"));
  // The demo's own files through eval: --sync auto finds the (zero) offset although the flight
  // repeats itself (hover, flip, hover) and the poses stop at every flip.
  const auto synced = fresh_folder("demo-sync");
  const CommandResult sync =
      evmocap({"eval", "--est", (out / "ardrone.tum").string(), "--ref",
               (out / "ardrone_truth.tum").string(), "--sync", "auto", "--out", synced.string()});
  ASSERT_EQ(sync.exit_code, 0) << sync.err;
  const auto synced_summary = nlohmann::json::parse(file_text(synced / "summary.json"));
  EXPECT_LT(std::abs(synced_summary["time_offset_s"].get<double>()), 0.01) << sync.out;
  std::filesystem::remove_all(synced);
  std::filesystem::remove_all(out);
}

TEST(CliRender, DrawsFramesWithOverlaysAndAnMp4) {
  const auto sim = fresh_folder("render-sim");
  const auto tracked = fresh_folder("render-track");
  const auto out = fresh_folder("render-out");
  ASSERT_EQ(
      evmocap({"simulate", scenario("thesis-hover"), "--out", sim.string(), "--duration", "0.3"})
          .exit_code,
      0);
  ASSERT_EQ(
      evmocap({"track", (sim / "events.aedat").string(), "--camera", (sim / "camera.yaml").string(),
               "--markers", (sim / "markers.yaml").string(), "--out", tracked.string()})
          .exit_code,
      0);
  const std::vector<std::string> overlays{
      "--observations", (tracked / "observations.csv").string(),
      "--poses",        (tracked / "ardrone.tum").string(),
      "--gt",           (sim / "gt" / "ardrone_camera.tum").string(),
      "--camera",       (sim / "camera.yaml").string(),
      "--markers",      (sim / "markers.yaml").string()};
  std::vector<std::string> args{"render",   (sim / "events.aedat").string(),
                                "--out",    out.string(),
                                "--window", "5ms",
                                "--start",  "100ms",
                                "--frames", "8"};
  args.insert(args.end(), overlays.begin(), overlays.end());
  const CommandResult run = evmocap(args);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.err.empty()) << run.err;  // FFmpeg's log stays quiet
  EXPECT_TRUE(std::filesystem::exists(out / "frame_00007.png"));
  EXPECT_GT(std::filesystem::file_size(out / "render.mp4"), 1000u);
  // The same frames without overlays differ: the overlays were drawn.
  const auto plain = fresh_folder("render-plain");
  ASSERT_EQ(evmocap({"render", (sim / "events.aedat").string(), "--out", plain.string(), "--window",
                     "5ms", "--start", "100ms", "--frames", "8", "--no-mp4"})
                .exit_code,
            0);
  EXPECT_NE(file_text(out / "frame_00003.png"), file_text(plain / "frame_00003.png"));
  EXPECT_FALSE(std::filesystem::exists(plain / "render.mp4"));
  // Poses need a camera to be projected: one clear error.
  const CommandResult bad = evmocap(
      {"render", (sim / "events.aedat").string(), "--out", (out / "bad").string(), "--poses",
       (tracked / "ardrone.tum").string(), "--markers", (sim / "markers.yaml").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("--camera"), std::string::npos) << bad.err;
  for (const auto& dir : {sim, tracked, out, plain}) std::filesystem::remove_all(dir);
}

}  // namespace

/// A 3 x 3 board of LEDs 8 cm apart waved 0.5 to 1 m before a VGA camera (f 520 px, barrel
/// distortion k1 -0.21, k2 0.06), 300 views a second apart with 0.3 px of noise: its
/// observations and model.
void write_waved_board(const TempDir& dir) {
  std::ofstream markers(dir / "board.yaml");
  markers << "bodies:\n  - name: board\n    markers:\n";
  for (int i = 0; i < 9; ++i)
    markers << "      - {id: " << i << ", frequency_hz: " << 600 + 100 * i << ", position_m: ["
            << 0.08 * (i / 3 - 1) << ", " << 0.08 * (i % 3 - 1) << ", 0.0]}\n";
  std::ofstream csv(dir / "board.csv");
  csv << "t_s,body,marker,u_px,v_px\n";
  std::mt19937_64 random(17);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (int view = 1; view <= 300; ++view) {
    const double z = 0.75 + 0.25 * uniform(random);
    const double px = 0.55 * z * uniform(random), py = 0.4 * z * uniform(random);
    const double a = 0.7 * uniform(random), b = 0.7 * uniform(random);  // tilts about x and y
    std::ostringstream rows;
    bool inside = true;
    for (int i = 0; i < 9; ++i) {
      const double x = 0.08 * (i / 3 - 1), y = 0.08 * (i % 3 - 1);
      // Rotate about x by a, then about y by b.
      const double y1 = y * std::cos(a), z1 = y * std::sin(a);
      const double x2 = x * std::cos(b) + z1 * std::sin(b),
                   z2 = -x * std::sin(b) + z1 * std::cos(b);
      const double xn = (x2 + px) / (z2 + z), yn = (y1 + py) / (z2 + z);
      const double r2 = xn * xn + yn * yn, radial = 1.0 - 0.21 * r2 + 0.06 * r2 * r2;
      const double u = 520.0 * xn * radial + 320.0 + noise(random);
      const double v = 520.0 * yn * radial + 240.0 + noise(random);
      inside = inside && u >= 0 && v >= 0 && u <= 639 && v <= 479;
      rows << view << ",board," << i << "," << u << "," << v << "\n";  // a view a second
    }
    if (inside) csv << rows.str();
  }
}

TEST(CliCalibrate, AWavedBoardGivesTheCameraAndAWrongCameraFileIsWarnedOf) {
  TempDir dir;
  write_waved_board(dir);
  const CommandResult run =
      evmocap({"calibrate", "--observations", dir / "board.csv", "--markers", dir / "board.yaml",
               "--geometry", "640x480", "--out", dir / "cal"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("calibrated from"), std::string::npos) << run.out;
  const auto summary =
      nlohmann::json::parse(file_text(std::filesystem::path(dir / "cal") / "calibration.json"));
  EXPECT_GT(summary["views"].get<int>(), 150);
  EXPECT_LT(summary["rms_px"].get<double>(), 0.6);
  EXPECT_NEAR(summary["parameters"]["fx_px"]["value"].get<double>(), 520.0, 5.0);
  EXPECT_NEAR(summary["parameters"]["k1"]["value"].get<double>(), -0.21, 0.02);
  EXPECT_GT(summary["parameters"]["fx_px"]["sigma"].get<double>(), 0.0);
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(dir / "cal") / "camera.yaml"));
  // The calibrated camera fits; the sensor's nominal one (f 600 px, no distortion) does not,
  // and pose says so.
  {
    std::ofstream wrong(dir / "wrong.yaml");
    wrong << "image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [600, "
             "0, 319.5, 0, 600, 239.5, 0, 0, 1]}\ndistortion_model: plumb_bob\n"
             "distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n";
  }
  const CommandResult good =
      evmocap({"pose", "--observations", dir / "board.csv", "--camera",
               (std::filesystem::path(dir / "cal") / "camera.yaml").string(), "--markers",
               dir / "board.yaml", "--motion-prior", "smooth", "--out", dir / "pose-good"});
  ASSERT_EQ(good.exit_code, 0) << good.err;
  EXPECT_EQ(good.err.find("does not fit"), std::string::npos) << good.err;
  const CommandResult bad = evmocap({"pose", "--observations", dir / "board.csv", "--camera",
                                     dir / "wrong.yaml", "--markers", dir / "board.yaml",
                                     "--motion-prior", "smooth", "--out", dir / "pose-bad"});
  ASSERT_EQ(bad.exit_code, 0) << bad.err;
  EXPECT_NE(bad.err.find("wrong.yaml does not fit the observations"), std::string::npos) << bad.err;
  const auto bad_summary =
      nlohmann::json::parse(file_text(std::filesystem::path(dir / "pose-bad") / "summary.json"));
  EXPECT_FALSE(bad_summary["camera_fit"]["fits"].get<bool>());
  // Bad input: one clear error each.
  const CommandResult neither =
      evmocap({"calibrate", "--markers", dir / "board.yaml", "--out", dir / "x"});
  EXPECT_EQ(neither.exit_code, 1);
  EXPECT_NE(neither.err.find("give either an event file or --observations"), std::string::npos);
  std::ofstream(dir / "few.csv") << "t_s,body,marker,u_px,v_px\n0.1,board,0,1,1\n";
  const CommandResult few =
      evmocap({"calibrate", "--observations", dir / "few.csv", "--markers", dir / "board.yaml",
               "--geometry", "640x480", "--out", dir / "y"});
  EXPECT_EQ(few.exit_code, 1);
  EXPECT_NE(few.err.find("times show every LED of the target"), std::string::npos) << few.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "y"));
}

TEST(CliCalibrate, FromTheEventsOfAWavedBoard) {
  // The shipped scenario: nine LEDs on a board waved before a DAVIS346 (f 243 px, k1 -0.12),
  // through the LED pipeline to the calibration.
  TempDir dir;
  ASSERT_EQ(evmocap({"simulate", scenario("calibration-board"), "--out", dir / "sim"}).exit_code,
            0);
  const CommandResult run = evmocap({"calibrate", dir / "sim/events.aedat4", "--markers",
                                     dir / "sim/markers.yaml", "--out", dir / "cal"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto summary =
      nlohmann::json::parse(file_text(std::filesystem::path(dir / "cal") / "calibration.json"));
  const auto value = [&](const char* name) {
    return summary["parameters"][name]["value"].get<double>();
  };
  EXPECT_NEAR(value("fx_px"), 243.0, 0.015 * 243.0);
  EXPECT_NEAR(value("fy_px"), 243.0, 0.015 * 243.0);
  EXPECT_NEAR(value("cx_px"), 172.5, 3.0);
  EXPECT_NEAR(value("cy_px"), 129.5, 3.0);
  EXPECT_NEAR(value("k1"), -0.12, 0.01);
  EXPECT_LT(summary["rms_px"].get<double>(), 0.3);
  EXPECT_GT(summary["coverage"].get<double>(), 0.5);
}

/// The options a README command section's tables list (the first cell's backticked words that
/// start with '-'), per command; "reader" for the options of every command that reads events.
std::map<std::string, std::set<std::string>> readme_options() {
  std::ifstream readme(EVMOCAP_SOURCE_DIR "/README.md");
  std::map<std::string, std::set<std::string>> sections;
  std::string section;
  for (std::string line; std::getline(readme, line);) {
    if (line.rfind("## ", 0) == 0) section.clear();
    if (line.rfind("### ", 0) == 0) {
      section.clear();
      const std::size_t at = line.find("`evmocap ");
      if (at != std::string::npos) {
        const std::size_t start = at + 9;
        section = line.substr(start, line.find_first_of(" `", start) - start);
      } else if (line.find("Options of every command that reads events") != std::string::npos) {
        section = "reader";
      }
      continue;
    }
    if (section.empty() || line.rfind("| `", 0) != 0) continue;
    const std::string cell = line.substr(1, line.find(" |", 1));
    for (std::size_t open = cell.find('`'); open != std::string::npos;) {
      const std::size_t close = cell.find('`', open + 1);
      if (close == std::string::npos) break;
      const std::string word = cell.substr(open + 1, close - open - 1);
      const std::string name = word.substr(0, word.find(' '));
      if (!name.empty() && name[0] == '-') sections[section].insert(name);
      open = cell.find('`', close + 1);
    }
  }
  return sections;
}

/// The options `evmocap COMMAND --help` lists, but for --help itself.
std::set<std::string> help_options(const std::string& command) {
  const CommandResult help = evmocap({command, "--help"});
  std::set<std::string> names;
  std::istringstream lines(help.out);
  bool in_options = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("Options:", 0) == 0) in_options = true;
    if (!in_options || line.rfind("  -", 0) != 0) continue;
    std::string spec = line.substr(2, line.find(' ', 2) - 2);
    for (std::size_t start = 0; start < spec.size();) {
      const std::size_t comma = spec.find(',', start);
      const std::string name =
          spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (name != "-h" && name != "--help") names.insert(name);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  return names;
}

TEST(CliReadme, EveryCommandsOptionTableIsItsHelp) {
  const auto sections = readme_options();
  ASSERT_TRUE(sections.count("reader"));
  const std::set<std::string>& reader = sections.at("reader");
  const std::vector<std::string> commands = {
      "info",        "convert",  "simulate",       "simulate-tracker",
      "render",      "spectrum", "track",          "detect",
      "mot",         "pose",     "calibrate",      "eval-detections",
      "eval-tracks", "eval",     "train-detector", "demo"};
  for (const std::string& command : commands) {
    ASSERT_TRUE(sections.count(command) || command == "convert")
        << "no README table for " << command;
    std::set<std::string> documented =
        sections.count(command) ? sections.at(command) : std::set<std::string>{};
    const std::set<std::string> help = help_options(command);
    ASSERT_FALSE(help.empty()) << command;
    if (help.count("--max-backward-step-us")) documented.insert(reader.begin(), reader.end());
    EXPECT_EQ(documented, help) << "README's options of " << command << " differ from its --help";
  }
}

TEST(CliPose, ABodyOfThreeMarkersIsWarnedOfAsAmbiguous) {
  const auto dir = fresh_folder("pose-three");
  std::filesystem::create_directories(dir);
  const std::string camera =
      "image_width: 128\nimage_height: 128\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
      "  data: [100, 0, 64, 0, 100, 64, 0, 0, 1]\n";
  std::ofstream(dir / "camera.yaml") << camera;
  const std::string four =
      "bodies:\n  - name: quad\n    markers:\n"
      "      - {id: 0, frequency_hz: 740, position_m: [0.1, 0.1, 0.0]}\n"
      "      - {id: 1, frequency_hz: 1030, position_m: [-0.1, 0.1, 0.0]}\n"
      "      - {id: 2, frequency_hz: 1320, position_m: [-0.1, -0.1, 0.0]}\n";
  std::ofstream(dir / "three.yaml") << four;
  std::ofstream(dir / "four.yaml")
      << four << "      - {id: 3, frequency_hz: 1610, position_m: [0.1, -0.1, 0.0]}\n";
  // Three corners of a square 1 m ahead, seen face on: LEDs at 64 +- 10 px.
  std::ofstream(dir / "obs.csv") << "t_s,body,marker,u_px,v_px\n"
                                    "0.001,quad,0,74,74\n0.001,quad,1,54,74\n"
                                    "0.001,quad,2,54,54\n";
  for (const std::string layout : {"three", "four"}) {
    const CommandResult run =
        evmocap({"pose", "--observations", (dir / "obs.csv").string(), "--camera",
                 (dir / "camera.yaml").string(), "--markers", (dir / (layout + ".yaml")).string(),
                 "--out", (dir / ("out-" + layout)).string()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const bool warned = run.err.find("body 'quad' has three markers") != std::string::npos;
    EXPECT_EQ(warned, layout == "three") << layout << ": " << run.err;
  }
  std::filesystem::remove_all(dir);
}

TEST(CliPose, GravityFromTheMountingIsUsedAndBadValuesAreOneClearError) {
  const auto sim = fresh_folder("pose-gravity-sim");
  ASSERT_EQ(evmocap({"simulate-tracker", "--out", sim.string(), "--duration", "8", "--seed", "4"})
                .exit_code,
            0);
  const auto truth = nlohmann::json::parse(file_text(sim / "summary.json"))["gravity_camera"];
  ASSERT_EQ(truth.size(), 3U);
  const std::array<double, 3> given{truth[0].get<double>(), truth[1].get<double>(),
                                    truth[2].get<double>()};
  std::ostringstream gravity;
  gravity << std::setprecision(9) << given[0] << "," << given[1] << "," << given[2];
  const std::vector<std::string> pose = {"pose",
                                         "--observations",
                                         (sim / "observations.csv").string(),
                                         "--camera",
                                         (sim / "camera.yaml").string(),
                                         "--markers",
                                         (sim / "markers.yaml").string()};
  const auto with = [&](std::vector<std::string> extra, const std::string& out) {
    std::vector<std::string> arguments = pose;
    arguments.insert(arguments.end(), {"--out", (sim / out).string()});
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    return evmocap(arguments);
  };
  const CommandResult run = with({"--gravity", gravity.str()}, "given");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto body =
      nlohmann::json::parse(file_text(sim / "given/summary.json"))["smoother"]["ardrone"];
  EXPECT_TRUE(body["gravity_given"].get<bool>());
  EXPECT_DOUBLE_EQ(body["bias_px"].get<double>(), 0.25);  // modelled where gravity is given
  double cosine = 0.0;                                    // both are unit vectors
  for (std::size_t i = 0; i < 3; ++i) cosine += body["gravity_camera"][i].get<double>() * given[i];
  EXPECT_GT(std::abs(cosine), std::cos(3.0 * std::numbers::pi / 180.0));
  EXPECT_FALSE(tum_rows(sim / "given/ardrone.tum").empty());
  ASSERT_EQ(with({}, "estimated").exit_code, 0);
  const auto estimated =
      nlohmann::json::parse(file_text(sim / "estimated/summary.json"))["smoother"]["ardrone"];
  EXPECT_FALSE(estimated["gravity_given"].get<bool>());
  EXPECT_DOUBLE_EQ(estimated["bias_px"].get<double>(), 0.0);
  // Bad values: one line naming the option, nothing written.
  for (const auto& [extra, key] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"--gravity", "0,0,0"}, "--gravity"},
           {{"--gravity", "0,0,-1", "--estimator", "filter"}, "--gravity"},
           {{"--gravity", "0,0,-1", "--gravity-sigma-deg", "0"}, "--gravity-sigma-deg"},
           {{"--bias-px", "-2"}, "--bias-px"}}) {
    const CommandResult bad = with(extra, "bad");
    EXPECT_EQ(bad.exit_code, 1) << key;
    EXPECT_NE(bad.err.find(key), std::string::npos) << bad.err;
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
    EXPECT_FALSE(std::filesystem::exists(sim / "bad"));
  }
  EXPECT_NE(with({"--gravity", "0,1"}, "bad").exit_code, 0);  // not three numbers
  std::filesystem::remove_all(sim);
}

TEST(CliPose, GroundTruthLedPixelsGiveTheGroundTruthPose) {
  const auto sim = fresh_folder("pose-sim");
  const auto out = fresh_folder("pose-out");
  ASSERT_EQ(
      evmocap({"simulate", scenario("thesis-hover"), "--out", sim.string(), "--duration", "0.3"})
          .exit_code,
      0);
  // gt/leds.csv follows the observations contract (with an extra visible column).
  const CommandResult run = evmocap({"pose", "--observations", (sim / "gt/leds.csv").string(),
                                     "--camera", (sim / "camera.yaml").string(), "--markers",
                                     (sim / "markers.yaml").string(), "--out", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto estimated = tum_rows(out / "ardrone.tum");
  const auto truth = tum_rows(sim / "gt/ardrone_camera.tum");
  ASSERT_EQ(estimated.size(), truth.size());  // a pose at every observation time
  double worst_m = 0.0;
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    ASSERT_NEAR(estimated[i][0], truth[i][0], 1e-6);
    worst_m =
        std::max(worst_m, std::hypot(estimated[i][1] - truth[i][1], estimated[i][2] - truth[i][2],
                                     estimated[i][3] - truth[i][3]));
  }
  EXPECT_LT(worst_m, 0.002);  // exact pixels (4 decimals): a pose within 2 mm
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  EXPECT_DOUBLE_EQ(summary["coverage"]["ardrone"].get<double>(), 1.0);
  // The camera is used as given unless --refine-intrinsics asks otherwise.
  EXPECT_FALSE(summary["intrinsics"]["refined"].get<bool>());
  EXPECT_FALSE(std::filesystem::exists(out / "camera_refined.yaml"));
  // Observations that come LED by LED, each at its own time (here LED i 0.2 i ms after the
  // image it was measured in): each time is posed with the newest of every LED.
  {
    std::istringstream lines(file_text(sim / "gt/leds.csv"));
    std::string header;
    std::getline(lines, header);
    std::string line;
    std::vector<std::pair<double, std::string>> shifted;
    while (std::getline(lines, line)) {
      const std::size_t first = line.find(',');
      const std::size_t second = line.find(',', first + 1);
      const std::size_t third = line.find(',', second + 1);
      const int marker = std::stoi(line.substr(second + 1, third - second - 1));
      const double t_s = std::stod(line.substr(0, first)) + 0.0002 * marker;
      shifted.emplace_back(t_s, line.substr(first));
    }
    std::stable_sort(shifted.begin(), shifted.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::ofstream csv(sim / "async.csv");
    csv << header << "\n";
    for (const auto& [t_s, rest] : shifted)
      csv << std::fixed << std::setprecision(6) << t_s << rest << "\n";
  }
  const auto async_out = sim / "async-out";
  const CommandResult async =
      evmocap({"pose", "--observations", (sim / "async.csv").string(), "--camera",
               (sim / "camera.yaml").string(), "--markers", (sim / "markers.yaml").string(),
               "--out", async_out.string()});
  ASSERT_EQ(async.exit_code, 0) << async.err;
  const auto async_poses = tum_rows(async_out / "ardrone.tum");
  EXPECT_GT(async_poses.size(), 3 * truth.size());  // each LED its own time: four per image
  double async_worst_m = 0.0;
  std::size_t next = 0;
  for (const auto& pose : async_poses) {
    while (next + 1 < truth.size() && truth[next + 1][0] <= pose[0] + 1e-9) ++next;
    // The newest LED was seen in the image of `next`, up to 0.6 ms before the pose's time.
    async_worst_m = std::max(
        async_worst_m,
        std::hypot(pose[1] - truth[next][1], pose[2] - truth[next][2], pose[3] - truth[next][3]));
  }
  EXPECT_LT(async_worst_m, 0.005) << async_worst_m;
  const auto async_summary = nlohmann::json::parse(file_text(async_out / "summary.json"));
  EXPECT_GT(async_summary["coverage"]["ardrone"].get<double>(), 0.99);
  // Written LED by LED (each LED's track, one after the other), as a dataset may hold its
  // tracks: the observations are taken in time order, and give the same poses.
  {
    std::istringstream lines(file_text(sim / "gt/leds.csv"));
    std::string header;
    std::getline(lines, header);
    std::vector<std::pair<int, std::string>> by_led;
    for (std::string line; std::getline(lines, line);) {
      const std::size_t second = line.find(',', line.find(',') + 1);
      by_led.emplace_back(std::stoi(line.substr(second + 1)), line);
    }
    std::stable_sort(by_led.begin(), by_led.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::ofstream csv(sim / "by_led.csv");
    csv << header << "\n";
    csv << "0.0001,ardrone,0,nan,nan,0\n";  // an LED a tracker did not see
    for (const auto& [led, line] : by_led) csv << line << "\n";
  }
  const CommandResult by_led =
      evmocap({"pose", "--observations", (sim / "by_led.csv").string(), "--camera",
               (sim / "camera.yaml").string(), "--markers", (sim / "markers.yaml").string(),
               "--out", (sim / "by-led-out").string()});
  ASSERT_EQ(by_led.exit_code, 0) << by_led.err;
  EXPECT_NE(by_led.err.find("taken in time order"), std::string::npos) << by_led.err;
  EXPECT_NE(by_led.err.find("left out 1 of the lines"), std::string::npos) << by_led.err;
  EXPECT_EQ(file_text(sim / "by-led-out" / "ardrone.tum"), file_text(out / "ardrone.tum"));
  // An unknown body is a clear error naming the line.
  std::string csv = file_text(sim / "gt/leds.csv");
  csv.replace(csv.find(",ardrone,"), 9, ",nobody,");
  std::ofstream(sim / "bad.csv") << csv;
  const CommandResult bad =
      evmocap({"pose", "--observations", (sim / "bad.csv").string(), "--camera",
               (sim / "camera.yaml").string(), "--markers", (sim / "markers.yaml").string(),
               "--out", (sim / "bad-out").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("line 2: body 'nobody'"), std::string::npos) << bad.err;
  const CommandResult bad_hold =
      evmocap({"pose", "--observations", (sim / "gt/leds.csv").string(), "--camera",
               (sim / "camera.yaml").string(), "--markers", (sim / "markers.yaml").string(),
               "--out", (sim / "bad-hold").string(), "--hold-s", "-1"});
  EXPECT_EQ(bad_hold.exit_code, 1);
  EXPECT_NE(bad_hold.err.find("--hold-s"), std::string::npos) << bad_hold.err;
  EXPECT_FALSE(std::filesystem::exists(sim / "bad-hold"));
  std::filesystem::remove_all(sim);
  std::filesystem::remove_all(out);
}

namespace {

TEST(CliDetect, DetectsTheMarkerlessArenaIntoTheContractFilesAndScoresThem) {
  const auto sim = fresh_folder("detect-sim");
  const auto out = fresh_folder("detect-out");
  const auto scores = fresh_folder("detect-eval");
  ASSERT_EQ(evmocap({"simulate", scenario("arena-3-markerless"), "--out", sim.string(),
                     "--duration", "0.4"})
                .exit_code,
            0);
  const std::string events = (sim / "events.raw").string();
  const CommandResult run = evmocap(
      {"detect", events, "--camera", (sim / "camera.yaml").string(), "--out", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string csv = file_text(out / "detections.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes");
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  for (const char* key :
       {"windows", "detections", "events", "events_per_s", "frames_per_s", "latency_ms"})
    EXPECT_TRUE(summary.contains(key)) << key;
  EXPECT_TRUE(summary["latency_ms"].contains("p50"));
  EXPECT_TRUE(summary["latency_ms"].contains("p99"));
  EXPECT_EQ(summary["windows"].get<int>(), 21);  // 0.4 s of 20 ms windows, and the last one's end
  const CommandResult scored =
      evmocap({"eval-detections", "--detections", (out / "detections.csv").string(), "--gt",
               (sim / "gt/boxes.csv").string(), "--out", scores.string()});
  ASSERT_EQ(scored.exit_code, 0) << scored.err;
  const auto metrics = nlohmann::json::parse(file_text(scores / "summary.json"));
  for (const char* key : {"precision", "recall", "f1", "ap50", "ap50_95"})
    EXPECT_TRUE(metrics.contains(key)) << key;
  EXPECT_GT(metrics["precision"].get<double>(), 0.9) << scored.out;
  EXPECT_GT(metrics["recall"].get<double>(), 0.8) << scored.out;
  EXPECT_TRUE(std::filesystem::exists(scores / "precision_recall.svg"));
  EXPECT_TRUE(std::filesystem::exists(scores / "report.html"));
}

TEST(CliDetect, ACameraOfAnotherSizeOrAFileThatIsNoModelIsOneClearError) {
  const auto sim = fresh_folder("detect-bad-sim");
  ASSERT_EQ(evmocap({"simulate", scenario("arena-3-markerless"), "--out", sim.string(),
                     "--duration", "0.05"})
                .exit_code,
            0);
  const auto dir = fresh_folder("detect-bad");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "small.yaml")
      << "image_width: 320\nimage_height: 240\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
         "  data: [300, 0, 160, 0, 300, 120, 0, 0, 1]\n";
  const std::string events = (sim / "events.raw").string();
  const CommandResult other = evmocap({"detect", events, "--camera", (dir / "small.yaml").string(),
                                       "--out", (dir / "out").string()});
  EXPECT_NE(other.exit_code, 0);
  EXPECT_NE(other.err.find("the camera is 320x240 but the events are from a 640x480 sensor"),
            std::string::npos)
      << other.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  std::ofstream(dir / "text.model") << "t_s,x_min_px\n";
  const CommandResult cnn = evmocap({"detect", events, "--camera", (sim / "camera.yaml").string(),
                                     "--out", (dir / "cnn").string(), "--detector", "cnn",
                                     "--model", (dir / "text.model").string()});
  EXPECT_NE(cnn.exit_code, 0);
#ifdef EVMOCAP_WITH_TORCH
  EXPECT_NE(cnn.err.find("text.model: not an evmocap CNN detector model"), std::string::npos)
      << cnn.err;
#else
  EXPECT_NE(cnn.err.find("built without libtorch"), std::string::npos) << cnn.err;
#endif
  EXPECT_FALSE(std::filesystem::exists(dir / "cnn"));
  const CommandResult rotor_model = evmocap(
      {"detect", events, "--camera", (sim / "camera.yaml").string(), "--out",
       (dir / "rotor").string(), "--detector", "rotor", "--model", (dir / "text.model").string()});
  EXPECT_NE(rotor_model.err.find("the rotor detector takes no model"), std::string::npos)
      << rotor_model.err;
  std::ofstream(dir / "bad.csv") << "t_s,x_min_px\n";
  const CommandResult bad =
      evmocap({"eval-detections", "--detections", (dir / "bad.csv").string(), "--gt",
               (sim / "gt/boxes.csv").string(), "--out", (dir / "eval").string()});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("bad.csv: line 1: the header must start with t_s,x_min_px"),
            std::string::npos)
      << bad.err;
}

#ifdef EVMOCAP_WITH_TORCH
TEST(CliTrainDetector, ATinyTrainingMakesAModelThatDetectAndMotRun) {
  const auto train = fresh_folder("train-a");
  const auto validation = fresh_folder("train-b");
  const auto dir = fresh_folder("train-out");
  std::filesystem::create_directories(dir);
  ASSERT_EQ(evmocap({"simulate", scenario("arena-3-markerless"), "--out", train.string(),
                     "--duration", "0.3", "--seed", "11"})
                .exit_code,
            0);
  ASSERT_EQ(evmocap({"simulate", scenario("arena-3-markerless"), "--out", validation.string(),
                     "--duration", "0.2", "--seed", "12"})
                .exit_code,
            0);
  const std::string model = (dir / "tiny.model").string();
  const CommandResult trained =
      evmocap({"train-detector", "--data", train.string(), "--validation", validation.string(),
               "--out", model, "--max-steps", "3", "--batch", "4", "--width", "8"});
  ASSERT_EQ(trained.exit_code, 0) << trained.err;
  EXPECT_NE(trained.out.find("epoch 1/30: loss"), std::string::npos) << trained.out;
  const auto report = nlohmann::json::parse(file_text(model + ".json"));
  EXPECT_EQ(report["steps"].get<int>(), 3);
  // Windows end every 10 ms (20 ms long, half overlapping) from 10 ms to 10 ms past the
  // truth's last boxes, at 280 (and 180) ms.
  EXPECT_EQ(report["training_windows"].get<int>(), 29);
  EXPECT_EQ(report["validation_windows"].get<int>(), 19);
  // Again without --force: refused, the model kept.
  const CommandResult again = evmocap({"train-detector", "--data", train.string(), "--validation",
                                       validation.string(), "--out", model});
  EXPECT_NE(again.err.find("exists; --force replaces it"), std::string::npos) << again.err;
  // Fine-tuning from it: its weights and its width (8), whatever --width says.
  const std::string tuned = (dir / "tuned.model").string();
  const CommandResult fine = evmocap({"train-detector", "--data", train.string(), "--validation",
                                      validation.string(), "--out", tuned, "--init", model,
                                      "--max-steps", "2", "--batch", "4", "--width", "16"});
  ASSERT_EQ(fine.exit_code, 0) << fine.err;
  const std::string tuned_text = file_text(tuned);
  EXPECT_NE(tuned_text.find("\"width\":8,"), std::string::npos);
  EXPECT_NE(tuned_text.find("\"init\":\"" + model + "\""), std::string::npos);
  EXPECT_NE(tuned_text, file_text(model));
  std::ofstream(dir / "text.init") << "not a model\n";
  const CommandResult not_a_model =
      evmocap({"train-detector", "--data", train.string(), "--validation", validation.string(),
               "--out", (dir / "never.model").string(), "--init", (dir / "text.init").string()});
  EXPECT_NE(not_a_model.exit_code, 0);
  EXPECT_NE(not_a_model.err.find("text.init"), std::string::npos) << not_a_model.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "never.model"));
  const CommandResult no_init = evmocap(
      {"train-detector", "--data", train.string(), "--validation", validation.string(), "--out",
       (dir / "never.model").string(), "--init", (dir / "missing.model").string()});
  EXPECT_NE(no_init.err.find("'--init': '"), std::string::npos) << no_init.err;
  const CommandResult one =
      evmocap({"train-detector", "--data", train.string(), "--out", (dir / "one.model").string()});
  EXPECT_NE(one.err.find("'--validation': is needed with a single --data folder"),
            std::string::npos)
      << one.err;

  const CommandResult no_events =
      evmocap({"train-detector", "--data", dir.string(), "--validation", validation.string(),
               "--out", (dir / "none.model").string()});
  EXPECT_NE(no_events.exit_code, 0);
  EXPECT_NE(no_events.err.find("must hold one events.* file (it holds 0)"), std::string::npos)
      << no_events.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "none.model"));

  const std::string events = (validation / "events.raw").string();
  const std::string camera = (validation / "camera.yaml").string();
  const CommandResult detected = evmocap({"detect", events, "--camera", camera, "--model", model,
                                          "--out", (dir / "det").string(), "--min-score", "0.05"});
  ASSERT_EQ(detected.exit_code, 0) << detected.err;
  const auto summary = nlohmann::json::parse(file_text(dir / "det" / "summary.json"));
  EXPECT_EQ(summary["detector"].get<std::string>(), "cnn");
  EXPECT_GE(summary["windows"].get<int>(), 10);
  const std::string csv = file_text(dir / "det" / "detections.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score,votes");
  const CommandResult tracked = evmocap({"mot", events, "--camera", camera, "--detector", "cnn",
                                         "--model", model, "--out", (dir / "mot").string()});
  ASSERT_EQ(tracked.exit_code, 0) << tracked.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "mot" / "tracks.csv"));

  const auto davis = fresh_folder("train-davis");
  ASSERT_EQ(
      evmocap({"simulate", scenario("davis-rig"), "--out", davis.string(), "--duration", "0.05"})
          .exit_code,
      0);
  const CommandResult other = evmocap({"detect", (davis / "events.aedat4").string(), "--camera",
                                       (davis / "camera.yaml").string(), "--model", model, "--out",
                                       (dir / "davis").string()});
  EXPECT_NE(other.exit_code, 0);
  EXPECT_NE(
      other.err.find("'--model': the model takes a 640 x 480 sensor; the camera is 346 x 260"),
      std::string::npos)
      << other.err;
  for (const auto& folder : {train, validation, dir, davis}) std::filesystem::remove_all(folder);
}
#endif

}  // namespace

namespace {

TEST(CliMot, TracksTheMarkerlessArenaIntoTheContractFilesWithMetresAndScoresThem) {
  const auto sim = fresh_folder("mot-sim");
  const auto out = fresh_folder("mot-out");
  const auto scores = fresh_folder("mot-eval");
  ASSERT_EQ(evmocap({"simulate", scenario("arena-3-markerless"), "--out", sim.string(),
                     "--duration", "0.6"})
                .exit_code,
            0);
  const CommandResult run =
      evmocap({"mot", (sim / "events.raw").string(), "--camera", (sim / "camera.yaml").string(),
               "--out", out.string(), "--plane-z-m", "1.0"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string csv = file_text(out / "tracks.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t_s,id,x_min_px,y_min_px,x_max_px,y_max_px,score,state,vx_px_per_s,vy_px_per_s,x_m,"
            "y_m,z_m");
  EXPECT_TRUE(std::filesystem::exists(out / "detections.csv"));
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  for (const char* key : {"windows", "detections", "events", "events_per_s", "frames_per_s",
                          "latency_ms", "tracker", "identities", "tracking_ms", "world"})
    EXPECT_TRUE(summary.contains(key)) << key;
  EXPECT_EQ(summary["tracker"], "kalman");
  // Every row's metres lie on the plane asked for, inside the arena.
  std::istringstream rows(csv);
  std::string line;
  std::getline(rows, line);
  int count = 0;
  while (std::getline(rows, line)) {
    const std::vector<std::string> fields = csv_fields(line);
    ASSERT_EQ(fields.size(), 13u) << line;
    EXPECT_NEAR(std::stod(fields[12]), 1.0, 1e-6);
    EXPECT_LT(std::abs(std::stod(fields[10])), 1.5) << line;
    ++count;
  }
  EXPECT_GT(count, 40);
  const CommandResult scored =
      evmocap({"eval-tracks", "--tracks", (out / "tracks.csv").string(), "--gt",
               (sim / "gt/boxes.csv").string(), "--out", scores.string()});
  ASSERT_EQ(scored.exit_code, 0) << scored.err;
  const auto metrics = nlohmann::json::parse(file_text(scores / "summary.json"));
  for (const char* key : {"mota", "idf1", "id_switches", "fragmentations", "precision", "recall"})
    EXPECT_TRUE(metrics.contains(key)) << key;
  EXPECT_GT(metrics["recall"].get<double>(), 0.7) << scored.out;
  EXPECT_TRUE(std::filesystem::exists(scores / "identities.svg"));
  EXPECT_TRUE(std::filesystem::exists(scores / "report.html"));
  // Without a plane, the simulator's scenario beside the events gives the drones' width and the
  // range comes from the box size: positions near the true ones (gt/<body>_world.tum).
  const auto placed = fresh_folder("mot-placed");
  ASSERT_EQ(evmocap({"mot", (sim / "events.raw").string(), "--camera",
                     (sim / "camera.yaml").string(), "--out", placed.string()})
                .exit_code,
            0);
  std::vector<std::vector<std::array<double, 4>>> truth;  // per body: t, x, y, z
  for (const char* body : {"tello1", "tello2", "tello3"}) {
    std::istringstream tum(file_text(sim / "gt" / (std::string(body) + "_world.tum")));
    truth.emplace_back();
    for (std::string row; std::getline(tum, row);) {
      if (row.empty() || row[0] == '#') continue;
      std::istringstream fields(row);
      std::array<double, 4> sample{};
      fields >> sample[0] >> sample[1] >> sample[2] >> sample[3];
      truth.back().push_back(sample);
    }
  }
  std::vector<double> errors_m;
  std::istringstream placed_rows(file_text(placed / "tracks.csv"));
  std::getline(placed_rows, line);
  while (std::getline(placed_rows, line)) {
    const std::vector<std::string> fields = csv_fields(line);
    if (fields.size() < 13 || fields[10].empty()) continue;
    const double t_s = std::stod(fields[0]);
    double nearest_m = 1e9;
    for (const auto& samples : truth) {
      const auto at = std::lower_bound(samples.begin(), samples.end(), t_s,
                                       [](const auto& sample, double t) { return sample[0] < t; });
      if (at == samples.end()) continue;
      nearest_m = std::min(
          nearest_m, std::hypot((*at)[1] - std::stod(fields[10]), (*at)[2] - std::stod(fields[11]),
                                (*at)[3] - std::stod(fields[12])));
    }
    errors_m.push_back(nearest_m);
  }
  ASSERT_GT(errors_m.size(), 40u);
  std::nth_element(errors_m.begin(),
                   errors_m.begin() + static_cast<std::ptrdiff_t>(errors_m.size() / 2),
                   errors_m.end());
  EXPECT_LT(errors_m[errors_m.size() / 2], 0.15);
  // The tracks, the detections and the true boxes drawn over the events.
  const auto frames = fresh_folder("mot-render");
  const CommandResult drawn = evmocap(
      {"render", (sim / "events.raw").string(), "--out", frames.string(), "--window", "20ms",
       "--start", "300ms", "--frames", "2", "--no-mp4", "--boxes", (out / "tracks.csv").string(),
       "--boxes", (out / "detections.csv").string(), "--boxes", (sim / "gt/boxes.csv").string()});
  ASSERT_EQ(drawn.exit_code, 0) << drawn.err;
  EXPECT_TRUE(std::filesystem::exists(frames / "frame_00001.png"));
}

TEST(CliMot, TracksAGivenDetectionsFileWithEitherTracker) {
  const auto dir = fresh_folder("mot-given");
  std::filesystem::create_directories(dir);
  // Two boxes moving apart for 0.5 s, one window missing in the middle.
  std::ostringstream csv;
  csv << "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n";
  for (int w = 1; w <= 25; ++w) {
    if (w == 12) continue;
    const double t = w * 0.02;
    csv << t << "," << 100 + 40 * t << ",100," << 130 + 40 * t << ",130,0.9\n";
    csv << t << "," << 300 - 40 * t << ",200," << 330 - 40 * t << ",230,0.8\n";
  }
  std::ofstream(dir / "det.csv") << csv.str();
  for (const std::string tracker : {"kalman", "idtrack"}) {
    const auto out = dir / tracker;
    const CommandResult run = evmocap({"mot", "--detections", (dir / "det.csv").string(), "--out",
                                       out.string(), "--tracker", tracker});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
    EXPECT_EQ(summary["identities"].get<int>(), 2) << tracker;
    EXPECT_EQ(summary["tracked_windows"].get<int>(), 25) << tracker;  // the gap stepped through
    // Every detected window has its drones' rows (a kalman track's first two, tentative, are
    // written once it is confirmed), in time order; with --live, they start at confirmation.
    const std::string rows = file_text(out / "tracks.csv");
    EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 1 + 2 * 24 + 2) << tracker;
    EXPECT_EQ(rows.find("0.020000,"), rows.find('\n') + 1) << tracker;
  }
  const auto live = dir / "live";
  ASSERT_EQ(
      evmocap({"mot", "--detections", (dir / "det.csv").string(), "--out", live.string(), "--live"})
          .exit_code,
      0);
  const std::string rows = file_text(live / "tracks.csv");
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 1 + 2 * 24 + 2 - 4);
  EXPECT_EQ(rows.find("0.060000,"), rows.find('\n') + 1);
}

TEST(CliMot, GivenDetectionsWithoutACameraAreTrackedInsideTheImageTheyShow) {
  // A drone flying out over the right edge of a 640 px wide image (its boxes clipped there),
  // another in the middle so that the boxes reach the image's bottom. Without a camera the
  // image is as large as the boxes reach: the leaving drone's track is not reported past the
  // edge, where it would otherwise coast on for 0.5 s, and a few windows after it left at most.
  const auto dir = fresh_folder("mot-extent");
  std::filesystem::create_directories(dir);
  std::ostringstream csv;
  csv << "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n";
  for (int w = 1; w <= 60; ++w) {
    const double t = w * 0.02;
    const double x_min = 500.0 + 200.0 * t;
    if (x_min < 625.0)
      csv << t << "," << x_min << ",100," << std::min(640.0, x_min + 30.0) << ",130,0.9\n";
    csv << t << ",300,440,340,480,0.9\n";
  }
  std::ofstream(dir / "det.csv") << csv.str();
  const auto out = dir / "out";
  const CommandResult run =
      evmocap({"mot", "--detections", (dir / "det.csv").string(), "--out", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::istringstream rows(file_text(out / "tracks.csv"));
  std::string line;
  std::getline(rows, line);
  int leaving_rows = 0;
  while (std::getline(rows, line)) {
    const std::vector<std::string> f = csv_fields(line);
    ASSERT_GE(f.size(), 6u) << line;
    const double x_min = std::stod(f[2]);
    const double x_max = std::stod(f[4]);
    EXPECT_LE(x_max, 640.0) << line;
    if (x_min > 400.0) {
      ++leaving_rows;
      EXPECT_LT(x_min, 640.0) << line;
      EXPECT_LE(std::stod(f[0]), 0.72) << line;  // last seen at 0.62 s
    }
  }
  EXPECT_GE(leaving_rows, 20);
}

TEST(CliMot, BadOptionsAreOneClearError) {
  const auto dir = fresh_folder("mot-bad");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "det.csv")
      << "t_s,x_min_px,y_min_px,x_max_px,y_max_px,score\n0.02,0,0,9,9,1\n";
  const std::string det = (dir / "det.csv").string();
  const auto error_of = [&](std::vector<std::string> args) {
    const CommandResult r = evmocap(std::move(args));
    EXPECT_NE(r.exit_code, 0);
    return r.err;
  };
  EXPECT_NE(
      error_of({"mot", "--detections", det, "--out", (dir / "a").string(), "--tracker", "sort"})
          .find("'sort' is neither kalman nor idtrack"),
      std::string::npos);
  EXPECT_NE(error_of({"mot", "--out", (dir / "b").string()})
                .find("give EVENTS and --camera, or --detections"),
            std::string::npos);
  EXPECT_NE(
      error_of({"mot", "--detections", det, "--out", (dir / "c").string(), "--plane-z-m", "1"})
          .find("needs the camera's pose: give --scenario"),
      std::string::npos);
  EXPECT_NE(error_of({"mot", "--detections", det, "--out", (dir / "d").string(), "--tracker",
                      "idtrack", "--chassis-width-px", "-3"})
                .find("--chassis-width-px"),
            std::string::npos);
  // A window under a microsecond is refused, as detect refuses it.
  EXPECT_NE(
      error_of({"mot", "--detections", det, "--out", (dir / "f").string(), "--window-ms", "0.0001"})
          .find("'--window-ms': must be at least 1 us"),
      std::string::npos);
  std::ofstream(dir / "tracks.csv") << "t_s,id,x_min_px\n";
  EXPECT_NE(error_of({"eval-tracks", "--tracks", (dir / "tracks.csv").string(), "--gt", det,
                      "--out", (dir / "e").string()})
                .find("line 1: the header must start with t_s,id,x_min_px"),
            std::string::npos);
  for (const char* folder : {"a", "b", "c", "d", "e", "f"})
    EXPECT_FALSE(std::filesystem::exists(dir / folder));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// evmocap fly

TEST(CliFly, FliesTheCrossingMissionOnTheLedMocapIntoTheContractFiles) {
  const auto out = fresh_folder("fly-crossing");
  const CommandResult run =
      evmocap({"fly", std::string(EVMOCAP_SOURCE_DIR) + "/missions/crossing-3.yaml", "--out",
               out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  for (const char* key :
       {"t_mission_s", "min_separation_m", "d_safe_violations", "boundary_violation_rate",
        "collisions", "replan_ms", "mocap_to_command_ms", "infeasible_steps"})
    EXPECT_TRUE(summary.contains(key)) << key;
  EXPECT_EQ(summary["mocap"], "markers");
  EXPECT_TRUE(summary["completed"].get<bool>());
  EXPECT_EQ(summary["d_safe_violations"], 0);
  EXPECT_EQ(summary["collisions"], 0);
  EXPECT_GE(summary["min_separation_m"].get<double>(), 0.3);
  EXPECT_LE(summary["boundary_violation_rate"].get<double>(), 0.02);
  EXPECT_GT(summary["t_mission_s"].get<double>(), 4.0);
  EXPECT_LT(summary["t_mission_s"].get<double>(), 15.0);
  for (const char* drone : {"tello1", "tello2", "tello3"}) {
    EXPECT_TRUE(summary["replan_ms"]["per_drone"].contains(drone)) << drone;
    const auto truth = tum_rows(out / (std::string(drone) + "_true.tum"));
    const auto estimate = tum_rows(out / (std::string(drone) + "_est.tum"));
    ASSERT_GT(truth.size(), 500u);
    ASSERT_GT(estimate.size(), 2000u);  // the LED pipeline's poses, ~1 kHz
    // The estimates are in the world frame: near the truth sampled at the same time.
    double worst = 0.0;
    for (std::size_t k = 0; k < estimate.size(); k += 50) {
      const double t = estimate[k][0];
      const auto& near = *std::min_element(
          truth.begin(), truth.end(),
          [&](const auto& a, const auto& b) { return std::abs(a[0] - t) < std::abs(b[0] - t); });
      if (std::abs(near[0] - t) > 0.006) continue;
      worst = std::max(worst, std::hypot(near[1] - estimate[k][1], near[2] - estimate[k][2],
                                         near[3] - estimate[k][3]));
    }
    EXPECT_LT(worst, 0.10) << drone;
  }
  const std::string commands = file_text(out / "commands.csv");
  EXPECT_EQ(commands.substr(0, commands.find('\n')), "t_s,drone,vx,vy,vz,yaw_rate,rc");
  EXPECT_NE(commands.find(",tello2,"), std::string::npos);
  EXPECT_NE(commands.find(",rc "), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(out / "report.html"));
  EXPECT_TRUE(std::filesystem::exists(out / "paths.svg"));
  EXPECT_TRUE(std::filesystem::exists(out / "separation.svg"));
}

TEST(CliFly, AMissionWithFaultsOnTheTruthIsFlownAndSaysWhatHappened) {
  const auto dir = fresh_folder("fly-faults");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "mission.yaml") << R"(name: faults
d_safe_m: 0.25
corridor_half_width_m: 0.3
max_speed_mps: 1.0
mocap: truth
drones:
  - {name: a, start_m: [-0.8, 0.0, 0.0], path: square, size_m: 0.8, centre_m: [-0.3, 0.0, 0.9]}
  - {name: b, start_m: [0.8, 0.0, 0.0], waypoints_m: [[-0.6, 0.2, 0.9]]}
  - {name: c, start_m: [0.0, 0.7, 0.0], path: lawnmower, size_m: 0.8, centre_m: [0.0, 0.2, 1.0]}
faults:
  - {type: mocap_loss, drone: a, at_s: 4.0, duration_s: 0.5}
  - {type: wind, drone: b, at_s: 3.0, duration_s: 3.0, velocity_mps: [0.0, 0.3, 0.0]}
)";
  const auto out = dir / "out";
  const CommandResult run =
      evmocap({"fly", (dir / "mission.yaml").string(), "--out", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto summary = nlohmann::json::parse(file_text(out / "summary.json"));
  EXPECT_TRUE(summary["completed"].get<bool>());
  EXPECT_EQ(summary["collisions"], 0);
  EXPECT_EQ(summary["d_safe_violations"], 0);
  EXPECT_LE(summary["boundary_violation_rate"].get<double>(), 0.02);
  const std::string notes = summary["notes"].dump();
  EXPECT_NE(notes.find("the mocap loses it"), std::string::npos) << notes;
  EXPECT_NE(notes.find("does not follow its commands"), std::string::npos) << notes;
  EXPECT_NE(run.out.find("collisions"), std::string::npos);
}

TEST(CliFly, BadMissionsAreOneClearError) {
  const auto dir = fresh_folder("fly-bad");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "unknown.yaml")
      << "d_safe_m: 0.3\ncorridor_half_width_m: 0.3\nmax_speed_mps: 1\nwobble: 2\ndrones:\n"
         "  - {name: a, start_m: [0, 0, 0], waypoints_m: [[1, 0, 1]]}\n";
  std::ofstream(dir / "shape.yaml")
      << "d_safe_m: 0.3\ncorridor_half_width_m: 0.3\nmax_speed_mps: 1\ndrones:\n"
         "  - {name: a, start_m: [0, 0, 0], path: hexagon, size_m: 1}\n";
  std::ofstream(dir / "broken.yaml") << "drones: [\n";
  for (const auto& [file, expected] :
       std::vector<std::pair<std::string, std::string>>{{"unknown.yaml", "wobble"},
                                                        {"shape.yaml", "drones[0].path"},
                                                        {"broken.yaml", "broken.yaml"},
                                                        {"missing.yaml", "missing.yaml"}}) {
    const CommandResult run =
        evmocap({"fly", (dir / file).string(), "--out", (dir / ("out-" + file)).string()});
    EXPECT_NE(run.exit_code, 0) << file;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_NE(run.err.find("evmocap: error: "), std::string::npos) << run.err;
    EXPECT_NE(run.err.find(expected), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir / ("out-" + file))) << file;
  }
}
