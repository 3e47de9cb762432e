#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/markers/blink_codes.hpp>
#include <evmocap/markers/frequency_maps.hpp>
#include <evmocap/markers/marker_tracker.hpp>
#include <string>

namespace evmocap::markers {
namespace {

std::vector<bool> bits(const std::string& text) {
  std::vector<bool> out;
  for (const char c : text) out.push_back(c == '1');
  return out;
}

// Rises (and falls, half a carrier period later) of one pixel blinking `code` on `carrier_hz`,
// `repeats` times over, starting `phase` bits into the code.
std::vector<Transition> blinks(const std::string& code, double carrier_hz, int repeats, int phase,
                               std::uint16_t x = 3, double jitter_periods = 0.0) {
  std::vector<Transition> out;
  const double period_us = 1e6 / carrier_hz;
  std::int64_t last_rise = -1;
  std::int64_t last_fall = -1;
  const int length = static_cast<int>(code.size());
  for (int n = 0; n < repeats * length; ++n) {
    if (code[static_cast<std::size_t>((n + phase) % length)] != '1') continue;
    const double wobble = (n % 2 == 0 ? 1.0 : -1.0) * jitter_periods * period_us;
    const auto rise = static_cast<std::int64_t>(n * period_us + wobble);
    const auto fall = static_cast<std::int64_t>((n + 0.5) * period_us + wobble);
    out.push_back({rise, x, 0, true, last_rise < 0 ? 0 : rise - last_rise});
    out.push_back({fall, x, 0, false, last_fall < 0 ? 0 : fall - last_fall});
    last_rise = rise;
    last_fall = fall;
  }
  return out;
}

TEST(BlinkCodes, GapsAreTheCyclicDistancesBetweenSetBits) {
  EXPECT_EQ(blink_code_gaps(bits("1011")), (std::vector<int>{2, 1, 1}));
  EXPECT_EQ(blink_code_gaps(bits("0010110111")), (std::vector<int>{2, 1, 2, 1, 1, 3}));
  EXPECT_EQ(blink_code_gaps(bits("1010")), (std::vector<int>{2}));  // a square wave at half
  EXPECT_EQ(blink_code_gaps(bits("11001100")), (std::vector<int>{1, 3}));
  EXPECT_TRUE(blink_code_gaps(bits("0000")).empty());
}

TEST(BlinkCodes, EachCodeIsDecodedAfterOneCycleWhateverItsPhase) {
  const std::vector<std::string> codes{"0010010111", "0010011011", "0011110101", "0010010011"};
  std::vector<std::vector<bool>> code_bits;
  for (const std::string& code : codes) code_bits.push_back(bits(code));
  BlinkCodeDecoder decoder({8, 1}, 4000.0, code_bits);
  for (std::size_t c = 0; c < codes.size(); ++c)
    for (int phase = 0; phase < 10; ++phase) {
      const auto x = static_cast<std::uint16_t>(c);
      const std::vector<Transition> transitions = blinks(codes[c], 4000.0, 3, phase, x, 0.05);
      int decoded = 0;
      int wrong = 0;
      for (const Transition& t : transitions) {
        const int code = decoder.decode(t);
        if (code == static_cast<int>(c)) ++decoded;
        if (code >= 0 && code != static_cast<int>(c)) ++wrong;
      }
      EXPECT_EQ(wrong, 0) << codes[c] << " phase " << phase;
      // Every transition after the first cycle (the first transition has no interval).
      const auto ones = static_cast<int>(std::count(codes[c].begin(), codes[c].end(), '1'));
      EXPECT_EQ(decoded, 2 * (3 * ones - ones)) << codes[c] << " phase " << phase;
      // The next pixel's history starts afresh for the next phase.
      decoder.decode({0, x, 0, true, 1});
      decoder.decode({0, x, 0, false, 1});
    }
}

TEST(BlinkCodes, AnIntervalOffTheCarrierRestartsTheSequence) {
  BlinkCodeDecoder decoder({4, 1}, 4000.0, {bits("1011")});
  std::vector<Transition> transitions = blinks("1011", 4000.0, 3, 0);
  int decoded = 0;
  for (Transition t : transitions) {
    if (t.rising && t.t_us == 2000) t.interval_us += 100;  // 0.4 periods off
    if (t.rising) decoded += decoder.decode(t) == 0 ? 1 : 0;
  }
  // Rises 1 and 2 complete no cycle, nor the broken one and the two after it.
  EXPECT_EQ(decoded, 9 - 3 - 3);
}

TEST(BlinkCodes, CodesThatCanBeMistakenAreRefused) {
  const auto refused = [](std::vector<std::string> texts) {
    std::vector<std::vector<bool>> codes;
    for (const std::string& t : texts) codes.push_back(bits(t));
    try {
      BlinkCodeDecoder({4, 4}, 4000.0, codes);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused({"1011", "1101"}), "");  // one is the other, a bit later
  EXPECT_NE(refused({"10", "1010"}), "");    // the same square wave
  EXPECT_NE(refused({"1", "1101"}), "");     // the second's two ones in a row read as the first
  EXPECT_NE(refused({"0000"}), "");
  EXPECT_NE(refused({"1" + std::string(15, '0')}), "");                    // 15 zeros in a row
  EXPECT_NE(refused({"1011", "10"}).find("mistaken"), std::string::npos);  // 1011 has a gap of 2
  EXPECT_EQ(refused({"1011", "10011", "1000111"}), "");
}

TEST(BlinkCodes, FrequenciesFedByACodesIntervalsAreRefused) {
  // A code's intervals at 4 kHz are 250, 500 and 750 us: 2 kHz would collect them.
  BlinkCodes codes{4000.0, {bits("1011")}};
  EXPECT_THROW(FrequencyMaps({8, 8}, {2000.0}, {}, codes), ConfigError);
  EXPECT_NO_THROW(FrequencyMaps({8, 8}, {900.0}, {}, codes));
}

TEST(BlinkCodes, CodedLedsShareOneCarrier) {
  MarkerModel model;
  model.bodies.push_back({"a",
                          {{0, 4000.0, {0, 0, 0}, bits("0010111")},
                           {1, 4000.0, {1, 0, 0}, bits("0011011")},
                           {2, 4200.0, {0, 1, 0}, bits("0010011")}}});
  EXPECT_THROW(MarkerTracker({8, 8}, model, {}), ConfigError);
  model.bodies[0].leds[2].frequency_hz = 4000.0;
  EXPECT_NO_THROW(MarkerTracker({8, 8}, model, {}));
}

// Two LEDs with codes and one with a frequency, side by side: each map lights only at its LED.
TEST(BlinkCodes, CodedAndFrequencyLedsLightTheirOwnMaps) {
  const double carrier_hz = 4000.0;
  const std::vector<std::string> codes{"0010111", "0011011"};
  std::vector<Event> events;
  const double period_us = 1e6 / carrier_hz;
  for (std::size_t c = 0; c < codes.size(); ++c)
    for (int n = 0; n < 80; ++n) {
      if (codes[c][static_cast<std::size_t>(n) % codes[c].size()] != '1') continue;
      const auto x = static_cast<std::uint16_t>(2 + 20 * c);
      events.push_back({static_cast<std::int64_t>(n * period_us), x, 5, kOn});
      events.push_back({static_cast<std::int64_t>((n + 0.5) * period_us), x, 5, kOff});
    }
  for (int n = 0; n < 18; ++n) {  // 900 Hz at x = 50
    events.push_back({static_cast<std::int64_t>(n * 1e6 / 900.0), 50, 5, kOn});
    events.push_back({static_cast<std::int64_t>((n + 0.5) * 1e6 / 900.0), 50, 5, kOff});
  }
  std::sort(events.begin(), events.end(),
            [](const Event& a, const Event& b) { return a.t_us < b.t_us; });
  FrequencyMapConfig config;
  config.window_us = 20000.0;
  FrequencyMaps maps({64, 8}, {900.0}, config, {carrier_hz, {bits(codes[0]), bits(codes[1])}});
  std::vector<Candidate> found;
  maps.add(events,
           [&](std::int64_t, std::span<const Candidate> c) { found.assign(c.begin(), c.end()); });
  maps.add(std::vector<Event>{{30000, 0, 0, kOn}},
           [&](std::int64_t, std::span<const Candidate> c) { found.assign(c.begin(), c.end()); });
  ASSERT_EQ(found.size(), 3u);
  for (const Candidate& c : found) {
    const double expected_x = c.target == 0 ? 50.0 : 2.0 + 20.0 * static_cast<double>(c.target - 1);
    EXPECT_NEAR(c.u_px, expected_x, 1e-9) << "target " << c.target;
  }
}

}  // namespace
}  // namespace evmocap::markers
