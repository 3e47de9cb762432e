// How long an evaluation takes: a 60 s flight at 1 kHz against a 120 Hz reference, aligned by
// each method, and the time-offset search of --sync auto.

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <evmocap/eval/trajectory_eval.hpp>

namespace {

using evmocap::RigidTransform;
using evmocap::StampedPose;
using evmocap::Trajectory;

RigidTransform motion(double t) {
  const Eigen::Vector3d p(0.8 * std::sin(0.9 * t) + 0.2 * std::sin(3.1 * t),
                          0.6 * std::cos(1.3 * t), 1.0 + 0.3 * std::sin(2.3 * t + 0.4));
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5 * t, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.3 * std::sin(1.7 * t), Eigen::Vector3d::UnitX()));
  return RigidTransform(q, p);
}

Trajectory sampled(double duration_s, double rate_hz, double shift_s) {
  std::vector<StampedPose> samples;
  for (double t = 0.0; t <= duration_s; t += 1.0 / rate_hz)
    samples.push_back({t, motion(t - shift_s)});
  return Trajectory(std::move(samples));
}

void BM_Eval_Evaluate(benchmark::State& state) {
  static const Trajectory estimate = sampled(60.0, 1000.0, 0.0);
  static const Trajectory reference = sampled(61.0, 120.0, 0.0);
  evmocap::eval::EvalConfig config;
  config.alignment = static_cast<evmocap::eval::Alignment>(state.range(0));
  config.rpy_offsets = true;
  for (auto _ : state) {
    const auto result = evmocap::eval::evaluate({{estimate, reference, 0.0}}, config);
    benchmark::DoNotOptimize(result.translation_m.mean);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(estimate.size()));
  state.SetLabel(evmocap::eval::alignment_name(config.alignment));
}

void BM_Eval_SyncAuto(benchmark::State& state) {
  static const Trajectory estimate = sampled(60.0, 1000.0, 0.25);
  static const Trajectory reference = sampled(61.0, 120.0, 0.0);
  for (auto _ : state)
    benchmark::DoNotOptimize(evmocap::eval::estimate_time_offset(estimate, reference, 5.0));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(estimate.size()));
}

}  // namespace

BENCHMARK(BM_Eval_Evaluate)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Eval_SyncAuto)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
