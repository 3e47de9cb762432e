#include <algorithm>
#include <charconv>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/observations_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <limits>
#include <string_view>

#include "csv_fields.hpp"

namespace evmocap::io {
namespace {

using csv::number;

/// An LED a tracker did not see this time: its position written as NaN, or left empty.
bool unseen(std::string_view text) {
  double value = 0.0;
  if (text.empty()) return true;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return error == std::errc() && end == text.data() + text.size() && std::isnan(value);
}

}  // namespace

std::vector<MarkerObservation> parse_observations_csv(const std::string& text,
                                                      const std::string& file,
                                                      const MarkerModel& model,
                                                      ObservationsCsvCounts* counts) {
  std::vector<MarkerObservation> observations;
  bool header = true;
  std::size_t visible_column = 0;  // 0: none (the simulator's gt/leds.csv has one)
  double newest_t = -std::numeric_limits<double>::infinity();
  ObservationsCsvCounts counted;
  csv::for_each_line(text, file, [&](const std::vector<std::string_view>& fields, auto fail) {
    if (header) {
      static constexpr std::string_view kColumns[] = {"t_s", "body", "marker", "u_px", "v_px"};
      if (fields.size() < 5) throw fail("the header must start with t_s,body,marker,u_px,v_px");
      for (std::size_t i = 0; i < 5; ++i)
        if (fields[i] != kColumns[i])
          throw fail("the header must start with t_s,body,marker,u_px,v_px");
      for (std::size_t i = 5; i < fields.size(); ++i)
        if (fields[i] == "visible") visible_column = i;
      header = false;
      return;
    }
    if (fields.size() < 5) throw fail("expected at least 5 fields");
    MarkerObservation o;
    double t_s = 0.0;
    double marker = 0.0;
    if (!number(fields[0], t_s)) throw fail("t_s is not a number");
    if (t_s < newest_t)
      ++counted.out_of_order;
    else
      newest_t = t_s;
    o.t_us = static_cast<std::int64_t>(std::llround(t_s * 1e6));
    const auto body = std::find_if(model.bodies.begin(), model.bodies.end(),
                                   [&](const MarkerBody& b) { return b.name == fields[1]; });
    if (body == model.bodies.end())
      throw fail("body '" + std::string(fields[1]) + "' is not in the marker model");
    o.body = static_cast<std::size_t>(body - model.bodies.begin());
    if (!number(fields[2], marker) || marker != std::floor(marker))
      throw fail("marker is not an integer id");
    o.marker = static_cast<int>(marker);
    if (std::none_of(body->leds.begin(), body->leds.end(),
                     [&](const MarkerLed& led) { return led.id == o.marker; }))
      throw fail("body '" + body->name + "' has no marker " + std::to_string(o.marker));
    if (unseen(fields[3]) || unseen(fields[4]) ||
        (visible_column > 0 && visible_column < fields.size() && fields[visible_column] == "0")) {
      ++counted.unseen;
      return;
    }
    if (!number(fields[3], o.u_px) || !number(fields[4], o.v_px))
      throw fail("u_px and v_px must be numbers");
    o.quality = 1.0;
    observations.push_back(o);
  });
  if (header) throw FormatError("empty: no header line", file, 0);
  if (counted.out_of_order > 0)
    std::stable_sort(
        observations.begin(), observations.end(),
        [](const MarkerObservation& a, const MarkerObservation& b) { return a.t_us < b.t_us; });
  if (counts) *counts = counted;
  return observations;
}

std::vector<MarkerObservation> read_observations_csv(const std::filesystem::path& path,
                                                     const MarkerModel& model,
                                                     ObservationsCsvCounts* counts) {
  return parse_observations_csv(read_text_file(path), path.string(), model, counts);
}

}  // namespace evmocap::io
