#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/boxes_csv.hpp>
#include <evmocap/io/text_file.hpp>
#include <string_view>

#include "csv_fields.hpp"

namespace evmocap::io {
namespace {

/// The header's first columns must be `names`, in order. @return the index of `optional`, or 0.
template <class Fail>
std::size_t check_header(const std::vector<std::string_view>& fields,
                         std::initializer_list<std::string_view> names, std::string_view optional,
                         const Fail& fail) {
  std::string expected;
  for (const std::string_view n : names) expected += (expected.empty() ? "" : ",") + std::string(n);
  if (fields.size() < names.size()) throw fail("the header must start with " + expected);
  std::size_t i = 0;
  for (const std::string_view n : names)
    if (fields[i++] != n) throw fail("the header must start with " + expected);
  for (std::size_t k = names.size(); k < fields.size(); ++k)
    if (fields[k] == optional) return k;
  return 0;
}

/// Four numbers from fields[first..first+3]: a box whose max edges are not before its min ones.
template <class Fail>
ImageBox box_of(const std::vector<std::string_view>& fields, std::size_t first, const Fail& fail) {
  ImageBox box;
  if (!csv::number(fields[first], box.x_min_px) || !csv::number(fields[first + 1], box.y_min_px) ||
      !csv::number(fields[first + 2], box.x_max_px) ||
      !csv::number(fields[first + 3], box.y_max_px))
    throw fail("the box's edges must be numbers");
  if (box.x_max_px < box.x_min_px || box.y_max_px < box.y_min_px)
    throw fail("the box's max edge lies before its min edge");
  return box;
}

template <class Fail>
std::int64_t time_of(std::string_view field, const Fail& fail) {
  double t_s = 0.0;
  if (!csv::number(field, t_s)) throw fail("t_s is not a number");
  return static_cast<std::int64_t>(std::llround(t_s * 1e6));
}

}  // namespace

std::vector<ScoredBox> parse_detections_csv(const std::string& text, const std::string& file) {
  std::vector<ScoredBox> boxes;
  bool header = true;
  std::size_t id_column = 0;
  csv::for_each_line(text, file, [&](const std::vector<std::string_view>& fields, auto fail) {
    if (header) {
      id_column = check_header(
          fields, {"t_s", "x_min_px", "y_min_px", "x_max_px", "y_max_px", "score"}, "id", fail);
      header = false;
      return;
    }
    if (fields.size() < 6) throw fail("expected at least 6 fields");
    ScoredBox b;
    b.t_us = time_of(fields[0], fail);
    b.box = box_of(fields, 1, fail);
    if (!csv::number(fields[5], b.score)) throw fail("score is not a number");
    if (id_column > 0 && id_column < fields.size()) {
      double id = 0.0;
      if (!csv::number(fields[id_column], id) || id != std::floor(id))
        throw fail("id is not an integer");
      b.id = static_cast<std::int64_t>(id);
    }
    boxes.push_back(b);
  });
  if (header) throw FormatError("empty: no header line", file, 0);
  return boxes;
}

std::vector<ScoredBox> parse_tracks_csv(const std::string& text, const std::string& file) {
  std::vector<ScoredBox> boxes;
  bool header = true;
  csv::for_each_line(text, file, [&](const std::vector<std::string_view>& fields, auto fail) {
    if (header) {
      (void)check_header(
          fields, {"t_s", "id", "x_min_px", "y_min_px", "x_max_px", "y_max_px", "score"}, "", fail);
      header = false;
      return;
    }
    if (fields.size() < 7) throw fail("expected at least 7 fields");
    ScoredBox b;
    b.t_us = time_of(fields[0], fail);
    double id = 0.0;
    if (!csv::number(fields[1], id) || id != std::floor(id) || std::abs(id) > 9e15)
      throw fail("id is not an integer");
    b.id = static_cast<std::int64_t>(id);
    b.box = box_of(fields, 2, fail);
    if (!csv::number(fields[6], b.score)) throw fail("score is not a number");
    boxes.push_back(b);
  });
  if (header) throw FormatError("empty: no header line", file, 0);
  return boxes;
}

std::vector<ScoredBox> read_tracks_csv(const std::filesystem::path& path) {
  return parse_tracks_csv(read_text_file(path), path.string());
}

std::vector<TruthBox> parse_truth_boxes_csv(const std::string& text, const std::string& file) {
  std::vector<TruthBox> boxes;
  bool header = true;
  std::size_t visible_column = 0;
  csv::for_each_line(text, file, [&](const std::vector<std::string_view>& fields, auto fail) {
    if (header) {
      visible_column =
          check_header(fields, {"t_s", "body", "x_min_px", "y_min_px", "x_max_px", "y_max_px"},
                       "visible_fraction", fail);
      header = false;
      return;
    }
    if (fields.size() < 6) throw fail("expected at least 6 fields");
    TruthBox b;
    b.t_us = time_of(fields[0], fail);
    b.body = std::string(fields[1]);
    b.box = box_of(fields, 2, fail);
    if (visible_column > 0 && visible_column < fields.size() &&
        (!csv::number(fields[visible_column], b.visible_fraction) || b.visible_fraction < 0.0 ||
         b.visible_fraction > 1.0))
      throw fail("visible_fraction must be a number in [0, 1]");
    boxes.push_back(b);
  });
  if (header) throw FormatError("empty: no header line", file, 0);
  return boxes;
}

std::vector<ScoredBox> read_detections_csv(const std::filesystem::path& path) {
  return parse_detections_csv(read_text_file(path), path.string());
}

std::vector<TruthBox> read_truth_boxes_csv(const std::filesystem::path& path) {
  return parse_truth_boxes_csv(read_text_file(path), path.string());
}

}  // namespace evmocap::io
