#include "detail/decompress_ahead.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <new>
#include <thread>

namespace evmocap::io::detail {
namespace {

inline void pause() {
#if defined(__x86_64__)
  __builtin_ia32_pause();
#endif
}

}  // namespace

/// The one helper thread of the process, shared by all queues, started on first use and left
/// running: starting a thread took about 0.6 ms on this project's machine class, as long as
/// decompressing a whole small file.
class DecompressAhead::Helper {
 public:
  static constexpr std::chrono::microseconds kPollBeforeSleep{250};

  static Helper& instance() {
    static Helper* const helper = new Helper;  // never destroyed: the thread outlives main()
    return *helper;
  }

  void add(DecompressAhead* queue) {
    const std::lock_guard lock(mutex_);
    queues_.push_back(queue);
  }
  /// Unregisters `queue` and waits until the helper is done with any packet of it.
  void remove(DecompressAhead* queue) {
    std::unique_lock lock(mutex_);
    std::erase(queues_, queue);
    idle_.wait(lock, [&] { return busy_ != queue; });
  }
  void wake() {
    { const std::lock_guard lock(mutex_); }  // orders the wake after the helper's last check
    wake_.notify_one();
  }

 private:
  Helper() : thread_([this] { run(); }) {}

  void run() {
    std::unique_lock lock(mutex_);
    while (true) {
      Slot* slot = nullptr;
      DecompressAhead* owner = nullptr;
      const auto find_work = [&] {
        for (DecompressAhead* queue : queues_) {
          if ((slot = queue->claim()) != nullptr) {
            owner = queue;
            return true;
          }
        }
        return false;
      };
      // Waking a sleeping core took as long as a small file's decompression on this project's
      // (virtual) machine class: poll for a while before sleeping.
      const auto poll_until = std::chrono::steady_clock::now() + kPollBeforeSleep;
      while (!find_work() && std::chrono::steady_clock::now() < poll_until) {
        lock.unlock();
        for (int i = 0; i < 64; ++i) pause();
        lock.lock();
      }
      if (owner == nullptr) wake_.wait(lock, find_work);
      busy_ = owner;
      lock.unlock();
      owner->finish(*slot);
      lock.lock();
      busy_ = nullptr;
      idle_.notify_all();
    }
  }

  std::mutex mutex_;  // taken before any queue's mutex, never after
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::vector<DecompressAhead*> queues_;
  DecompressAhead* busy_{nullptr};
  std::thread thread_;
};

DecompressAhead::DecompressAhead(Decompressor::Codec codec, std::size_t depth, std::size_t max_size,
                                 bool helper_thread)
    : max_size_(max_size), use_helper_(helper_thread && std::thread::hardware_concurrency() > 1) {
  // One slot more than the depth: the slot pop() handed out stays untouched until the next pop.
  for (std::size_t i = 0; i < std::max<std::size_t>(depth, 1) + 1; ++i) {
    slots_.push_back(std::make_unique<Slot>(codec));
  }
  if (use_helper_) Helper::instance().add(this);
}

DecompressAhead::~DecompressAhead() {
  if (use_helper_) Helper::instance().remove(this);
}

bool DecompressAhead::has_room() const {
  const std::lock_guard lock(mutex_);
  return count_ + 1 < slots_.size();
}

bool DecompressAhead::empty() const {
  const std::lock_guard lock(mutex_);
  return count_ == 0;
}

void DecompressAhead::push(std::span<const std::uint8_t> stored, std::int32_t tag,
                           std::uint64_t offset) {
  std::size_t index = 0;
  {
    const std::lock_guard lock(mutex_);
    index = (head_ + count_) % slots_.size();
  }
  // A free slot: neither the helper nor pop() touches it until it is queued below.
  Slot& slot = *slots_[index];
  slot.stored.assign(stored.begin(), stored.end());
  // Output buffers grow here, on the reader's thread, to the largest packet so far, rather
  // than in the helper's malloc arena.
  slot.decompressor.prepare(std::max(largest_content_, stored.size() * 4), max_size_);
  slot.tag = tag;
  slot.offset = offset;
  {
    const std::lock_guard lock(mutex_);
    slot.state = State::kQueued;
    ++count_;
  }
  if (use_helper_) Helper::instance().wake();
}

DecompressAhead::Packet DecompressAhead::pop() {
  std::unique_lock lock(mutex_);
  if (in_use_ != SIZE_MAX) {
    slots_[in_use_]->state = State::kFree;
    in_use_ = SIZE_MAX;
  }
  Slot& slot = *slots_[head_];
  while (slot.state != State::kDone) {
    // Not started: decompress it here. Started by the helper: decompress a later one here
    // meanwhile, or wait when there is none.
    Slot* work = slot.state == State::kQueued ? &slot : next_queued();
    if (work == nullptr) {
      done_.wait(lock, [&] { return slot.state == State::kDone; });
      break;
    }
    work->state = State::kWorking;
    lock.unlock();
    decompress(*work);
    lock.lock();
    work->state = State::kDone;
  }
  largest_content_ = std::max(largest_content_, slot.content.size());
  in_use_ = head_;
  head_ = (head_ + 1) % slots_.size();
  --count_;
  return Packet{slot.content, slot.tag, slot.offset, slot.failure};
}

DecompressAhead::Slot* DecompressAhead::claim() {
  const std::lock_guard lock(mutex_);
  Slot* slot = next_queued();
  if (slot != nullptr) slot->state = State::kWorking;
  return slot;
}

void DecompressAhead::finish(Slot& slot) {
  decompress(slot);
  {
    const std::lock_guard lock(mutex_);
    slot.state = State::kDone;
  }
  done_.notify_all();
}

void DecompressAhead::decompress(Slot& slot) const {
  slot.failure.clear();
  slot.content = {};
  try {
    slot.content = slot.decompressor.decompress(slot.stored, 0, max_size_);
  } catch (const DecompressionFailure& failure) {
    slot.failure = failure.what.empty() ? std::string("decompression failed") : failure.what;
  } catch (const std::bad_alloc&) {
    slot.failure = "out of memory while decompressing";
  }
}

DecompressAhead::Slot* DecompressAhead::next_queued() {
  for (std::size_t k = 0; k < count_; ++k) {
    Slot& slot = *slots_[(head_ + k) % slots_.size()];
    if (slot.state == State::kQueued) return &slot;
  }
  return nullptr;
}

}  // namespace evmocap::io::detail
