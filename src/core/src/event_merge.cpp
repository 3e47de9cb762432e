#include <algorithm>
#include <evmocap/core/error.hpp>
#include <evmocap/core/event_merge.hpp>
#include <queue>
#include <string>
#include <utility>

namespace evmocap {

void merge_time_ordered(std::span<const EventSpan> sources, EventBuffer& out) {
  std::size_t total = 0;
  for (const EventSpan& s : sources) total += s.size();
  out.reserve(out.size() + total);
  if (sources.size() == 1) {
    out.insert(out.end(), sources[0].begin(), sources[0].end());
    return;
  }
  // Heap of (time, source index); ties resolve to the lower source index.
  using Head = std::pair<std::int64_t, std::size_t>;
  std::priority_queue<Head, std::vector<Head>, std::greater<>> heads;
  std::vector<std::size_t> next(sources.size(), 0);
  for (std::size_t i = 0; i < sources.size(); ++i) {
    if (!sources[i].empty()) heads.emplace(sources[i][0].t_us, i);
  }
  while (!heads.empty()) {
    const std::size_t i = heads.top().second;
    heads.pop();
    const EventSpan s = sources[i];
    // Copy the run of this source that stays at or before the next competing head.
    const std::int64_t limit = heads.empty() ? s.back().t_us : heads.top().first;
    std::size_t j = next[i];
    const std::size_t begin = j;
    const bool wins_ties = heads.empty() || i < heads.top().second;
    while (j < s.size() && (s[j].t_us < limit || (s[j].t_us == limit && wins_ties))) ++j;
    if (j == begin) ++j;  // the head itself always goes
    out.insert(out.end(), s.begin() + static_cast<std::ptrdiff_t>(begin),
               s.begin() + static_cast<std::ptrdiff_t>(j));
    next[i] = j;
    if (j < s.size()) heads.emplace(s[j].t_us, i);
  }
}

StreamMerger::StreamMerger(std::size_t source_count) : sources_(source_count) {
  if (source_count == 0) throw ConfigError("source_count", "must be at least 1");
}

void StreamMerger::push(std::size_t source, EventSpan batch) {
  if (source >= sources_.size()) {
    throw ConfigError("source", "index " + std::to_string(source) + " out of range");
  }
  Source& s = sources_[source];
  if (s.closed) throw ConfigError("source", "source " + std::to_string(source) + " is closed");
  if (batch.empty()) return;
  if (batch.front().t_us < s.last_t_us ||
      !std::is_sorted(batch.begin(), batch.end(),
                      [](const Event& a, const Event& b) { return a.t_us < b.t_us; })) {
    throw ConfigError("batch",
                      "events of source " + std::to_string(source) + " are not in time order");
  }
  // Drop what was already released, then append.
  s.pending.erase(s.pending.begin(), s.pending.begin() + static_cast<std::ptrdiff_t>(s.read_index));
  s.read_index = 0;
  s.pending.insert(s.pending.end(), batch.begin(), batch.end());
  s.last_t_us = batch.back().t_us;
}

void StreamMerger::close(std::size_t source) {
  if (source >= sources_.size()) {
    throw ConfigError("source", "index " + std::to_string(source) + " out of range");
  }
  sources_[source].closed = true;
}

std::size_t StreamMerger::pop_ready(EventBuffer& out) {
  // Everything strictly before the smallest "last seen" time of the open sources is final;
  // an open source with nothing pending yet holds everything back.
  std::int64_t horizon = std::numeric_limits<std::int64_t>::max();
  for (const Source& s : sources_) {
    if (!s.closed) horizon = std::min(horizon, s.last_t_us);
  }
  std::vector<EventSpan> ready;
  ready.reserve(sources_.size());
  for (Source& s : sources_) {
    const auto first = s.pending.begin() + static_cast<std::ptrdiff_t>(s.read_index);
    auto last = s.pending.end();
    if (horizon != std::numeric_limits<std::int64_t>::max()) {
      last = std::lower_bound(first, s.pending.end(), horizon,
                              [](const Event& e, std::int64_t t) { return e.t_us < t; });
    }
    ready.emplace_back(s.pending.data() + s.read_index, static_cast<std::size_t>(last - first));
    s.read_index += static_cast<std::size_t>(last - first);
  }
  const std::size_t before = out.size();
  merge_time_ordered(ready, out);
  return out.size() - before;
}

bool StreamMerger::finished() const {
  return std::all_of(sources_.begin(), sources_.end(),
                     [](const Source& s) { return s.closed && s.read_index == s.pending.size(); });
}

}  // namespace evmocap
