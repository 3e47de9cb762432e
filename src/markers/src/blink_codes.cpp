#include <algorithm>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/markers/blink_codes.hpp>
#include <map>

namespace evmocap::markers {
namespace {

// Packs gaps oldest first into the high nibbles, as the decoder's history holds them.
std::uint64_t pack(const std::vector<int>& cycle, std::size_t start, std::size_t count) {
  std::uint64_t key = 0;
  for (std::size_t i = 0; i < count; ++i)
    key = (key << 4) | static_cast<std::uint64_t>(cycle[(start + i) % cycle.size()]);
  return key;
}

}  // namespace

std::vector<int> blink_code_gaps(const std::vector<bool>& bits) {
  std::vector<std::size_t> set;
  for (std::size_t i = 0; i < bits.size(); ++i)
    if (bits[i]) set.push_back(i);
  std::vector<int> gaps;
  for (std::size_t i = 0; i < set.size(); ++i) {
    const std::size_t next = i + 1 < set.size() ? set[i + 1] : set.front() + bits.size();
    gaps.push_back(static_cast<int>(next - set[i]));
  }
  // The shortest period of the cycle: "1010" is {2, 2}, which reads as {2}.
  for (std::size_t period = 1; period < gaps.size(); ++period) {
    if (gaps.size() % period != 0) continue;
    bool repeats = true;
    for (std::size_t i = period; i < gaps.size() && repeats; ++i)
      repeats = gaps[i] == gaps[i - period];
    if (repeats) {
      gaps.resize(period);
      break;
    }
  }
  return gaps;
}

std::string blink_code_text(const std::vector<bool>& bits) {
  std::string text;
  for (const bool bit : bits) text.push_back(bit ? '1' : '0');
  return text;
}

BlinkCodeDecoder::BlinkCodeDecoder(SensorGeometry geometry, double carrier_hz,
                                   std::vector<std::vector<bool>> codes, double tolerance)
    : width_(geometry.width),
      carrier_hz_(carrier_hz),
      carrier_per_us_(carrier_hz * 1e-6),
      tolerance_(tolerance),
      code_count_(codes.size()) {
  if (!(carrier_hz > 0.0) || !std::isfinite(carrier_hz))
    throw ConfigError("frequency_hz", "a blink code's carrier must be > 0 Hz");
  if (!(tolerance > 0.0 && tolerance < 0.5))
    throw ConfigError("code_tolerance", "must be in (0, 0.5) carrier periods");
  std::vector<std::vector<int>> cycles;
  for (const std::vector<bool>& code : codes) {
    const std::string text = blink_code_text(code);
    std::vector<int> cycle = blink_code_gaps(code);
    if (cycle.empty()) throw ConfigError("code", "blink code '" + text + "' has no set bit");
    if (static_cast<int>(cycle.size()) > kMaxCodeGaps)
      throw ConfigError("code", "blink code '" + text + "' has more than " +
                                    std::to_string(kMaxCodeGaps) + " set bits in its cycle");
    for (const int gap : cycle) {
      if (gap > kMaxGap)
        throw ConfigError("code", "blink code '" + text + "' has more than " +
                                      std::to_string(kMaxGap - 1) + " zeros in a row");
      longest_gap_ = std::max(longest_gap_, gap);
    }
    cycles.push_back(std::move(cycle));
  }
  // Every rotation of a cycle is one key; a window of one code's stream that is a key of another
  // would make them indistinguishable.
  std::map<std::pair<std::size_t, std::uint64_t>, std::size_t> owner;  // (gaps, key) -> code
  for (std::size_t c = 0; c < cycles.size(); ++c)
    for (std::size_t r = 0; r < cycles[c].size(); ++r)
      owner[{cycles[c].size(), pack(cycles[c], r, cycles[c].size())}] = c;
  for (std::size_t c = 0; c < cycles.size(); ++c)
    for (const auto& [window, other] : owner) {
      if (other == c) continue;
      for (std::size_t r = 0; r < cycles[c].size(); ++r)
        if (pack(cycles[c], r, window.first) == window.second)
          throw ConfigError("code", "blink codes '" + blink_code_text(codes[c]) + "' and '" +
                                        blink_code_text(codes[other]) +
                                        "' can be mistaken for each other: part of the first's "
                                        "blinking reads as the second (codes are cyclic)");
    }
  for (const auto& [window, code] : owner) {
    const int gaps = static_cast<int>(window.first);
    if (windows_.empty() || windows_.back().gaps != gaps)
      windows_.push_back({gaps,
                          gaps >= 16 ? ~std::uint64_t{0} : (std::uint64_t{1} << (4 * gaps)) - 1,
                          keys_.size(), keys_.size()});
    keys_.push_back({window.second, static_cast<std::uint32_t>(code)});
    windows_.back().end = keys_.size();
  }
  history_.assign(static_cast<std::size_t>(geometry.width) * geometry.height * 2, 0);
}

}  // namespace evmocap::markers
