#pragma once

/// @file
/// @brief Charts of an evaluation, each drawn once through a small canvas interface and written
/// both as SVG (for reports and papers) and as PNG: lines over time, box plots (median, quartile
/// box, whiskers at 1.5 IQR, outliers, as the thesis' Figures 3.4 and 3.6) and a timeline of
/// spans (the thesis' Figure 3.5).

#include <array>
#include <evmocap/eval/event_image.hpp>
#include <filesystem>
#include <string>
#include <vector>

namespace evmocap::eval {

using Colour = std::array<std::uint8_t, 3>;  ///< RGB

/// @brief A line over x.
struct LineSeries {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;
  Colour colour{31, 119, 180};
  bool dashed{false};
  double max_step{0.0};  ///< points farther apart in x are not joined (a gap); 0: join all
};

/// @brief One box of a box plot, from raw values.
struct BoxSeries {
  std::string name;
  std::vector<double> values;
};

/// @brief A bar on a timeline row.
struct Span {
  int row;
  double start;
  double end;
  Colour colour{200, 60, 50};
};

/// @brief A chart: lines, boxes or timeline spans (one kind per chart).
struct Chart {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<LineSeries> lines;
  std::vector<BoxSeries> boxes;
  std::vector<std::string> rows;  ///< timeline row labels, top first
  std::vector<Span> spans;
  int width_px{900};
  int height_px{380};
};

/// @return text with <, > and & escaped for XML and HTML.
[[nodiscard]] std::string xml_escaped(const std::string& text);

/// @return the chart as a self-contained SVG document.
[[nodiscard]] std::string chart_svg(const Chart& chart);
/// @return the chart as a picture.
[[nodiscard]] RgbImage chart_image(const Chart& chart);
/// @brief Writes `stem`.svg and `stem`.png. @throws IoError.
void write_chart(const Chart& chart, const std::filesystem::path& stem);

}  // namespace evmocap::eval
