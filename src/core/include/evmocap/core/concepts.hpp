#pragma once

/// @file
/// @brief The shapes of pipeline stages, as C++20 concepts. Each implementation is checked with
/// a static_assert right below its class.

#include <concepts>
#include <cstdint>
#include <evmocap/core/event.hpp>

namespace evmocap {

/// @brief Anything that carries a time in microseconds.
template <typename T>
concept Timestamped = requires(const T& value) {
  { value.t_us } -> std::convertible_to<std::int64_t>;
};

/// @brief A per-event consumer, called inline by decoders and generators.
template <typename T>
concept EventSink = requires(T& sink, const Event& event, const Trigger& trigger) {
  sink.on_event(event);
  sink.on_trigger(trigger);
};

/// @brief A stage that consumes time-ordered batches of events.
template <typename T>
concept EventProcessor = requires(T& stage, EventSpan batch) {
  stage.process(batch);
};

static_assert(Timestamped<Event>);
static_assert(Timestamped<Trigger>);

}  // namespace evmocap
