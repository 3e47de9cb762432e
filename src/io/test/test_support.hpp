#pragma once

// Helpers for the io tests: real-file paths, temporary folders, generated event streams and
// minimal encoders for containers that have no real sample here.

#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <evmocap/core/event.hpp>
#include <evmocap/io/bytes.hpp>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <random>
#include <string>
#include <vector>

namespace evmocap {

// Readable gtest output for the core value types.
inline void PrintTo(const Event& e, std::ostream* os) {
  *os << "{t " << e.t_us << " us, (" << e.x << ", " << e.y << "), " << (e.polarity ? "ON" : "OFF")
      << "}";
}
inline void PrintTo(const Trigger& t, std::ostream* os) {
  *os << "{t " << t.t_us << " us, channel " << int{t.channel} << ", value " << int{t.value} << "}";
}
inline void PrintTo(const SensorGeometry& g, std::ostream* os) {
  *os << g.width << "x" << g.height;
}

}  // namespace evmocap

namespace evmocap::io::test {

inline std::filesystem::path real_file(const std::string& name) {
  return std::filesystem::path(EVMOCAP_REAL_DATA_DIR) / name;
}

/// A fresh folder under the system temp dir, removed with its content at scope exit.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = std::filesystem::temp_directory_path() /
            ("evmocap-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] std::filesystem::path operator/(const std::string& name) const {
    return path_ / name;
  }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline void write_file(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}
inline void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}
inline std::vector<std::uint8_t> read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// How a generated stream looks.
struct StreamShape {
  SensorGeometry geometry{640, 480};
  std::int64_t t0_us{0};
  std::size_t count{20000};
  int max_step_us{40};            ///< time step between events, uniform in [0, max]
  double burst_probability{0.2};  ///< chance that a same-time run along a row follows
  double gap_probability{0.0};    ///< chance of a long gap
  std::int64_t gap_us{0};         ///< length of such a gap
};

/// A time-ordered random stream with same-time row bursts (which EVT 3 turns into vectors).
inline EventBuffer random_stream(std::uint64_t seed, const StreamShape& shape) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> step(0, shape.max_step_us);
  std::uniform_int_distribution<int> xs(0, shape.geometry.width - 1),
      ys(0, shape.geometry.height - 1);
  std::uniform_int_distribution<int> pol(0, 1), burst_length(2, 40), stride(1, 3);
  std::uniform_real_distribution<double> u(0, 1);
  EventBuffer events;
  events.reserve(shape.count);
  std::int64_t t = shape.t0_us;
  while (events.size() < shape.count) {
    t += step(rng);
    if (u(rng) < shape.gap_probability) t += shape.gap_us;
    const auto y = static_cast<std::uint16_t>(ys(rng));
    const auto p = static_cast<std::uint8_t>(pol(rng));
    if (u(rng) < shape.burst_probability) {
      int x = xs(rng);
      const int n = burst_length(rng);
      for (int i = 0; i < n && x < shape.geometry.width && events.size() < shape.count; ++i) {
        events.push_back(Event{t, static_cast<std::uint16_t>(x), y, p});
        x += stride(rng);
      }
    } else {
      events.push_back(Event{t, static_cast<std::uint16_t>(xs(rng)), y, p});
    }
  }
  return events;
}

/// Appends little-endian values.
class Bytes {
 public:
  Bytes& u8(std::uint8_t v) {
    data.push_back(v);
    return *this;
  }
  Bytes& u16(std::uint16_t v) { return raw(&v, 2); }
  Bytes& u32(std::uint32_t v) { return raw(&v, 4); }
  Bytes& u64(std::uint64_t v) { return raw(&v, 8); }
  Bytes& i32(std::int32_t v) { return raw(&v, 4); }
  Bytes& text(const std::string& s) {
    data.insert(data.end(), s.begin(), s.end());
    return *this;
  }
  Bytes& bytes(const std::vector<std::uint8_t>& b) {
    data.insert(data.end(), b.begin(), b.end());
    return *this;
  }
  Bytes& raw(const void* p, std::size_t n) {
    const std::size_t at = data.size();
    data.resize(at + n);
    if (n > 0) std::memcpy(data.data() + at, p, n);
    return *this;
  }
  /// CDR: pads to a multiple of n counted from `origin`.
  Bytes& align(std::size_t n, std::size_t origin = 4) {
    while ((data.size() - origin) % n != 0) data.push_back(0);
    return *this;
  }
  std::vector<std::uint8_t> data;
};

}  // namespace evmocap::io::test
