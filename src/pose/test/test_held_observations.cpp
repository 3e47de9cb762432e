#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/pose/held_observations.hpp>
#include <vector>

namespace evmocap::pose {
namespace {

MarkerModel two_bodies() {
  MarkerModel model;
  model.bodies.push_back(
      {"a",
       {{0, 700.0, {0.1, 0.0, 0.0}}, {1, 800.0, {0.0, 0.1, 0.0}}, {2, 900.0, {-0.1, 0.0, 0.0}}}});
  model.bodies.push_back({"b",
                          {{0, 1000.0, {0.1, 0.0, 0.0}},
                           {1, 1100.0, {0.0, 0.1, 0.0}},
                           {2, 1200.0, {-0.1, 0.0, 0.0}}}});
  return model;
}

std::vector<int> markers_of(std::span<const MarkerObservation> observations) {
  std::vector<int> markers;
  for (const MarkerObservation& o : observations) markers.push_back(o.marker);
  return markers;
}

TEST(HeldObservations, EachTimeGetsTheNewestOfEveryLedWithinTheHold) {
  HeldObservations held(two_bodies(), 0.002);
  const std::vector<MarkerObservation> first{{1000, 0, 0, 10.0, 10.0, 1.0},
                                             {1000, 1, 0, 50.0, 50.0, 1.0}};
  EXPECT_EQ(markers_of(held.gather(0, first)), std::vector<int>({0}));  // its own body only
  const std::vector<MarkerObservation> second{{1500, 0, 1, 20.0, 20.0, 1.0}};
  const auto gathered = held.gather(0, second);
  ASSERT_EQ(markers_of(gathered), std::vector<int>({1, 0}));
  EXPECT_EQ(gathered[1].t_us, 1000);  // held with the time it was seen
  const std::vector<MarkerObservation> newer{{2000, 0, 0, 11.0, 11.0, 1.0}};
  const auto renewed = held.gather(0, newer);
  ASSERT_EQ(markers_of(renewed), std::vector<int>({0, 1}));  // LED 0 as given, not twice
  EXPECT_EQ(renewed[0].u_px, 11.0);
  const std::vector<MarkerObservation> late{{3600, 0, 2, 30.0, 30.0, 1.0}};
  // LED 1 (1500 us) is now 2.1 ms old, beyond the hold; LED 0 (2000 us) is not.
  EXPECT_EQ(markers_of(held.gather(0, late)), std::vector<int>({2, 0}));
  EXPECT_TRUE(held.gather(1, late).empty());  // nothing of body b at this time
}

TEST(HeldObservations, RefusesANegativeHold) {
  EXPECT_THROW(HeldObservations(two_bodies(), -0.001), ConfigError);
}

}  // namespace
}  // namespace evmocap::pose
