#include <charconv>
#include <cmath>
#include <evmocap/core/error.hpp>
#include <evmocap/io/tum.hpp>
#include <iterator>
#include <vector>

namespace evmocap::io {
namespace {

bool parse_numbers(std::string_view line, double* values, std::size_t count) {
  std::size_t position = 0;
  for (std::size_t i = 0; i < count; ++i) {
    while (position < line.size() &&
           (line[position] == ' ' || line[position] == '\t' || line[position] == ','))
      ++position;
    const char* begin = line.data() + position;
    const auto [end, error] = std::from_chars(begin, line.data() + line.size(), values[i]);
    if (error != std::errc() || !std::isfinite(values[i])) return false;
    position = static_cast<std::size_t>(end - line.data());
  }
  while (position < line.size() &&
         (line[position] == ' ' || line[position] == '\t' || line[position] == '\r'))
    ++position;
  return position == line.size();
}

}  // namespace

Trajectory parse_tum(const std::string& text, const std::string& file) {
  std::vector<StampedPose> poses;
  std::size_t line_start = 0;
  std::size_t line_number = 0;
  while (line_start < text.size()) {
    std::size_t line_end = text.find('\n', line_start);
    if (line_end == std::string::npos) line_end = text.size();
    ++line_number;
    std::string_view line(text.data() + line_start, line_end - line_start);
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first != std::string_view::npos && line[first] != '#') {
      line.remove_prefix(first);
      double v[8];
      const auto where = static_cast<std::uint64_t>(line_start + first);
      if (!parse_numbers(line, v, 8))
        throw FormatError(
            "line " + std::to_string(line_number) + ": expected 8 numbers 't tx ty tz qx qy qz qw'",
            file, where);
      const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
      if (std::abs(q.norm() - 1.0) > 1e-2)
        throw FormatError(
            "line " + std::to_string(line_number) + ": the quaternion is not of unit length", file,
            where);
      if (!poses.empty() && !(v[0] > poses.back().t_s))
        throw FormatError(
            "line " + std::to_string(line_number) + ": time is not later than the line before",
            file, where);
      poses.push_back({v[0], RigidTransform(q.normalized(), Eigen::Vector3d(v[1], v[2], v[3]))});
    }
    line_start = line_end + 1;
  }
  return Trajectory(std::move(poses));
}

Trajectory read_tum(const std::filesystem::path& path) {
  return parse_tum(read_text_file(path), path.string());
}

TumWriter::TumWriter(const std::filesystem::path& path, const std::string& comment) : out_(path) {
  if (!comment.empty()) out_.printf("# %s\n", comment.c_str());
}

void TumWriter::write(const StampedPose& pose) {
  out_.write_fixed(pose.t_s, 9);
  write_pose(pose.pose);
}

void TumWriter::write(std::int64_t t_us, const RigidTransform& pose) {
  const std::uint64_t magnitude = t_us < 0 ? std::uint64_t{0} - static_cast<std::uint64_t>(t_us)
                                           : static_cast<std::uint64_t>(t_us);
  out_.printf("%s%llu.%06llu000", t_us < 0 ? "-" : "",
              static_cast<unsigned long long>(magnitude / 1000000),
              static_cast<unsigned long long>(magnitude % 1000000));
  write_pose(pose);
}

void TumWriter::write_pose(const RigidTransform& pose) {
  const Eigen::Vector3d& p = pose.translation();
  const Eigen::Quaterniond& q = pose.rotation();
  const double fields[] = {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
  for (const double field : fields) {
    out_.write(" ");
    out_.write_fixed(field, 9);
  }
  out_.write("\n");
  ++poses_written_;
}

void write_tum(const Trajectory& trajectory, const std::filesystem::path& path,
               const std::string& comment) {
  TumWriter writer(path, comment);
  for (const StampedPose& pose : trajectory.samples()) writer.write(pose);
  writer.close();
}

}  // namespace evmocap::io
