#include <gtest/gtest.h>

#include <evmocap/fleet/tello_protocol.hpp>

namespace evmocap::fleet {
namespace {

TEST(TelloProtocol, ParsesTheSdkCommands) {
  EXPECT_EQ(parse_tello_command("command").command->verb, TelloVerb::kCommand);
  EXPECT_EQ(parse_tello_command("takeoff\r\n").command->verb, TelloVerb::kTakeoff);
  const auto rc = parse_tello_command("rc -10 20 -100 100");
  ASSERT_TRUE(rc.command);
  EXPECT_EQ(rc.command->verb, TelloVerb::kRc);
  EXPECT_EQ(rc.command->arguments, (std::array<int, 4>{-10, 20, -100, 100}));
  const auto left = parse_tello_command("left 50");
  EXPECT_EQ(left.command->verb, TelloVerb::kMove);
  EXPECT_EQ(left.command->arguments[0], -50);
  EXPECT_EQ(parse_tello_command("ccw 90").command->arguments[0], 90);
  EXPECT_EQ(parse_tello_command("cw 90").command->arguments[0], -90);
  EXPECT_EQ(parse_tello_command("go 100 0 0 50").command->verb, TelloVerb::kGo);
  const auto query = parse_tello_command("battery?");
  EXPECT_EQ(query.command->verb, TelloVerb::kQuery);
  EXPECT_EQ(query.command->text, "battery?");
}

TEST(TelloProtocol, RejectsWhatSdk2OutlawsWithAReason) {
  EXPECT_EQ(parse_tello_command("rc 0 0 0 101").error, "Out of range");
  EXPECT_EQ(parse_tello_command("rc 0 0 0").error, "Expected four arguments");
  EXPECT_EQ(parse_tello_command("up 19").error, "Out of range");
  EXPECT_EQ(parse_tello_command("go 10 10 10 50").error, "Out of range");  // all within 20 cm
  EXPECT_EQ(parse_tello_command("speed 5").error, "Out of range");
  EXPECT_EQ(parse_tello_command("fly").error, "Unknown command");
  EXPECT_EQ(parse_tello_command("up ten").error, "Not a number: ten");
  EXPECT_EQ(parse_tello_command("").error, "Empty command");
  EXPECT_EQ(parse_tello_command("takeoff now").error, "Unexpected argument");
  EXPECT_EQ(parse_tello_command(std::string("rc \xff")).error, "Not ASCII");
  EXPECT_FALSE(parse_tello_command(std::string(300, 'a')).command);
}

TEST(TelloProtocol, FormatsRcClamped) {
  EXPECT_EQ(format_rc(-150, 20, 0, 100), "rc -100 20 0 100");
}

TEST(TelloProtocol, TheStateDatagramRoundTrips) {
  TelloState state;
  state.pitch_deg = -3;
  state.roll_deg = 4;
  state.yaw_deg = -170;
  state.vgx = 12;
  state.h_cm = 80;
  state.battery_percent = 87;
  state.baro_m = 1.25;
  state.agz = -998.5;
  const std::string text = format_tello_state(state);
  EXPECT_EQ(text.substr(0, 30), "mid:-1;x:0;y:0;z:0;mpry:0,0,0;");
  EXPECT_EQ(text.substr(text.size() - 2), "\r\n");
  const auto back = parse_tello_state(text);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->pitch_deg, -3);
  EXPECT_EQ(back->yaw_deg, -170);
  EXPECT_EQ(back->vgx, 12);
  EXPECT_EQ(back->battery_percent, 87);
  EXPECT_DOUBLE_EQ(back->baro_m, 1.25);
  EXPECT_DOUBLE_EQ(back->agz, -998.5);
}

TEST(TelloProtocol, ReadsAnSdk13StateAndRefusesATruncatedOne) {
  // SDK 1.3 drones send no mission pad fields.
  const std::string sdk13 =
      "pitch:0;roll:0;yaw:5;vgx:0;vgy:0;vgz:0;templ:60;temph:62;tof:10;h:0;bat:90;baro:0.5;"
      "time:0;agx:1.00;agy:-2.00;agz:-1001.00;\r\n";
  const auto state = parse_tello_state(sdk13);
  ASSERT_TRUE(state);
  EXPECT_EQ(state->yaw_deg, 5);
  EXPECT_FALSE(parse_tello_state(sdk13.substr(0, 40)));
  EXPECT_FALSE(parse_tello_state("pitch:x;"));
}

}  // namespace
}  // namespace evmocap::fleet
