// The LED pipeline, events to poses, on one core, fed as a sensor delivers events (at most 4096
// or 1 ms at a time): the simulated thesis-flip stream (DVS128, background noise on) and arena-4
// (VGA, four drones with 16 LED frequencies, propellers and noise).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <evmocap/core/event_slicing.hpp>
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

Stream simulate(const std::string& scenario_name, double duration_s) {
  Stream s;
  evmocap::sim::Scenario scenario = evmocap::sim::load_scenario(std::string(EVMOCAP_SCENARIO_DIR) +
                                                                "/" + scenario_name + ".yaml");
  scenario.duration_s = duration_s;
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
}

constexpr std::size_t kDeliveryEvents = 4096;
constexpr std::int64_t kDeliverySpanUs = 1000;

// Calls `take` with each delivery of `events`, in order.
template <class Take>
void deliver(const evmocap::EventBuffer& events, Take&& take) {
  for (evmocap::EventSpan rest(events); !rest.empty();) {
    const evmocap::EventSpan delivery =
        evmocap::next_delivery(rest, kDeliveryEvents, kDeliverySpanUs);
    rest = rest.subspan(delivery.size());
    take(delivery);
  }
}

std::vector<double> frequencies_of(const evmocap::MarkerModel& model) {
  std::vector<double> frequencies;
  for (const evmocap::MarkerBody& body : model.bodies)
    for (const evmocap::MarkerLed& led : body.leds) frequencies.push_back(led.frequency_hz);
  return frequencies;
}

// Events to poses for every body, delivery by delivery; latency from a delivery's hand-over to
// each pose it yields.
void events_to_poses(benchmark::State& state, const Stream& stream) {
  std::vector<double> latencies_us;
  std::size_t poses = 0;
  for (auto _ : state) {
    evmocap::markers::MarkerTracker tracker(stream.geometry, stream.model, {});
    evmocap::pose::BodyTracker bodies(*stream.camera, stream.model);
    latencies_us.clear();
    poses = 0;
    deliver(stream.events, [&](evmocap::EventSpan delivery) {
      const auto start = std::chrono::steady_clock::now();
      tracker.add(delivery, [&](std::span<const evmocap::MarkerObservation> observations) {
        for (std::size_t b = 0; b < stream.model.bodies.size(); ++b) {
          if (!bodies.update(b, observations)) continue;
          ++poses;
          latencies_us.push_back(
              std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
                  .count());
        }
      });
    });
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

const Stream& thesis_flip() {
  static const Stream stream = simulate("thesis-flip", 3.0);  // hover and two flips
  return stream;
}
const Stream& arena4() {
  static const Stream stream = simulate("arena-4", 1.0);  // four drones, 16 LEDs, VGA
  return stream;
}
const Stream& arena6_coded() {
  static const Stream stream = simulate("arena-6-coded", 1.0);  // 24 LEDs by blink code, VGA
  return stream;
}

void BM_Markers_EventsToPoses_ThesisFlip(benchmark::State& state) {
  events_to_poses(state, thesis_flip());
}
void BM_Markers_EventsToPoses_Arena4Vga(benchmark::State& state) {
  events_to_poses(state, arena4());
}
void BM_Markers_EventsToPoses_Arena6Coded(benchmark::State& state) {
  events_to_poses(state, arena6_coded());
}

// The stages alone, to see where the time goes: the frequency maps (events to candidates), then
// the marker tracker (events to observations, maps included).
// The first step alone: the per-pixel transition detector, as the maps drive it.
void events_to_transitions(benchmark::State& state, const Stream& stream) {
  std::array<evmocap::markers::Transition, 512> found{};
  std::size_t transitions = 0;
  for (auto _ : state) {
    evmocap::markers::TransitionDetector detector(stream.geometry);
    transitions = 0;
    for (evmocap::EventSpan rest(stream.events); !rest.empty();) {
      const auto [consumed, count] = detector.detect(rest, found);
      transitions += count;
      benchmark::DoNotOptimize(found.data());
      rest = rest.subspan(consumed);
    }
    benchmark::DoNotOptimize(transitions);
  }
  state.counters["events_per_s"] = benchmark::Counter(
      static_cast<double>(stream.events.size()) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  state.counters["transitions"] = static_cast<double>(transitions);
}

void events_to_candidates(benchmark::State& state, const Stream& stream) {
  std::size_t candidates = 0;
  for (auto _ : state) {
    evmocap::markers::FrequencyMaps maps(stream.geometry, frequencies_of(stream.model));
    candidates = 0;
    deliver(stream.events, [&](evmocap::EventSpan delivery) {
      maps.add(delivery, [&](std::int64_t, std::span<const evmocap::markers::Candidate> found) {
        candidates += found.size();
      });
    });
    benchmark::DoNotOptimize(candidates);
  }
  state.counters["events_per_s"] = benchmark::Counter(
      static_cast<double>(stream.events.size()) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  state.counters["candidates"] = static_cast<double>(candidates);
}

void events_to_observations(benchmark::State& state, const Stream& stream) {
  std::size_t observations = 0;
  for (auto _ : state) {
    evmocap::markers::MarkerTracker tracker(stream.geometry, stream.model, {});
    observations = 0;
    deliver(stream.events, [&](evmocap::EventSpan delivery) {
      tracker.add(delivery, [&](std::span<const evmocap::MarkerObservation> found) {
        observations += found.size();
      });
    });
    benchmark::DoNotOptimize(observations);
  }
  state.counters["events_per_s"] = benchmark::Counter(
      static_cast<double>(stream.events.size()) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  state.counters["observations"] = static_cast<double>(observations);
}

void BM_Transitions_EventsToTransitions_ThesisFlip(benchmark::State& state) {
  events_to_transitions(state, thesis_flip());
}
void BM_Transitions_EventsToTransitions_Arena4Vga(benchmark::State& state) {
  events_to_transitions(state, arena4());
}
void BM_Maps_EventsToCandidates_ThesisFlip(benchmark::State& state) {
  events_to_candidates(state, thesis_flip());
}
void BM_Maps_EventsToCandidates_Arena4Vga(benchmark::State& state) {
  events_to_candidates(state, arena4());
}
void BM_Tracker_EventsToObservations_ThesisFlip(benchmark::State& state) {
  events_to_observations(state, thesis_flip());
}
void BM_Tracker_EventsToObservations_Arena4Vga(benchmark::State& state) {
  events_to_observations(state, arena4());
}

}  // namespace

BENCHMARK(BM_Markers_EventsToPoses_ThesisFlip)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Markers_EventsToPoses_Arena4Vga)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Markers_EventsToPoses_Arena6Coded)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Transitions_EventsToTransitions_ThesisFlip)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Transitions_EventsToTransitions_Arena4Vga)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Maps_EventsToCandidates_ThesisFlip)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Maps_EventsToCandidates_Arena4Vga)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Tracker_EventsToObservations_ThesisFlip)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Tracker_EventsToObservations_Arena4Vga)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
