#include <gtest/gtest.h>

#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/detect/cnn_dataset.hpp>
#include <evmocap/detect/cnn_detector.hpp>
#include <evmocap/detect/cnn_training.hpp>
#include <evmocap/eval/detection_eval.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "rotor_stream.hpp"

namespace evmocap::detect {
namespace {

namespace fs = std::filesystem;

struct Truths final : sim::GroundTruthSink {
  std::vector<TruthBox> boxes;
  std::vector<std::string> names;
  void on_pose(double, std::size_t, const RigidTransform&, const RigidTransform&) override {}
  void on_led(double, std::size_t, int, const Eigen::Vector2d&, bool) override {}
  void on_box(double t_s, std::size_t body, const sim::BoxTruth& box) override {
    if (!box.in_image) return;
    boxes.push_back({std::llround(t_s * 1e6),
                     std::to_string(body),
                     {box.x_min_px, box.y_min_px, box.x_max_px, box.y_max_px},
                     box.visible_fraction});
  }
};

struct Recording {
  SensorGeometry sensor;
  std::vector<Event> events;
  std::vector<TruthBox> truths;
};

Recording simulate(const std::string& scenario_name, double duration_s, std::uint64_t seed) {
  sim::Scenario scenario =
      sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/" + scenario_name + ".yaml");
  scenario.duration_s = duration_s;
  scenario.seed = seed;
  sim::Simulator simulator(std::move(scenario));
  Recording recording;
  recording.sensor = simulator.geometry();
  Truths truths;
  simulator.run(
      [&](EventSpan batch) {
        recording.events.insert(recording.events.end(), batch.begin(), batch.end());
      },
      &truths);
  recording.truths = std::move(truths.boxes);
  return recording;
}

fs::path temporary_folder() {
  return fs::temp_directory_path() / ("evmocap-cnn-test-" + std::to_string(::getpid()));
}

fs::path temporary(const std::string& name) {
  fs::create_directories(temporary_folder());
  return temporary_folder() / name;
}

/// Removes the models the tests wrote once they have all run.
struct TemporaryFolderCleanup final : ::testing::Environment {
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(temporary_folder(), ignored);
  }
};
[[maybe_unused]] ::testing::Environment* const kCleanup =
    ::testing::AddGlobalTestEnvironment(new TemporaryFolderCleanup);

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream file(path, std::ios::binary);
  file << bytes;
}

/// A model trained for a few steps, once for the tests that need one.
const fs::path& tiny_model() {
  static const fs::path path = [] {
    const Recording recording = simulate("arena-3-markerless", 0.3, 5);
    CnnDataset data;
    CnnInputConfig input;
    input.sensor = recording.sensor;
    CnnDatasetBuilder builder(data, input, recording.truths);
    builder.push(recording.events);
    builder.flush();
    CnnTrainingConfig config;
    config.batch = 4;
    config.width = 8;
    config.max_steps = 4;
    config.threads = 2;
    const fs::path model = temporary("tiny.model");
    const CnnTrainingReport report = train_cnn_detector(data, data, config, model);
    EXPECT_EQ(report.steps, 4);
    EXPECT_EQ(report.epochs.size(), 1u);
    return model;
  }();
  return path;
}

TEST(CnnDetector, ATinyTrainingWritesAModelThatLoadsAndRunsOnEvents) {
  const fs::path& path = tiny_model();
  ASSERT_TRUE(fs::exists(path));
  const auto model = load_cnn_model(path);
  const CnnModelHeader& header = model_header(*model);
  EXPECT_EQ(header.sensor, (SensorGeometry{640, 480}));
  EXPECT_EQ(header.width, 8);
  EXPECT_NE(header.training_json.find("\"steps\":4"), std::string::npos);
  EXPECT_GT(model_parameters(*model), 10000);

  const Recording recording = simulate("arena-3-markerless", 0.1, 6);
  CnnDetectorConfig config;
  config.sensor = recording.sensor;
  config.min_score = 0.01;  // an untrained network's peaks, to check the boxes' bounds
  CnnDetector detector(model, config);
  std::size_t windows = 0;
  std::size_t boxes = 0;
  const auto check = [&](std::int64_t t_end_us, std::span<const Detection> found, std::size_t) {
    ++windows;
    EXPECT_EQ(t_end_us % 20000, 0);
    for (const Detection& d : found) {
      ++boxes;
      EXPECT_GE(d.x_min_px, 0.0);
      EXPECT_LE(d.x_max_px, 640.0);
      EXPECT_GE(d.y_min_px, 0.0);
      EXPECT_LE(d.y_max_px, 480.0);
      EXPECT_LT(d.x_min_px, d.x_max_px);
      EXPECT_GE(d.score, 0.01);
      EXPECT_EQ(d.t_us, t_end_us);
    }
  };
  detector.push(recording.events, check);
  detector.flush(check);
  EXPECT_GE(windows, 5u);  // 0.1 s, and the sensor's latency past it
  EXPECT_LE(windows, 6u);
  EXPECT_LE(boxes, windows * 64u);
}

TEST(CnnDetector, FineTuningStartsFromAModelMadeForTheSameFrames) {
  const Recording recording = simulate("arena-3-markerless", 0.2, 7);
  const auto frames = [&](int downscale) {
    CnnDataset data;
    CnnInputConfig input;
    input.sensor = recording.sensor;
    input.downscale = downscale;
    CnnDatasetBuilder builder(data, input, recording.truths);
    builder.push(recording.events);
    builder.flush();
    return data;
  };
  CnnTrainingConfig config;
  config.batch = 4;
  config.width = 16;  // the init model's 8 is taken instead
  config.max_steps = 2;
  config.init_model = tiny_model();
  const CnnDataset same = frames(4);
  const fs::path tuned = temporary("tuned.model");
  (void)train_cnn_detector(same, same, config, tuned);
  const auto model = load_cnn_model(tuned);
  EXPECT_EQ(model_header(*model).width, 8);
  EXPECT_EQ(model_parameters(*load_cnn_model(tiny_model())), model_parameters(*model));
  const CnnDataset coarser = frames(8);
  try {
    (void)train_cnn_detector(coarser, coarser, config, temporary("never.model"));
    ADD_FAILURE() << "a model for cells of 4 px fine-tuned on cells of 8 px";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cells of 4"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(temporary("never.model")));
}

TEST(CnnDetector, ABoxRepeatingAHigherScoringOneIsDropped) {
  const auto box = [](double x, double score) {
    Detection d;
    d.x_min_px = x;
    d.y_min_px = 100.0;
    d.x_max_px = x + 100.0;
    d.y_max_px = 200.0;
    d.score = score;
    return d;
  };
  // IoU with the first: 0.82 (x + 10), 0.54 (x + 30, two drones one over the other), 0 (apart).
  std::vector<Detection> boxes{box(110.0, 0.6), box(100.0, 0.9), box(130.0, 0.8), box(400.0, 0.5)};
  drop_repeated_boxes(boxes, 0.7);
  ASSERT_EQ(boxes.size(), 3u);
  EXPECT_EQ(boxes[0].x_min_px, 100.0);
  EXPECT_EQ(boxes[1].x_min_px, 130.0);
  EXPECT_EQ(boxes[2].x_min_px, 400.0);
  drop_repeated_boxes(boxes, 0.5);
  EXPECT_EQ(boxes.size(), 2u);
  drop_repeated_boxes(boxes, 1.0);
  EXPECT_EQ(boxes.size(), 2u);
}

TEST(CnnDetector, APartOfALargeDronesBoxIsDroppedButNotADroneUnderABlend) {
  const auto box = [](double x_min, double y_min, double size, double score) {
    Detection d;
    d.x_min_px = x_min;
    d.y_min_px = y_min;
    d.x_max_px = x_min + size;
    d.y_max_px = y_min + size;
    d.score = score;
    return d;
  };
  // A near drone's box (200 px) and the network's boxes of two of its rotors, inside it.
  std::vector<Detection> whole{box(100.0, 100.0, 200.0, 0.9), box(110.0, 110.0, 80.0, 0.5),
                               box(200.0, 180.0, 90.0, 0.4)};
  drop_repeated_boxes(whole, 0.7, 0.8);
  ASSERT_EQ(whole.size(), 1u);
  EXPECT_EQ(whole[0].score, 0.9);
  // Off (1), both parts stay; a part half outside the larger box stays.
  whole = {box(100.0, 100.0, 200.0, 0.9), box(110.0, 110.0, 80.0, 0.5),
           box(250.0, 150.0, 100.0, 0.4)};
  drop_repeated_boxes(whole, 0.7, 1.0);
  EXPECT_EQ(whole.size(), 3u);
  drop_repeated_boxes(whole, 0.7, 0.8);
  EXPECT_EQ(whole.size(), 2u);
  // A part scoring above the whole stays, but does not make the whole a blend of two drones:
  // the lower part still goes (it is a small share of the whole, as no drone of a blend is).
  whole = {box(100.0, 100.0, 200.0, 0.6), box(110.0, 110.0, 80.0, 0.8),
           box(200.0, 180.0, 90.0, 0.4)};
  drop_repeated_boxes(whole, 0.7, 0.8);
  ASSERT_EQ(whole.size(), 2u);
  EXPECT_EQ(whole[0].score, 0.8);
  EXPECT_EQ(whole[1].score, 0.6);
  // A second peak of one drone, a little smaller and nested in the first (92 x 90 px in
  // 111 x 106, IoU 0.57, 88 % inside; scene 9102): a repeat, though not 1.5 times smaller.
  Detection first = box(426.0, 240.0, 111.0, 0.8);
  first.y_max_px = 346.0;
  Detection second = box(415.0, 247.0, 92.0, 0.5);
  second.y_max_px = 337.0;
  std::vector<Detection> peaks{first, second};
  drop_repeated_boxes(peaks, 0.7, 0.8);
  EXPECT_EQ(peaks.size(), 1u);
  peaks = {first, second};
  drop_repeated_boxes(peaks, 0.7, 1.0);
  EXPECT_EQ(peaks.size(), 2u);
  // Two drones one over the other: the network's blend of both (55 x 63 px) holds most of the
  // lower drone's box, so the upper drone's box inside the blend is no part of it.
  Detection blend = box(355.0, 92.0, 55.0, 0.37);
  blend.y_max_px = 155.0;
  std::vector<Detection> crossing{box(367.0, 125.0, 40.0, 0.82), blend,
                                  box(359.0, 85.0, 43.0, 0.34)};
  drop_repeated_boxes(crossing, 0.7, 0.8);
  EXPECT_EQ(crossing.size(), 3u);
}

TEST(CnnDetector, AWindowWithoutEventsGivesNoDetection) {
  const auto model = load_cnn_model(tiny_model());
  CnnDetectorConfig config;
  config.sensor = {640, 480};
  CnnDetector detector(model, config);
  std::size_t windows = 0;
  const auto count = [&](std::int64_t, std::span<const Detection>, std::size_t) { ++windows; };
  detector.push({}, count);
  detector.flush(count);
  EXPECT_EQ(windows, 0u);
  const std::vector<float> zeros(4 * 160 * 120, 0.0f);
  EXPECT_TRUE(detector.detect_frame({20000, 0, 160, 120, zeros}).empty());
}

TEST(CnnDetector, BadModelFilesAndAnotherSensorAreClearErrors) {
  EXPECT_THROW((void)load_cnn_model(temporary("missing.model")), IoError);

  const fs::path text = temporary("text.model");
  write_file(text, "t_s,x_min_px\n1,2\n");
  try {
    (void)load_cnn_model(text);
    ADD_FAILURE() << "a CSV file loaded as a model";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("not an evmocap CNN detector model"), std::string::npos);
  }

  std::ifstream in(tiny_model(), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t header_end = bytes.find('\n', bytes.find('\n') + 1) + 1;

  const fs::path newer = temporary("newer.model");
  std::string newer_bytes = bytes;
  newer_bytes.replace(newer_bytes.find("\"format_version\":1"), 18, "\"format_version\":2");
  write_file(newer, newer_bytes);
  try {
    (void)load_cnn_model(newer);
    ADD_FAILURE() << "a model of format version 2 loaded";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("format version 2"), std::string::npos);
  }

  const fs::path corrupt = temporary("corrupt.model");
  write_file(corrupt, bytes.substr(0, header_end) + "not a torch archive at all");
  try {
    (void)load_cnn_model(corrupt);
    ADD_FAILURE() << "a model with corrupt weights loaded";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("weights cannot be read"), std::string::npos);
    EXPECT_EQ(e.byte_offset(), header_end);
  }

  const fs::path truncated = temporary("truncated.model");
  write_file(truncated, bytes.substr(0, header_end + (bytes.size() - header_end) / 2));
  EXPECT_THROW((void)load_cnn_model(truncated), FormatError);

  // Weights of another width than the header states.
  const fs::path mismatched = temporary("mismatched.model");
  std::string mismatched_bytes = bytes;
  mismatched_bytes.replace(mismatched_bytes.find("\"width\":8"), 9, "\"width\":9");
  write_file(mismatched, mismatched_bytes);
  try {
    (void)load_cnn_model(mismatched);
    ADD_FAILURE() << "weights of width 8 loaded as width 9";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("do not fit"), std::string::npos);
  }

  const auto model = load_cnn_model(tiny_model());
  CnnDetectorConfig config;
  config.sensor = {346, 260};
  try {
    CnnDetector detector(model, config);
    ADD_FAILURE() << "a VGA model ran on a DAVIS346";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "model");
    EXPECT_NE(e.detail().find("640 x 480"), std::string::npos);
    EXPECT_NE(e.detail().find("346 x 260"), std::string::npos);
  }
  // Each setting out of range, the others at their defaults: one ConfigError each.
  const std::vector<std::function<void(CnnDetectorConfig&)>> spoilers{
      [](CnnDetectorConfig& c) { c.min_rotor_cells = -1; },
      [](CnnDetectorConfig& c) { c.min_rotor_votes_per_20ms = -1.0; },
      [](CnnDetectorConfig& c) { c.keep_hidden_us = -1; },
      [](CnnDetectorConfig& c) { c.max_inside_share = 0.0; },
      [](CnnDetectorConfig& c) { c.rotor_fit_max_px = -1.0; },
      [](CnnDetectorConfig& c) { c.rotor_box_min_score = 0.0; },
      [](CnnDetectorConfig& c) { c.rotor_merge_gap_px = -1.0; }};
  for (const auto& spoil : spoilers) {
    CnnDetectorConfig bad;
    bad.sensor = {640, 480};
    spoil(bad);
    EXPECT_THROW(CnnDetector(model, bad), ConfigError);
  }
}

const fs::path kShippedModel = fs::path(EVMOCAP_MODEL_DIR) / "drone-detector-vga.model";

/// The shipped model's detections on `events`, scored against `truths` at IoU 0.5 (truths less
/// than half visible ignored).
eval::DetectionEvalResult shipped_model_on(SensorGeometry sensor, std::span<const Event> events,
                                           std::span<const TruthBox> truths,
                                           const CnnDetectorConfig& settings = {}) {
  CnnDetectorConfig config = settings;
  config.sensor = sensor;
  CnnDetector detector(load_cnn_model(kShippedModel), config);
  std::vector<ScoredBox> found;
  const auto keep = [&](std::int64_t t_end_us, std::span<const Detection> boxes, std::size_t) {
    for (const Detection& d : boxes)
      found.push_back({t_end_us, {d.x_min_px, d.y_min_px, d.x_max_px, d.y_max_px}, d.score});
  };
  detector.push(events, keep);
  detector.flush(keep);
  return eval::evaluate_detections(found, truths);
}

TEST(CnnDetector, TheShippedModelFindsTheDronesOfTheArenasItNeverTrainedOn) {
  // The model was trained on randomised scenes (scripts/detector_scenario.py), never on the
  // shipped arenas: their drones, floor and paths are new to it. Measured (1 s, seed 21):
  // arena-3 precision 0.980, recall 0.960; arena-6 0.983, 0.973 (0.960 without the boxes kept
  // for hidden drones).
  for (const auto& [scenario, minimum_precision, minimum_recall] :
       {std::tuple{"arena-3-markerless", 0.97, 0.95},
        std::tuple{"arena-6-markerless", 0.95, 0.95}}) {
    const Recording recording = simulate(scenario, 1.0, 21);
    const eval::DetectionEvalResult r =
        shipped_model_on(recording.sensor, recording.events, recording.truths);
    EXPECT_GE(r.precision, minimum_precision)
        << scenario << ": " << r.true_positives << " of " << r.detections;
    EXPECT_GE(r.recall, minimum_recall)
        << scenario << ": " << r.true_positives << " of " << r.truths;
    EXPECT_GT(r.truths, 100u);
    RecordProperty(std::string(scenario) + "_precision", ::testing::PrintToString(r.precision));
    RecordProperty(std::string(scenario) + "_recall", ::testing::PrintToString(r.recall));
  }
}

/// The shipped model on the second generator's streams of `options`, seeds 1-3, after 0.1 s:
/// {precision, recall}, also recorded as the test's properties.
std::pair<double, double> second_generator_score(const test::RotorStreamOptions& options,
                                                 const CnnDetectorConfig& settings = {}) {
  std::size_t true_positives = 0, detections = 0, truths = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const test::RotorStream stream = test::rotor_stream(seed, options);
    std::vector<TruthBox> boxes;
    for (const auto& [t_us, list] : stream.boxes)
      if (t_us >= 100000)
        for (const ImageBox& b : list) boxes.push_back({t_us, "drone", b, 1.0});
    const eval::DetectionEvalResult r =
        shipped_model_on(stream.sensor, stream.events, boxes, settings);
    true_positives += r.true_positives;
    detections += r.detections;
    truths += r.truths;
  }
  const double precision = static_cast<double>(true_positives) / static_cast<double>(detections);
  const double recall = static_cast<double>(true_positives) / static_cast<double>(truths);
  ::testing::Test::RecordProperty("precision", ::testing::PrintToString(precision));
  ::testing::Test::RecordProperty("recall", ::testing::PrintToString(recall));
  return {precision, recall};
}

TEST(CnnDetector, TheShippedModelHoldsOnASecondGeneratorsDrones) {
  // rotor_stream.hpp draws drones straight into events, unlike the simulator it was trained on.
  const auto [precision, recall] = second_generator_score({});
  // Measured: precision 0.992, recall 0.992 (the model before it was fine-tuned on hexacopters,
  // blobs floors and blinking hot pixels: 0.944 and 0.944; one trained without the bands and
  // rings of events that are not drones: 0.41 and 0.53, its boxes on the sweeping shadow).
  EXPECT_GE(precision, 0.97);
  EXPECT_GE(recall, 0.97);
}

TEST(CnnDetector, TheShippedModelOnTheSecondGeneratorsHarderStreams) {
  // Hexacopters, a crossing pair, a textured floor under a shaking camera, hot pixels, more
  // noise (rotor_stream.hpp).
  const auto [precision, recall] = second_generator_score(test::harder_rotor_stream(5, 1.0));
  // Measured: precision 0.940, recall 0.930 (without the small boxes fitted to their rotors
  // and the rotors' own boxes: 0.820 and 0.776; before the model was fine-tuned on hexacopters,
  // blobs floors under a shaking camera and blinking hot pixels: 0.704 and 0.626; without the
  // rule that a box holds rotor cells spanning half of it, precision 0.417). The rotor detector
  // gives 0.983 and 0.983 on the same streams.
  EXPECT_GE(precision, 0.91);
  EXPECT_GE(recall, 0.90);
}

TEST(CnnDetector, SmallDronesOverAShakenFloorAreBoxedByTheirRotors) {
  // The second generator's drones over a textured floor seen from a shaking camera, nothing
  // else of the harder streams: the network's boxes of its smallest drones (about 20 px) are
  // half again too large, or missing; their rotors show them.
  test::RotorStreamOptions options = test::harder_rotor_stream(5, 1.0);
  options.hexacopter_share = 0.0;
  options.crossing = false;
  options.hot_pixels = 0;
  options.noise_hz = 2.0;
  const auto [precision, recall] = second_generator_score(options);
  RecordProperty("with_rotors_precision", ::testing::PrintToString(precision));
  RecordProperty("with_rotors_recall", ::testing::PrintToString(recall));
  CnnDetectorConfig network_only;
  network_only.rotor_fit_max_px = 0.0;
  network_only.rotor_box_min_score = 1.0;
  const auto [network_precision, network_recall] = second_generator_score(options, network_only);
  // Measured: precision 0.990, recall 0.987; the network's boxes alone 0.924 and 0.797.
  EXPECT_GE(precision, 0.97);
  EXPECT_GE(recall, 0.96);
  EXPECT_LT(network_recall, 0.85);
  EXPECT_GE(precision, network_precision);
}

}  // namespace
}  // namespace evmocap::detect
