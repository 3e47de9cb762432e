// The trackers' cost per window: N drones on crossing circles, noisy boxes, a few missed.

#include <benchmark/benchmark.h>

#include <evmocap/mot/idtrack.hpp>
#include <evmocap/mot/kalman_tracker.hpp>
#include <string>

#include "box_world.hpp"

namespace {

using namespace evmocap;

std::vector<mot::boxworld::BoxWindow> crossing_world(int drones) {
  mot::boxworld::BoxWorldConfig world;
  world.duration_s = 10.0;
  world.clutter_per_window = 0.05;
  for (int i = 0; i < drones; ++i) {
    mot::boxworld::BoxDrone d;
    d.name = "d" + std::to_string(i);
    const double phase = i / static_cast<double>(drones);
    d.centre =
        mot::boxworld::circle({320.0 + 60.0 * (i % 3), 240.0 + 40.0 * (i % 2)}, 80.0 + 10.0 * i,
                              (i % 2 ? 1.0 : -1.0) * (4.0 + 0.3 * i), phase);
    d.size_px = 24.0;
    d.height = i;
    world.drones.push_back(d);
  }
  return mot::boxworld::generate_box_world(world);
}

template <class Tracker>
void BM_Tracker(benchmark::State& state) {
  const auto windows = crossing_world(static_cast<int>(state.range(0)));
  std::size_t processed = 0;
  for (auto _ : state) {
    Tracker tracker;
    for (const auto& window : windows) {
      auto tracks = tracker.update(window.t_us, window.detections);
      benchmark::DoNotOptimize(tracks.data());
    }
    processed += windows.size();
  }
  state.counters["windows_per_s"] =
      benchmark::Counter(static_cast<double>(processed), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_Tracker<mot::KalmanTracker>)
    ->Name("BM_KalmanTracker")
    ->Arg(6)
    ->Arg(20)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Tracker<mot::IdTrack>)
    ->Name("BM_IdTrack")
    ->Arg(6)
    ->Arg(20)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
