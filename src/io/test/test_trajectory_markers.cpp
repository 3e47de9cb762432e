#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/marker_yaml.hpp>
#include <evmocap/io/text_file.hpp>
#include <evmocap/io/tum.hpp>
#include <evmocap/io/yaml_fields.hpp>
#include <filesystem>
#include <string>

namespace evmocap::io {
namespace {

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("evmocap_test_" + std::to_string(::getpid()) + "_" + name);
}

TEST(Tum, RoundTripKeepsEveryPose) {
  std::vector<StampedPose> poses;
  for (int i = 0; i < 50; ++i) {
    const double t = 1700000000.0 + 0.001 * i;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(1, 2, 3).normalized()));
    poses.push_back({t, RigidTransform(q, Eigen::Vector3d(0.1 * i, -0.2 * i, 1.0 + 0.01 * i))});
  }
  const Trajectory trajectory(poses);
  const auto path = temp_path("round.tum");
  write_tum(trajectory, path, "a comment");
  const Trajectory back = read_tum(path);
  ASSERT_EQ(back.size(), 50u);
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_NEAR(back.samples()[i].t_s, poses[i].t_s, 1e-6);
    EXPECT_TRUE(back.samples()[i].pose.is_approx(poses[i].pose, 1e-8, 1e-8));
  }
  std::filesystem::remove(path);
}

TEST(Tum, APoseAtAWholeMicrosecondKeepsItsTimeExactly) {
  // An epoch time in seconds as a double is off by up to 0.24 us; written from the integer, the
  // line says the event's own microsecond.
  const auto path = temp_path("exact.tum");
  TumWriter writer(path);
  const RigidTransform pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0.2, 1.3));
  writer.write(std::int64_t{1734567890001018}, pose);
  writer.write(std::int64_t{-1500}, pose);
  writer.close();
  const std::string text = read_text_file(path);
  EXPECT_EQ(text.substr(0, text.find(' ')), "1734567890.001018000");
  const std::size_t second = text.find('\n') + 1;
  EXPECT_EQ(text.substr(second, text.find(' ', second) - second), "-0.001500000");
  std::filesystem::remove(path);
}

TEST(Tum, InterpolatesBetweenSamples) {
  const Trajectory trajectory(
      {{0.0, RigidTransform()},
       {1.0, RigidTransform(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())),
                            Eigen::Vector3d(2.0, 0.0, 0.0))}});
  const auto mid = trajectory.at(0.25);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(mid->rotation()).angle(), 0.25, 1e-9);
  EXPECT_FALSE(trajectory.at(1.5));
}

TEST(Tum, MalformedLinesNameTheLine) {
  const std::string text = "# header\n0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 1\n";
  try {
    (void)parse_tum(text, "bad.tum");
    FAIL() << "expected a FormatError";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
    EXPECT_EQ(e.byte_offset(), 27u);
  }
  EXPECT_THROW((void)parse_tum("0 0 0 0 0 0 0 2\n", "q.tum"), FormatError);  // not unit
  EXPECT_THROW((void)parse_tum("1 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n", "t.tum"), FormatError);
  EXPECT_THROW((void)parse_tum("1 0 0 0 0 0 nan 1\n", "n.tum"), FormatError);
  EXPECT_THROW((void)read_tum(temp_path("missing.tum")), IoError);
}

TEST(MarkerYaml, RoundTrip) {
  MarkerModel model;
  model.bodies.push_back(
      {"quad one", {{0, 740.0, {0.1, 0.1, -0.02}}, {1, 1030.0, {-0.1, 0.1, -0.02}}}});
  model.bodies.push_back({"b", {{7, 1610.5, {0.0, 0.0, 0.0}}}});
  const MarkerModel back = parse_marker_yaml(to_marker_yaml(model), "m.yaml");
  ASSERT_EQ(back.bodies.size(), 2u);
  EXPECT_EQ(back.bodies[0].name, "quad one");
  ASSERT_EQ(back.bodies[0].leds.size(), 2u);
  EXPECT_EQ(back.bodies[0].leds[1].id, 1);
  EXPECT_DOUBLE_EQ(back.bodies[0].leds[1].frequency_hz, 1030.0);
  EXPECT_TRUE(back.bodies[0].leds[1].position_m.isApprox(Eigen::Vector3d(-0.1, 0.1, -0.02)));
  EXPECT_DOUBLE_EQ(back.bodies[1].leds[0].frequency_hz, 1610.5);
  ASSERT_NE(back.find("b"), nullptr);
}

TEST(MarkerYaml, BlinkCodesAreReadAndWritten) {
  const MarkerModel coded = parse_marker_yaml(
      "bodies:\n  - name: a\n    markers:\n      - {id: 0, frequency_hz: 4000, code: \"0010111\", "
      "position_m: [0, 0, 0]}\n      - {id: 1, frequency_hz: 4000, code: 0110, position_m: [1, 0, "
      "0]}\n      - {id: 2, frequency_hz: 900, position_m: [0, 1, 0]}\n",
      "m.yaml");
  const std::vector<bool> first{false, false, true, false, true, true, true};
  EXPECT_EQ(coded.bodies[0].leds[0].code, first);
  // Unquoted, leading zeros are kept: the code is text, not a number.
  EXPECT_EQ(coded.bodies[0].leds[1].code, (std::vector<bool>{false, true, true, false}));
  EXPECT_TRUE(coded.bodies[0].leds[2].code.empty());
  const MarkerModel back = parse_marker_yaml(to_marker_yaml(coded), "m.yaml");
  EXPECT_EQ(back.bodies[0].leds[0].code, first);
  EXPECT_TRUE(back.bodies[0].leds[2].code.empty());
  for (const std::string bad : {"\"10x1\"", "\"\""}) {
    try {
      (void)parse_marker_yaml(
          "bodies:\n  - name: a\n    markers:\n      - {id: 0, frequency_hz: "
          "4000, code: " +
              bad + ", position_m: [0, 0, 0]}\n",
          "m.yaml");
      ADD_FAILURE() << bad << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), "bodies[0].markers[0].code") << bad;
    }
  }
}

TEST(MarkerYaml, ErrorsNameTheKey) {
  const auto key_of = [](const std::string& text) {
    try {
      (void)parse_marker_yaml(text, "m.yaml");
    } catch (const ConfigError& e) {
      return e.key();
    }
    return std::string("no error");
  };
  EXPECT_EQ(key_of("bodies:\n  - name: a\n    markers:\n      - {id: 0, frequency_hz: -5, "
                   "position_m: [0, 0, 0]}\n"),
            "bodies[0].markers[0].frequency_hz");
  EXPECT_EQ(key_of("bodies:\n  - name: a\n    markers:\n      - {id: 0, frequency_hz: 5, "
                   "position_m: [0, 0, 0]}\n      - {id: 0, frequency_hz: 6, position_m: [0, 0, "
                   "0]}\n"),
            "bodies[0].markers[1].id");
  EXPECT_EQ(key_of("bodies:\n  - name: a\n    markers:\n      - {id: 0, frequency_hz: 5}\n"),
            "bodies[0].markers[0].position_m");
  EXPECT_EQ(key_of("bodies: []\n"), "bodies");
  EXPECT_EQ(key_of("bodies:\n  - name: a\n"), "bodies[0].markers");
  // "leds" is read as "markers".
  const MarkerModel leds = parse_marker_yaml(
      "bodies:\n  - name: a\n    leds:\n      - {id: 3, frequency_hz: 5, position_m: [0, 0, 1]}\n",
      "m.yaml");
  EXPECT_EQ(leds.bodies[0].leds[0].id, 3);
  EXPECT_THROW((void)parse_marker_yaml("bodies: [\n", "m.yaml"), FormatError);
}

TEST(YamlFields, UnknownKeysAreRefusedWithTheirPath) {
  YamlFields top(parse_yaml("a: 1\nnested: {b: 2, typo: 3}\n", "f.yaml"), "", "f.yaml");
  EXPECT_DOUBLE_EQ(top.number("a", 0, 10), 1.0);
  YamlFields nested = top.map("nested");
  EXPECT_EQ(nested.integer("b", 0, 5), 2);
  try {
    nested.finish();
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "nested.typo");
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)top.number("a", 2, 10), ConfigError);
}

TEST(TextFile, WriterLeavesNothingBehindWithoutClose) {
  const auto path = temp_path("partial.txt");
  {
    TextFileWriter writer(path);
    writer.printf("%d %s\n", 42, "x");
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  {
    TextFileWriter writer(path);
    writer.printf("%d %s\n", 42, "x");
    writer.close();
  }
  EXPECT_EQ(read_text_file(path), "42 x\n");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace evmocap::io
