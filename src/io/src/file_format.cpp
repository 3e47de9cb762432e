#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <evmocap/io/file_format.hpp>
#include <string>

namespace evmocap::io {
namespace {

bool starts_with(std::span<const std::uint8_t> head, std::string_view magic) {
  return head.size() >= magic.size() && std::memcmp(head.data(), magic.data(), magic.size()) == 0;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

/// The header text of a '%'-headed file (Prophesee RAW or DAT), lower-cased.
std::string percent_header(std::span<const std::uint8_t> head) {
  std::string text;
  std::size_t i = 0;
  while (i < head.size() && head[i] == '%') {
    const auto end = std::find(head.begin() + static_cast<std::ptrdiff_t>(i), head.end(), '\n');
    text.append(head.begin() + static_cast<std::ptrdiff_t>(i), end);
    text.push_back('\n');
    if (end == head.end()) break;
    i = static_cast<std::size_t>(end - head.begin()) + 1;
  }
  return lower(text);
}

/// True when the bytes look like lines of numbers ("t x y p"), comments allowed.
bool looks_like_text_events(std::span<const std::uint8_t> head) {
  if (head.empty()) return false;
  int numeric_lines = 0;
  std::size_t i = 0;
  while (i < head.size() && numeric_lines < 3) {
    const auto end = std::find(head.begin() + static_cast<std::ptrdiff_t>(i), head.end(), '\n');
    const std::string line(head.begin() + static_cast<std::ptrdiff_t>(i), end);
    if (end == head.end() && numeric_lines > 0) break;  // a cut-off last line says nothing
    i = static_cast<std::size_t>(end - head.begin()) + 1;
    if (line.empty() || line[0] == '#') continue;
    int fields = 0;
    bool in_field = false;
    for (char c : line) {
      const auto u = static_cast<unsigned char>(c);
      if (std::isdigit(u) || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E') {
        if (!in_field) ++fields;
        in_field = true;
      } else if (c == ' ' || c == '\t' || c == ',' || c == '\r') {
        in_field = false;
      } else {
        return false;
      }
    }
    if (fields != 4 && !(fields == 2 && numeric_lines == 0)) return false;
    ++numeric_lines;
    if (end == head.end()) break;
  }
  return numeric_lines > 0;
}

}  // namespace

std::string_view to_string(FileFormat format) {
  switch (format) {
    case FileFormat::kText:
      return "text";
    case FileFormat::kAedat2:
      return "aedat2";
    case FileFormat::kAedat3:
      return "aedat3";
    case FileFormat::kAedat4:
      return "aedat4";
    case FileFormat::kEvt2:
      return "evt2";
    case FileFormat::kEvt21:
      return "evt21";
    case FileFormat::kEvt3:
      return "evt3";
    case FileFormat::kDat:
      return "dat";
    case FileFormat::kRosbag1:
      return "rosbag1";
    case FileFormat::kRosbag2Sqlite:
      return "rosbag2";
    case FileFormat::kRosbag2Mcap:
      return "mcap";
  }
  return "unknown";
}

std::string_view describe(FileFormat format) {
  switch (format) {
    case FileFormat::kText:
      return "text (t x y p)";
    case FileFormat::kAedat2:
      return "AEDAT 2.0 (jAER)";
    case FileFormat::kAedat3:
      return "AEDAT 3.1 (cAER)";
    case FileFormat::kAedat4:
      return "AEDAT 4.0 (DV)";
    case FileFormat::kEvt2:
      return "Prophesee RAW, EVT 2.0";
    case FileFormat::kEvt21:
      return "Prophesee RAW, EVT 2.1";
    case FileFormat::kEvt3:
      return "Prophesee RAW, EVT 3.0";
    case FileFormat::kDat:
      return "Prophesee DAT";
    case FileFormat::kRosbag1:
      return "ROS 1 bag";
    case FileFormat::kRosbag2Sqlite:
      return "ROS 2 bag (sqlite3)";
    case FileFormat::kRosbag2Mcap:
      return "ROS 2 bag (MCAP)";
  }
  return "unknown";
}

bool can_reorder(FileFormat format) {
  return format != FileFormat::kEvt2 && format != FileFormat::kEvt21 && format != FileFormat::kEvt3;
}

std::optional<FileFormat> format_from_name(std::string_view name) {
  const std::string n = lower(std::string(name));
  if (n == "text" || n == "txt" || n == "csv") return FileFormat::kText;
  if (n == "aedat2" || n == "aedat") return FileFormat::kAedat2;
  if (n == "aedat3") return FileFormat::kAedat3;
  if (n == "aedat4") return FileFormat::kAedat4;
  if (n == "evt2" || n == "evt2.0") return FileFormat::kEvt2;
  if (n == "evt21" || n == "evt2.1") return FileFormat::kEvt21;
  if (n == "evt3" || n == "evt3.0" || n == "raw") return FileFormat::kEvt3;
  if (n == "dat") return FileFormat::kDat;
  if (n == "rosbag1" || n == "bag") return FileFormat::kRosbag1;
  if (n == "rosbag2" || n == "db3" || n == "sqlite") return FileFormat::kRosbag2Sqlite;
  if (n == "mcap") return FileFormat::kRosbag2Mcap;
  return std::nullopt;
}

std::optional<FileFormat> format_from_extension(const std::filesystem::path& path) {
  const std::string ext = lower(path.extension().string());
  if (ext == ".txt" || ext == ".csv") return FileFormat::kText;
  if (ext == ".aedat") return FileFormat::kAedat2;
  if (ext == ".aedat3") return FileFormat::kAedat3;
  if (ext == ".aedat4") return FileFormat::kAedat4;
  if (ext == ".raw") return FileFormat::kEvt3;
  if (ext == ".dat") return FileFormat::kDat;
  if (ext == ".bag") return FileFormat::kRosbag1;
  if (ext == ".db3") return FileFormat::kRosbag2Sqlite;
  if (ext == ".mcap") return FileFormat::kRosbag2Mcap;
  return std::nullopt;
}

std::optional<FileFormat> detect_format(std::span<const std::uint8_t> head,
                                        const std::filesystem::path& path) {
  if (starts_with(head, "#!AER-DAT4.0")) return FileFormat::kAedat4;
  if (starts_with(head, "#!AER-DAT3")) return FileFormat::kAedat3;
  if (starts_with(head, "#!AER-DAT2") || starts_with(head, "#!AER-DAT1")) {
    return FileFormat::kAedat2;
  }
  if (starts_with(head, "#ROSBAG V2.0")) return FileFormat::kRosbag1;
  if (starts_with(head, std::string_view("SQLite format 3\0", 16))) {
    return FileFormat::kRosbag2Sqlite;
  }
  if (starts_with(head, "\x89MCAP0\r\n")) return FileFormat::kRosbag2Mcap;
  if (!head.empty() && head[0] == '%') {
    const std::string header = percent_header(head);
    if (header.find("data file containing") != std::string::npos ||
        header.find("% version") != std::string::npos) {
      return FileFormat::kDat;
    }
    if (header.find("evt 2.1") != std::string::npos || header.find("evt21") != std::string::npos) {
      return FileFormat::kEvt21;
    }
    if (header.find("evt 3") != std::string::npos || header.find("evt3") != std::string::npos) {
      return FileFormat::kEvt3;
    }
    if (header.find("evt 2") != std::string::npos || header.find("evt2") != std::string::npos) {
      return FileFormat::kEvt2;
    }
    const auto by_extension = format_from_extension(path);
    if (by_extension == FileFormat::kDat) return FileFormat::kDat;
    return std::nullopt;  // a RAW header without an encoding cannot be decoded safely
  }
  if (looks_like_text_events(head)) return FileFormat::kText;
  // Text that does not parse as events is still text when the name says so: the text reader
  // then names the offending line.
  if (format_from_extension(path) == FileFormat::kText && !head.empty() &&
      std::all_of(head.begin(), head.end(), [](std::uint8_t c) {
        return c >= 0x20 || c == '\n' || c == '\r' || c == '\t';
      })) {
    return FileFormat::kText;
  }
  return std::nullopt;
}

}  // namespace evmocap::io
