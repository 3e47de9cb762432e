#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/io/observations_csv.hpp>

namespace evmocap::io {
namespace {

MarkerModel model() {
  MarkerModel m;
  m.bodies.push_back({"a", {{0, 700.0, {0, 0, 0}}, {1, 800.0, {0.1, 0, 0}}}});
  m.bodies.push_back({"b", {{5, 900.0, {0, 0, 0}}}});
  return m;
}

TEST(ObservationsCsv, ReadsTheContractAndIgnoresExtraColumns) {
  const auto observations = parse_observations_csv(
      "t_s,body,marker,u_px,v_px,quality\n0.001,a,0,10.5,20.25,3\n0.001,b,5,1,2,1\n0.002, a, 1, "
      "3.5, 4\n",
      "o.csv", model());
  ASSERT_EQ(observations.size(), 3u);
  EXPECT_EQ(observations[0].t_us, 1000);
  EXPECT_EQ(observations[1].body, 1u);
  EXPECT_EQ(observations[1].marker, 5);
  EXPECT_DOUBLE_EQ(observations[0].v_px, 20.25);
  EXPECT_EQ(observations[2].t_us, 2000);
}

TEST(ObservationsCsv, LinesOutOfTimeOrderAreSortedAndCounted) {
  // Written LED by LED: each LED's track, one after the other.
  ObservationsCsvCounts counts;
  const auto observations = parse_observations_csv(
      "t_s,body,marker,u_px,v_px\n0.001,a,0,1,1\n0.002,a,0,2,2\n0.003,a,0,3,3\n"
      "0.001,a,1,4,4\n0.002,a,1,5,5\n0.002,b,5,6,6\n",
      "o.csv", model(), &counts);
  EXPECT_EQ(counts.out_of_order, 3u);
  EXPECT_EQ(counts.unseen, 0u);
  ASSERT_EQ(observations.size(), 6u);
  const std::vector<std::pair<std::int64_t, double>> expected{
      {1000, 1}, {1000, 4}, {2000, 2}, {2000, 5}, {2000, 6}, {3000, 3}};  // stable within a time
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(observations[i].t_us, expected[i].first) << i;
    EXPECT_EQ(observations[i].u_px, expected[i].second) << i;
  }
  (void)parse_observations_csv("t_s,body,marker,u_px,v_px\n0.001,a,0,1,1\n0.001,a,1,1,1\n", "o.csv",
                               model(), &counts);
  EXPECT_EQ(counts.out_of_order, 0u);
}

TEST(ObservationsCsv, AnLedNotSeenIsLeftOutNotAnError) {
  ObservationsCsvCounts counts;
  const auto observations = parse_observations_csv(
      "t_s,body,marker,u_px,v_px\n0.001,a,0,nan,nan\n0.001,a,1,4,4\n0.002,a,0,NaN,3\n"
      "0.002,a,1,,\n0.003,a,0,5,5\n",
      "o.csv", model(), &counts);
  EXPECT_EQ(counts.unseen, 3u);
  ASSERT_EQ(observations.size(), 2u);
  EXPECT_EQ(observations[0].u_px, 4.0);
  EXPECT_EQ(observations[1].t_us, 3000);
  // Other text, or an infinite position, is still an error.
  EXPECT_THROW(
      (void)parse_observations_csv("t_s,body,marker,u_px,v_px\n0.001,a,0,x,1\n", "o.csv", model()),
      FormatError);
  EXPECT_THROW((void)parse_observations_csv("t_s,body,marker,u_px,v_px\n0.001,a,0,inf,1\n", "o.csv",
                                            model()),
               FormatError);
}

TEST(ObservationsCsv, ErrorsNameTheLine) {
  const auto line_of = [](const std::string& text) {
    try {
      (void)parse_observations_csv(text, "o.csv", model());
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(line_of("t,body,marker,u,v\n").find("line 1: the header"), std::string::npos);
  EXPECT_NE(line_of("t_s,body,marker,u_px,v_px\n0.1,z,0,1,1\n").find("line 2: body 'z'"),
            std::string::npos);
  EXPECT_NE(line_of("t_s,body,marker,u_px,v_px\n0.1,a,7,1,1\n").find("no marker 7"),
            std::string::npos);
  EXPECT_NE(line_of("t_s,body,marker,u_px,v_px\n0.1,a,0,x,1\n").find("line 2"), std::string::npos);
  EXPECT_NE(line_of("").find("empty"), std::string::npos);
}

}  // namespace
}  // namespace evmocap::io
