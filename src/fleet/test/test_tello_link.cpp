// The Tello link over real UDP sockets on loopback: the bytes a Tello takes and sends.

#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>
#include <evmocap/fleet/tello_client.hpp>
#include <evmocap/fleet/tello_emulator.hpp>
#include <memory>
#include <thread>

namespace evmocap::fleet {
namespace {

using std::chrono::milliseconds;

QuadrotorConfig calm() {
  QuadrotorConfig config;
  config.wind.drift_sigma_mps = 0.0;
  return config;
}

struct Link {
  explicit Link(const std::string& address = "127.0.0.1", TelloFirmwareConfig firmware = {},
                TelloStateListener* shared_listener = nullptr) {
    if (!shared_listener) {
      own_listener = std::make_unique<TelloStateListener>(UdpEndpoint{"127.0.0.1", 0});
      shared_listener = own_listener.get();
    }
    listener = shared_listener;
    TelloEmulatorConfig config;
    config.command = {address, 0};
    config.state_to = listener->endpoint();
    emulator = std::make_unique<TelloEmulator>(
        TelloFirmware(Quadrotor(calm(), {0, 0, 0}, 0.0, 1), firmware), config);
    TelloClientConfig client_config;
    client_config.drone = emulator->command_endpoint();
    client_config.local = {"127.0.0.1", 0};
    client = std::make_unique<TelloClient>(client_config);
  }
  /// Steps simulated time until a reply comes (or `max_s` passes).
  std::optional<std::string> fly_until_reply(double max_s) {
    for (double t = 0.0; t < max_s; t += 0.01) {
      emulator->step(0.01);
      if (auto reply = client->take_reply()) return reply;
      if (static_cast<int>(t * 100) % 20 == 0) std::this_thread::sleep_for(milliseconds(1));
    }
    std::this_thread::sleep_for(milliseconds(20));
    return client->take_reply();
  }
  void step(double seconds) {
    for (double t = 0.0; t < seconds; t += 0.01) emulator->step(0.01);
  }
  QuadrotorState drone() {
    return emulator->with_firmware([](TelloFirmware& f) { return f.drone().state(); });
  }
  std::unique_ptr<TelloStateListener> own_listener;
  TelloStateListener* listener{nullptr};
  std::unique_ptr<TelloEmulator> emulator;
  std::unique_ptr<TelloClient> client;
};

TEST(TelloLink, NothingButCommandBeforeSdkModeThenOk) {
  Link link;
  EXPECT_EQ(link.client->request("takeoff"), "error Not in SDK mode");
  EXPECT_TRUE(link.client->enter_sdk_mode());
  EXPECT_EQ(link.client->battery(), 100);
  EXPECT_EQ(link.client->request("speed?"), "100.0");
  EXPECT_EQ(link.client->request("sdk?"), "20");
  EXPECT_EQ(link.client->request("fly"), "error Unknown command");
  EXPECT_EQ(link.client->request("flip l"), "error Flips are not emulated");
  EXPECT_EQ(link.client->request("up 50"), "error Motor stop");
}

TEST(TelloLink, TakeoffRepliesWhenAirborneAndRcSticksFlyIt) {
  TelloFirmwareConfig firmware;
  firmware.rc_full_scale_mps = 1.0;
  Link link("127.0.0.1", firmware);
  ASSERT_TRUE(link.client->enter_sdk_mode());
  link.client->send("takeoff");
  EXPECT_EQ(link.fly_until_reply(6.0), "ok");
  EXPECT_EQ(link.drone().mode, FlightMode::kFlying);
  EXPECT_NEAR(link.drone().position_m.z(), 0.8, 0.03);
  EXPECT_EQ(link.client->request("takeoff"), "error Already flying");

  const std::uint64_t before = link.emulator->datagrams_received();
  link.client->rc(0, 50, 0, 0);  // half forward: 0.5 m/s along +x (yaw 0)
  ASSERT_TRUE(link.emulator->wait_for_datagrams(before + 1, milliseconds(500)));
  const double x0 = link.drone().position_m.x();
  for (int i = 0; i < 4; ++i) {  // 0.4 s each, rc renewed within the 0.5 s hold
    link.step(0.4);
    const std::uint64_t n = link.emulator->datagrams_received();
    link.client->rc(0, 50, 0, 0);
    ASSERT_TRUE(link.emulator->wait_for_datagrams(n + 1, milliseconds(500)));
  }
  EXPECT_NEAR(link.drone().velocity_mps.x(), 0.5, 0.02);
  EXPECT_GT(link.drone().position_m.x() - x0, 0.5);
  // No rc for longer than the hold: the sticks centre and it stops.
  link.step(2.0);
  EXPECT_NEAR(link.drone().velocity_mps.norm(), 0.0, 0.02);

  // A movement command replies when it ends, where it was sent to go.
  const double x1 = link.drone().position_m.x();
  link.client->send("forward 50");
  EXPECT_EQ(link.fly_until_reply(5.0), "ok");
  EXPECT_NEAR(link.drone().position_m.x() - x1, 0.5, 0.04);

  link.client->send("land");
  EXPECT_EQ(link.fly_until_reply(5.0), "ok");
  EXPECT_EQ(link.drone().mode, FlightMode::kLanded);
}

TEST(TelloLink, StateDatagramsComeTenTimesASecondFromEachDrone) {
  TelloStateListener listener(UdpEndpoint{"127.0.0.1", 0});
  Link first("127.0.0.2", {}, &listener);
  Link second("127.0.0.3", {}, &listener);
  ASSERT_TRUE(first.client->enter_sdk_mode());
  ASSERT_TRUE(second.client->enter_sdk_mode());
  first.client->send("takeoff");
  ASSERT_EQ(first.fly_until_reply(6.0), "ok");
  second.step(1.0);
  std::this_thread::sleep_for(milliseconds(100));
  const auto a = listener.latest("127.0.0.2");
  const auto b = listener.latest("127.0.0.3");
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(a->state.h_cm, 80, 3);  // the one that took off
  EXPECT_EQ(b->state.h_cm, 0);
  EXPECT_GE(b->count, 9u);  // 1 s of simulated time
  EXPECT_LE(b->count, 11u);
  EXPECT_EQ(listener.malformed(), 0u);
}

TEST(TelloLink, ItLandsBy15sWithoutACommand) {
  Link link;
  ASSERT_TRUE(link.client->enter_sdk_mode());
  link.client->send("takeoff");
  ASSERT_EQ(link.fly_until_reply(6.0), "ok");
  // 15 s from the takeoff command, about 2.3 s before the takeoff ended.
  link.step(11.5);
  EXPECT_EQ(link.drone().mode, FlightMode::kFlying);
  link.step(3.0);
  EXPECT_EQ(link.drone().mode, FlightMode::kLanded);
}

TEST(TelloLink, ALinkThatStopsAnsweringTimesOutAndSendsNoState) {
  Link link;
  ASSERT_TRUE(link.client->enter_sdk_mode());
  link.step(0.5);
  std::this_thread::sleep_for(milliseconds(50));
  const auto before = link.listener->latest("127.0.0.1");
  ASSERT_TRUE(before);
  link.emulator->set_link_up(false);
  EXPECT_EQ(link.client->request("battery?", milliseconds(100)), std::nullopt);
  EXPECT_EQ(link.client->timeouts(), 1u);
  link.step(1.0);
  std::this_thread::sleep_for(milliseconds(50));
  EXPECT_EQ(link.listener->latest("127.0.0.1")->count, before->count);
  link.emulator->set_link_up(true);
  EXPECT_EQ(link.client->battery(), 100);
}

TEST(TelloLink, ATakenPortIsAClearError) {
  Link link;
  TelloEmulatorConfig config;
  config.command = link.emulator->command_endpoint();
  EXPECT_THROW(TelloEmulator(TelloFirmware(Quadrotor(calm(), {0, 0, 0}, 0.0, 1)), config), IoError);
  EXPECT_THROW(UdpSocket(UdpEndpoint{"not-an-address", 0}), ConfigError);
}

}  // namespace
}  // namespace evmocap::fleet
