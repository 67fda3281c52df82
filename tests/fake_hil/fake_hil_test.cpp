// libqarm_fake_hil.so's C API as the hil backend meets it: the exports, hil_open's checks, the
// card-specific options, the channels, the messages, reset, counts, threads and the absence of
// allocation. The faults: fake_hil_fault_test.cpp; the servos' physics: fake_hil_servo_test.cpp.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include "fake_hil_fixture.hpp"
#ifdef QARM_FAKE_HIL_COUNTS_ALLOCATIONS
#include "allocation_counter.hpp"
#endif

namespace qarm::fake_hil {
namespace {

TEST_F(FakeHil, ExportsEverySdkFunctionAndNothingOfTheQarmLibraries) {
  const FakeHilApi& a = api();
  for (const void* fn : {reinterpret_cast<const void*>(a.open), reinterpret_cast<const void*>(a.close),
                         reinterpret_cast<const void*>(a.set_options), reinterpret_cast<const void*>(a.read),
                         reinterpret_cast<const void*>(a.write_other), reinterpret_cast<const void*>(a.message),
                         reinterpret_cast<const void*>(a.inject), reinterpret_cast<const void*>(a.time_s),
                         reinterpret_cast<const void*>(a.true_position), reinterpret_cast<const void*>(a.true_velocity),
                         reinterpret_cast<const void*>(a.current_a), reinterpret_cast<const void*>(a.mode),
                         reinterpret_cast<const void*>(a.reads), reinterpret_cast<const void*>(a.writes),
                         reinterpret_cast<const void*>(a.reset)}) {
    EXPECT_NE(fn, nullptr);
  }
  // The library links qarm::config, as this test does: its copy must stay its own.
  EXPECT_EQ(dlsym(fake_hil_library(),
                  "_ZN4qarm6config16load_robot_modelERKNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEE"),
            nullptr);
  // Every defined dynamic symbol is an SDK or control function.
  FILE* pipe = popen((std::string("nm -D --defined-only ") + QARM_FAKE_HIL_LIBRARY + " 2>/dev/null").c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::array<char, 512> line{};
  int exported = 0;
  while (std::fgets(line.data(), line.size(), pipe) != nullptr) {
    std::string name(line.data());
    name = name.substr(name.find_last_of(' ') + 1);
    name.erase(name.find_last_not_of('\n') + 1);
    const bool ours = name.starts_with("hil_") || name.starts_with("msg_") || name.starts_with("fake_hil_");
    EXPECT_TRUE(ours) << "exported: " << name;
    exported += ours ? 1 : 0;
  }
  pclose(pipe);
  EXPECT_EQ(exported, 15);
}

TEST_F(FakeHil, OpenChecksTheBoardTypeAndIdentifierOneCardAtATime) {
  t_card card = nullptr;
  EXPECT_EQ(api().open("q8_usb", "0", &card), -179);
  EXPECT_NE(message(-179).find("QERR_UNRECOGNIZED_BOARD_TYPE"), std::string::npos);
  EXPECT_EQ(api().open(kBoardType, "1", &card), -108);
  EXPECT_NE(message(-108).find("'1'"), std::string::npos) << message(-108);
  open();
  EXPECT_EQ(api().open(kBoardType, "0", &card), -109);
  EXPECT_EQ(api().close(card_), 0);
  EXPECT_EQ(api().close(card_), -113) << "closed twice";
  EXPECT_EQ(api().open(kBoardType, "0", &card_), 0);
  api().reset();
  card_ = nullptr;
  setenv(kBoardIdVariable, "0@tcpip://localhost:18900", 1);
  EXPECT_EQ(api().open(kBoardType, "0", &card), -108);
  EXPECT_EQ(api().open(kBoardType, "0@tcpip://localhost:18900", &card_), 0);
}

TEST_F(FakeHil, OpenWithoutAUsableEnvironmentFailsAndSaysWhy) {
  t_card card = nullptr;
  unsetenv(kRobotVariable);
  EXPECT_EQ(api().open(kBoardType, "0", &card), -108);
  EXPECT_NE(message(-108).find(kRobotVariable), std::string::npos) << message(-108);
  setenv(kRobotVariable, "/nonexistent/robot.yaml", 1);
  EXPECT_EQ(api().open(kBoardType, "0", &card), -108);
  EXPECT_NE(message(-108).find("/nonexistent/robot.yaml"), std::string::npos) << message(-108);
  const std::string broken = test::write_file("broken.yaml", "name: qarm\njoints: 3\n");
  setenv(kRobotVariable, broken.c_str(), 1);
  EXPECT_EQ(api().open(kBoardType, "0", &card), -108);
  EXPECT_NE(message(-108).find(broken), std::string::npos) << message(-108);
  setenv(kRobotVariable, robot_path().c_str(), 1);
  for (const auto& [name, value] :
       std::vector<std::pair<const char*, const char*>>{{kPeriodVariable, "fast"},
                                                        {kInitialPositionVariable, "0,0,0"},
                                                        {kCurrentModeVariable, "1"},
                                                        {kCurrentChannelsVariable, "11000,1,2,3"},
                                                        {kCurrentChannelsVariable, "7,7,8,9"},
                                                        {kFaultsVariable, "timeout@0.1,nonsense"}}) {
    setenv(name, value, 1);
    EXPECT_EQ(api().open(kBoardType, "0", &card), -108) << name << "=" << value;
    EXPECT_NE(message(-108).find(name), std::string::npos) << message(-108);
    unsetenv(name);
  }
  open();  // nothing was created by the failures: the fixed environment is read now
  EXPECT_EQ(message(-108).find(kRobotVariable), std::string::npos) << "a successful open forgets the reason";
}

TEST_F(FakeHil, AnySubsetOfChannelsInAnyOrder) {
  setenv(kInitialPositionVariable, "0.1,0.2,-0.3,0.05", 1);
  open();
  const std::array<t_uint32, 2> analog{8, 5};
  const std::array<t_uint32, 4> other{10002, 1003, 3001, 1000};
  std::array<double, 2> currents{-1.0, -1.0};
  std::array<double, 4> values{};
  ASSERT_EQ(api().read(card_, analog.data(), 2, nullptr, 0, nullptr, 0, other.data(), 4, currents.data(), nullptr,
                       nullptr, values.data()),
            0);
  EXPECT_NEAR(values[0], 25.0, 1e-9);
  EXPECT_DOUBLE_EQ(values[1], quantised_position(0.05));
  EXPECT_EQ(values[2], 0.0);
  EXPECT_DOUBLE_EQ(values[3], quantised_position(0.1));
  EXPECT_EQ(
      api().read(card_, nullptr, 0, nullptr, 0, nullptr, 0, other.data(), 1, nullptr, nullptr, nullptr, values.data()),
      0)
      << "no analog channel";
}

TEST_F(FakeHil, OptionsSetTheModesAndRefuseUnknownKeysAndBadValues) {
  open();
  for (int j = 0; j < kJoints; ++j) EXPECT_EQ(api().mode(j), kPositionMode);
  EXPECT_EQ(options("j0_mode=1;j1_mode=2;j2_mode=0; j3_mode = 2 ;gripper_mode=0;j0_profile_config=0;"
                    "j1_profile_velocity=1.5708;j2_profile_acceleration=1.0472;"),
            0);
  EXPECT_EQ(api().mode(0), kPwmMode);
  EXPECT_EQ(api().mode(1), kDefaultCurrentMode);
  EXPECT_EQ(api().mode(2), kPositionMode);
  EXPECT_EQ(api().mode(3), kDefaultCurrentMode);
  for (const char* unknown : {"j0_mode=0;j4_mode=0;", "led=1;", "j0_speed=1;", "jx_mode=0;"}) {
    EXPECT_EQ(options(unknown), -573) << unknown;
    EXPECT_NE(message(-573).find("QERR_CARD_SPECIFIC_OPTION_NOT_RECOGNIZED"), std::string::npos);
  }
  for (const char* bad : {"j0_mode=0;j1_mode=7;", "j1_mode=abc;", "j1_mode;", "j1_profile_velocity=fast;",
                          "gripper_mode=0.5;", "j1_mode=;"}) {
    EXPECT_EQ(options(bad), -574) << bad;
  }
  EXPECT_NE(message(-574).find("j1_mode="), std::string::npos) << message(-574);
  EXPECT_EQ(api().mode(0), kPwmMode) << "a refused string changes no mode";
  EXPECT_EQ(api().mode(1), kDefaultCurrentMode);
  const std::string text = "j0_mode=0;bogus=1;";
  EXPECT_EQ(api().set_options(card_, text.c_str(), std::strlen("j0_mode=0;")), 0) << "only options_size characters";
  EXPECT_EQ(api().mode(0), kPositionMode);
  EXPECT_EQ(options(""), 0);
  EXPECT_EQ(api().set_options(nullptr, "j0_mode=0;", 10), -113);
}

TEST_F(FakeHil, CurrentModeCodeAndChannelsComeFromTheEnvironment) {
  setenv(kCurrentModeVariable, "5", 1);
  setenv(kCurrentChannelsVariable, "20,21,22,23", 1);
  open();
  EXPECT_EQ(options("j0_mode=2;"), -574);
  ASSERT_EQ(options("j0_mode=5;"), 0);
  EXPECT_EQ(api().mode(0), 5);
  EXPECT_EQ(write(12000, 1.0), -142);
  ASSERT_EQ(write(20, 1.0), 0);
  run(5);
  EXPECT_NEAR(api().current_a(0), 1.0 - std::exp(-0.010 / kCurrentLoopTau), 1e-9);
}

TEST_F(FakeHil, AWriteOfAnotherModesChannelIsAcceptedAndIgnored) {
  open();
  ASSERT_EQ(write(11000, 1.0), 0);
  ASSERT_EQ(write(12000, 5.0), 0);
  run(100);
  EXPECT_NEAR(api().true_position(0), 0.0, 1e-4);
  EXPECT_NEAR(api().current_a(0), 0.0, 1e-3) << "only what holding the base takes";
  ASSERT_EQ(options("j0_mode=1;"), 0);
  run(10);
  EXPECT_NEAR(api().current_a(0), 0.0, 1e-3) << "entering PWM mode, the duty starts at zero";
}

TEST_F(FakeHil, UnknownChannelsAreRefusedAndChangeNothing) {
  open();
  std::array<double, 1> value{};
  const auto read_analog = [&](t_uint32 channel) {
    return api().read(card_, &channel, 1, nullptr, 0, nullptr, 0, nullptr, 0, value.data(), nullptr, nullptr, nullptr);
  };
  const auto read_other = [&](t_uint32 channel) {
    return api().read(card_, nullptr, 0, nullptr, 0, nullptr, 0, &channel, 1, nullptr, nullptr, nullptr, value.data());
  };
  for (const t_uint32 channel : {4U, 9U, 0U, 1000U}) EXPECT_EQ(read_analog(channel), -121) << channel;
  for (const t_uint32 channel : {1004U, 999U, 2000U, 3004U, 10004U, 11004U, 5U, 12000U}) {
    EXPECT_EQ(read_other(channel), -130) << channel;
  }
  const t_uint32 encoder = 0;
  std::array<hal::hil::t_int32, 1> counts{};
  EXPECT_EQ(
      api().read(card_, nullptr, 0, &encoder, 1, nullptr, 0, nullptr, 0, nullptr, counts.data(), nullptr, nullptr),
      -124);
  for (const t_uint32 channel : {1004U, 11004U, 11005U, 5U, 3000U, 12004U})
    EXPECT_EQ(write(channel, 0.0), -142) << channel;
  const std::array<t_uint32, 2> mixed{11000, 7};
  const std::array<double, 2> duties{1.0, 0.0};
  ASSERT_EQ(options("j0_mode=1;"), 0);
  EXPECT_EQ(api().write_other(card_, mixed.data(), 2, duties.data()), -142);
  EXPECT_EQ(write(11000, std::nan("")), -4) << "not finite";
  EXPECT_EQ(api().time_s(), 0.0) << "a refused read is no period";
  run(5);
  EXPECT_NEAR(api().current_a(0), 0.0, 1e-3) << "a refused write drives nothing, not even its good channels";
  for (const t_error e : {-121, -124, -130, -142}) EXPECT_NE(message(e).find("QERR_INVALID_"), std::string::npos);
}

TEST_F(FakeHil, ErrorMessagesNeverOverrunASmallBuffer) {
  unsetenv(kRobotVariable);
  t_card card = nullptr;
  ASSERT_EQ(api().open(kBoardType, "0", &card), -108);  // a long reason for -108
  for (const t_error code : {0, -4, -14, -17, -108, -109, -113, -121, -130, -142, -179, -573, -574, -670, -12345}) {
    std::array<char, 1024> full{};
    ASSERT_EQ(api().message(nullptr, code, full.data(), full.size()), 0) << code;
    const std::size_t length = std::strlen(full.data());
    EXPECT_TRUE(std::string(full.data()).starts_with("fake HIL: ")) << full.data();
    for (std::size_t size = 0; size <= length + 2; ++size) {
      std::vector<char> buffer(length + 16, '#');
      const t_error result = api().message(nullptr, code, buffer.data(), size);
      EXPECT_EQ(result < 0, size <= length) << code << " in " << size;
      for (std::size_t k = size; k < buffer.size(); ++k) ASSERT_EQ(buffer[k], '#') << code << " in " << size;
      if (size > 0) {
        ASSERT_NE(std::find(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(size), '\0'),
                  buffer.begin() + static_cast<std::ptrdiff_t>(size));
      }
    }
  }
  EXPECT_LT(api().message(nullptr, -14, nullptr, 64), 0);
}

TEST_F(FakeHil, ResetReturnsToTheStateAfterLoad) {
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  ASSERT_EQ(write(12000, 1.0), 0);
  run(20);
  ASSERT_EQ(api().inject("timeout@1"), 0);
  api().reset();
  EXPECT_EQ(api().time_s(), 0.0);
  EXPECT_EQ(api().reads(), 0);
  EXPECT_EQ(api().writes(), 0);
  EXPECT_EQ(api().mode(0), -1);
  EXPECT_TRUE(std::isnan(api().true_position(0)));
  BoardReading r;
  EXPECT_EQ(read(r), -113) << "the card of before the reset is no card";
  setenv(kInitialPositionVariable, "0.3,0,0,0", 1);
  open();
  EXPECT_NEAR(api().true_position(0), 0.3, 1e-12) << "the environment is read again";
  EXPECT_EQ(api().mode(0), kPositionMode);
  run(600);  // 1.2 s of reads: the timeout at 1 s went with the reset
}

TEST_F(FakeHil, CountsEveryReadAndWrite) {
  open();
  run(3);
  write(1000, 0.0);
  write(7, 0.0);
  const t_uint32 bad = 4;
  std::array<double, 1> value{};
  api().read(card_, &bad, 1, nullptr, 0, nullptr, 0, nullptr, 0, value.data(), nullptr, nullptr, nullptr);
  EXPECT_EQ(api().reads(), 4);
  EXPECT_EQ(api().writes(), 2);
}

TEST_F(FakeHil, ControlFunctionsMayBeCalledFromAnotherThreadWhileTheLoopReads) {
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  std::atomic<bool> done{false};
  std::thread observer([&] {
    double sum = 0.0;
    int injected = 0;
    while (!done.load()) {
      sum += api().time_s() + api().true_position(0) + api().true_velocity(1) + api().current_a(0);
      sum += api().mode(1) + static_cast<double>(api().reads() + api().writes());
      if (injected < 20 && api().inject("overtemp:3@1000") == 0) ++injected;
    }
    EXPECT_TRUE(std::isfinite(sum));
  });
  BoardReading r;
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(write(12000, 0.2), 0);
    ASSERT_EQ(read(r), 0);
  }
  done.store(true);
  observer.join();
  EXPECT_EQ(api().reads(), 1000);
}

// The sanitizers replace malloc: allocations are counted in the plain build only, where this
// test is built (as allocation_tests is).
#ifdef QARM_FAKE_HIL_COUNTS_ALLOCATIONS
TEST_F(FakeHil, ReadAndWriteDoNotAllocate) {
  open();
  ASSERT_EQ(options("j0_mode=2;j1_mode=1;"), 0);
  const double t = api().time_s();
  ASSERT_EQ(api().inject(("timeout@" + seconds(t + 0.1) + "+0.01,stale@" + seconds(t + 0.2) +
                          "+0.02,overtemp:2@now,error:44@" + seconds(t + 0.3))
                             .c_str()),
            0);
  const std::array<t_uint32, 3> channels{12000, 11001, 1002};
  std::array<double, 3> drive{0.2, 0.1, 0.0};
  std::array<char, 256> text{};
  BoardReading r;
  int failed = 0;
  test::start_counting_allocations_on_this_thread();
  for (int k = 0; k < 1000; ++k) {
    const t_error written = api().write_other(card_, channels.data(), 3, drive.data());
    const t_error result = read(r);
    if (result != 0 || written != 0) {
      ++failed;
      api().message(nullptr, result != 0 ? result : written, text.data(), text.size());
    }
  }
  const long allocations = test::stop_counting_allocations_on_this_thread();
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(failed, 5) << "the faults' paths were taken too";
}
#endif

}  // namespace
}  // namespace qarm::fake_hil
