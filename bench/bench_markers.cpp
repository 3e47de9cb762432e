// The LED pipeline, events to poses, on one core: the simulated thesis-flip stream (DVS128,
// background noise on) fed in 4096-event chunks, as a sensor delivers them.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <evmocap/markers/marker_tracker.hpp>
#include <evmocap/pose/body_tracker.hpp>
#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <optional>
#include <string>
#include <vector>

namespace {

struct Stream {
  std::vector<evmocap::Event> events;
  evmocap::SensorGeometry geometry;
  evmocap::MarkerModel model;
  std::optional<evmocap::CameraModel> camera;
};

const Stream& thesis_flip() {
  static const Stream stream = [] {
    Stream s;
    evmocap::sim::Scenario scenario =
        evmocap::sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) + "/thesis-flip.yaml");
    scenario.duration_s = 3.0;  // hover and two flips
    evmocap::sim::Simulator simulator(scenario);
    simulator.run(
        [&](evmocap::EventSpan batch) {
          s.events.insert(s.events.end(), batch.begin(), batch.end());
        },
        nullptr);
    s.geometry = simulator.geometry();
    s.model = simulator.marker_model();
    s.camera = simulator.camera();
    return s;
  }();
  return stream;
}

void BM_Markers_EventsToPoses_ThesisFlip(benchmark::State& state) {
  const Stream& stream = thesis_flip();
  constexpr std::size_t kChunk = 4096;
  std::vector<double> latencies_us;
  std::size_t poses = 0;
  for (auto _ : state) {
    evmocap::markers::MarkerTracker tracker(stream.geometry, stream.model, {});
    evmocap::pose::BodyTracker bodies(*stream.camera, stream.model);
    latencies_us.clear();
    poses = 0;
    for (std::size_t begin = 0; begin < stream.events.size(); begin += kChunk) {
      const evmocap::EventSpan chunk(stream.events.data() + begin,
                                     std::min(kChunk, stream.events.size() - begin));
      const auto start = std::chrono::steady_clock::now();
      tracker.add(chunk, [&](std::span<const evmocap::MarkerObservation> observations) {
        if (bodies.update(0, observations)) {
          ++poses;
          latencies_us.push_back(
              std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
                  .count());
        }
      });
    }
    benchmark::DoNotOptimize(poses);
  }
  std::sort(latencies_us.begin(), latencies_us.end());
  state.counters["events_per_s"] = benchmark::Counter(
      static_cast<double>(stream.events.size()) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  state.counters["poses"] = static_cast<double>(poses);
  if (!latencies_us.empty()) {
    state.counters["latency_p50_us"] = latencies_us[latencies_us.size() / 2];
    state.counters["latency_p99_us"] = latencies_us[latencies_us.size() * 99 / 100];
  }
}

}  // namespace

BENCHMARK(BM_Markers_EventsToPoses_ThesisFlip)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
