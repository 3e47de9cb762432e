#include <algorithm>
#include <evmocap/io/event_reader.hpp>
#include <limits>
#include <vector>

#include "detail/readers.hpp"

namespace evmocap::io::detail {
namespace {

bool earlier(const Event& a, const Event& b) {
  return a.t_us < b.t_us;
}

/// Holds back what another reader decodes until nothing read later can still come before it
/// (ReaderOptions::reorder_us), and hands it out in time order. Events of one time keep their
/// order in the file; triggers are passed on as read.
class ReorderingReader final : public EventReader {
 public:
  ReorderingReader(std::unique_ptr<EventReader> inner, std::int64_t horizon_us,
                   std::size_t batch_events)
      : inner_(std::move(inner)), horizon_us_(horizon_us), capacity_(batch_events) {
    out_.reserve(capacity_);
    sync();
  }

  std::optional<EventBatchView> next() override {
    triggers_.clear();
    while (true) {
      if (!exhausted_) take(inner_->next());
      std::size_t ready = held_.size() - head_;
      if (!exhausted_) {
        constexpr std::int64_t kEarliest = std::numeric_limits<std::int64_t>::min();
        const std::int64_t settled_us =
            newest_us_ < kEarliest + horizon_us_ ? kEarliest : newest_us_ - horizon_us_;
        ready = static_cast<std::size_t>(
            std::upper_bound(held_.begin() + static_cast<std::ptrdiff_t>(head_), held_.end(),
                             settled_us,
                             [](std::int64_t t, const Event& e) { return t < e.t_us; }) -
            (held_.begin() + static_cast<std::ptrdiff_t>(head_)));
      }
      ready = std::min(ready, capacity_);
      if (ready == 0 && triggers_.empty()) {
        if (exhausted_) return std::nullopt;
        continue;
      }
      const auto first = held_.begin() + static_cast<std::ptrdiff_t>(head_);
      out_.assign(first, first + static_cast<std::ptrdiff_t>(ready));
      head_ += ready;
      return EventBatchView{EventSpan(out_.data(), out_.size()), triggers_};
    }
  }

  [[nodiscard]] std::uint64_t bytes_consumed() const override { return inner_->bytes_consumed(); }
  [[nodiscard]] std::uint64_t bytes_total() const override { return inner_->bytes_total(); }

 private:
  void take(const std::optional<EventBatchView>& read) {
    sync();
    if (!read) {
      exhausted_ = true;
      return;
    }
    triggers_.insert(triggers_.end(), read->triggers.begin(), read->triggers.end());
    if (read->events.empty()) return;
    // What was handed out leaves the front only once it is most of the buffer.
    if (head_ > held_.size() / 2) {
      held_.erase(held_.begin(), held_.begin() + static_cast<std::ptrdiff_t>(head_));
      head_ = 0;
    }
    const auto old_end = static_cast<std::ptrdiff_t>(held_.size());
    held_.insert(held_.end(), read->events.begin(), read->events.end());
    // The new events sorted, then merged with the held ones after them: both keep file order.
    std::stable_sort(held_.begin() + old_end, held_.end(), earlier);
    std::inplace_merge(held_.begin() + static_cast<std::ptrdiff_t>(head_), held_.begin() + old_end,
                       held_.end(), earlier);
    newest_us_ = std::max(newest_us_, held_.back().t_us);
  }

  void sync() {
    info_ = inner_->info();
    counters_ = inner_->counters();
  }

  std::unique_ptr<EventReader> inner_;
  std::int64_t horizon_us_;
  std::size_t capacity_;
  std::vector<Event> held_;  // read and sorted; [head_, end) not yet handed out
  std::size_t head_{0};
  std::int64_t newest_us_{std::numeric_limits<std::int64_t>::min()};
  bool exhausted_{false};
  std::vector<Event> out_;
  std::vector<Trigger> triggers_;
};

}  // namespace

std::unique_ptr<EventReader> reorder_events(std::unique_ptr<EventReader> inner,
                                            const ReaderOptions& options) {
  if (options.reorder_us == 0) return inner;
  return std::make_unique<ReorderingReader>(std::move(inner), options.reorder_us,
                                            options.batch_events);
}

}  // namespace evmocap::io::detail
