// Simulator cost: the thesis flip scenario against real time, and the cost per simulated
// second as bodies are added (1, 3, 6, 10 LED-marked quadrotors in the paper's arena).

#include <benchmark/benchmark.h>

#include <evmocap/sim/scenario_yaml.hpp>
#include <evmocap/sim/simulator.hpp>
#include <numbers>
#include <string>

namespace {

using evmocap::sim::Scenario;

std::string scenario_path(const std::string& name) {
  return std::string(EVMOCAP_SCENARIO_DIR) + "/" + name + ".yaml";
}

void simulate(const Scenario& scenario, benchmark::State& state) {
  std::uint64_t events = 0;
  for (auto _ : state) {
    evmocap::sim::Simulator simulator(scenario);
    simulator.run([&](evmocap::EventSpan batch) { events += batch.size(); }, nullptr);
    benchmark::DoNotOptimize(events);
  }
  const double iterations = static_cast<double>(state.iterations());
  // Simulated seconds per wall second: above 1 is faster than real time.
  state.counters["real_time_factor"] =
      benchmark::Counter(scenario.duration_s * iterations, benchmark::Counter::kIsRate);
  state.counters["events_per_s"] =
      benchmark::Counter(static_cast<double>(events), benchmark::Counter::kIsRate);
}

void BM_Sim_ThesisFlip(benchmark::State& state) {
  simulate(evmocap::sim::load_scenario(scenario_path("thesis-flip")), state);
}

/// The arena with `count` copies of its first drone, each on its own circle.
Scenario arena_with(std::size_t count) {
  Scenario scenario = evmocap::sim::load_scenario(scenario_path("arena-6"));
  scenario.duration_s = 1.0;
  const evmocap::sim::BodyConfig model = scenario.bodies.front();
  scenario.bodies.clear();
  for (std::size_t i = 0; i < count; ++i) {
    evmocap::sim::BodyConfig body = model;
    body.name = "drone" + std::to_string(i);
    const double angle = 2.0 * std::numbers::pi * static_cast<double>(i) / 10.0;
    const Eigen::Vector3d centre(0.45 * std::cos(angle), 0.45 * std::sin(angle),
                                 0.8);  // one height: every drone covers as many pixels
    body.motion = evmocap::sim::make_circle(centre, 0.25, 4.0 + 0.3 * static_cast<double>(i), angle,
                                            evmocap::sim::PathOptions{});
    scenario.bodies.push_back(std::move(body));
  }
  return scenario;
}

void BM_Sim_ArenaBodies(benchmark::State& state) {
  const auto count = static_cast<std::size_t>(state.range(0));
  simulate(arena_with(count), state);
  state.counters["bodies"] = static_cast<double>(count);
}

}  // namespace

BENCHMARK(BM_Sim_ThesisFlip)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Sim_ArenaBodies)
    ->Arg(1)
    ->Arg(3)
    ->Arg(6)
    ->Arg(10)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK_MAIN();
