#pragma once

// Internal: a short queue of compressed packets, decompressed by a helper thread and by the
// reader itself. Packets come out in the order they went in. The helper (one per process,
// shared by all queues) takes the oldest packet not started; the reader, when the packet it
// needs next is not done, decompresses that one if nobody has started it, else the next one not
// started, and waits only when there is none. So two cores decompress at once, and without a
// helper (one core) the queue is a plain loop.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "detail/compression.hpp"

namespace evmocap::io::detail {

class DecompressAhead {
 public:
  /// @param depth packets queued at most (>= 1); each slot keeps its compressed copy and its
  /// output, so memory is bounded by depth + 1 times the largest packet.
  /// @param helper_thread whether the process' helper thread should decompress ahead at all
  /// (it does only on machines with more than one core).
  DecompressAhead(Decompressor::Codec codec, std::size_t depth, std::size_t max_size,
                  bool helper_thread);
  ~DecompressAhead();
  DecompressAhead(const DecompressAhead&) = delete;
  DecompressAhead& operator=(const DecompressAhead&) = delete;

  /// Whether another packet can be queued.
  [[nodiscard]] bool has_room() const;
  /// Whether no packet is queued.
  [[nodiscard]] bool empty() const;
  /// Queues a copy of `stored`, with the tag and file offset pop() hands back.
  void push(std::span<const std::uint8_t> stored, std::int32_t tag, std::uint64_t offset);

  struct Packet {
    std::span<const std::uint8_t> content;  ///< valid until the next pop()
    std::int32_t tag{0};
    std::uint64_t offset{0};
    std::string failure{};  ///< why decompression failed (content empty), or empty
  };
  /// The oldest queued packet (the queue must not be empty), decompressed; its slot is
  /// reused after the next pop().
  Packet pop();

 private:
  enum class State { kFree, kQueued, kWorking, kDone };
  struct Slot {
    explicit Slot(Decompressor::Codec codec) : decompressor(codec) {}
    Decompressor decompressor;
    std::vector<std::uint8_t> stored;
    std::span<const std::uint8_t> content;
    std::string failure;  // non-empty when decompression failed
    std::int32_t tag{0};
    std::uint64_t offset{0};
    State state{State::kFree};
  };

  class Helper;

  void decompress(Slot& slot) const;
  Slot* next_queued();      // the oldest slot queued and not started; under mutex_
  Slot* claim();            // for the helper: next_queued(), marked as started
  void finish(Slot& slot);  // for the helper: decompresses a claimed slot

  std::size_t max_size_;
  bool use_helper_;
  std::vector<std::unique_ptr<Slot>> slots_;
  std::size_t head_{0};             // oldest queued slot
  std::size_t count_{0};            // queued slots from head_
  std::size_t in_use_{SIZE_MAX};    // the slot pop() last handed out
  std::size_t largest_content_{0};  // bytes of the largest packet popped; on the reader's thread
  mutable std::mutex mutex_;
  std::condition_variable done_;  // to the reader: a slot is done
};

}  // namespace evmocap::io::detail
