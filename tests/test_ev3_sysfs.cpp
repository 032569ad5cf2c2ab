// The EV3 runtime's sysfs layer against hand-made ev3dev trees (nfoc/ev3/sysfs.hpp): finding the
// devices, setting the gyro's mode, scaling position and voltage, clamping duty cycles, and
// refusing a missing attribute or a wrong sensor with a message naming the path. No timing here:
// the real-time runs of nfoc-ev3 are CTest's ev3_* tests (tests/ev3_brick.cpp).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "nfoc/ev3/sysfs.hpp"

namespace {

namespace fs = std::filesystem;
using nfoc::ev3::Ev3Brick;
using nfoc::ev3::Ev3Ports;

void Put(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string Get(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A brick with the gyro on in3 (sensor2, after an ultrasonic and a touch sensor), the motors
// on outA (unused), outB and outC with 180 counts a turn, and the battery at 7.65 V.
class Ev3SysfsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("nfoc_ev3_sysfs_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
             "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    const fs::path s = root_ / "sys/class/lego-sensor", m = root_ / "sys/class/tacho-motor";
    const char* drivers[3] = {"lego-ev3-us", "lego-ev3-touch", "lego-ev3-gyro"};
    for (int i = 0; i < 3; ++i) {
      const fs::path d = s / ("sensor" + std::to_string(i));
      Put(d / "driver_name", std::string(drivers[i]) + "\n");
      Put(d / "address", "ev3-ports:in" + std::to_string(i + 1) + "\n");
      Put(d / "mode", "GYRO-ANG\n");
      Put(d / "value0", "-12\n");
    }
    const char* ports[3] = {"outC", "outA", "outB"};  // motor order is not port order
    for (int i = 0; i < 3; ++i) {
      const fs::path d = m / ("motor" + std::to_string(i));
      Put(d / "address", std::string("ev3-ports:") + ports[i] + "\n");
      Put(d / "count_per_rot", "180\n");
      Put(d / "position", std::to_string(90 * (i + 1)) + "\n");
      Put(d / "duty_cycle_sp", "0\n");
      Put(d / "command", "");
    }
    Put(root_ / "sys/class/power_supply/lego-ev3-battery/voltage_now", "7650000\n");
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path motor(int i) const {
    return root_ / "sys/class/tacho-motor" / ("motor" + std::to_string(i));
  }
  fs::path root_;
};

TEST_F(Ev3SysfsTest, FindsTheDevicesSetsGyroRateAndScales) {
  std::string why;
  const auto b = Ev3Brick::Open(root_.string(), Ev3Ports{}, &why);
  ASSERT_TRUE(b) << why;
  EXPECT_EQ(Get(root_ / "sys/class/lego-sensor/sensor2/mode"), "GYRO-RATE");
  EXPECT_EQ(Get(root_ / "sys/class/lego-sensor/sensor1/mode"), "GYRO-ANG\n");  // untouched
  double rate = 0, left = 0, right = 0, volts = 0;
  ASSERT_TRUE(b->ReadGyro(&rate, &why)) << why;
  EXPECT_DOUBLE_EQ(rate, -12 * 0.017453292519943295);  // deg/s -> rad/s
  // left is outB = motor2 (270 counts), right outC = motor0 (90); 180 counts a turn.
  ASSERT_TRUE(b->ReadWheels(&left, &right, &why)) << why;
  EXPECT_NEAR(left, 1.5 * 2 * std::numbers::pi, 1e-12);
  EXPECT_NEAR(right, 0.5 * 2 * std::numbers::pi, 1e-12);
  ASSERT_TRUE(b->ReadBattery(&volts, &why)) << why;
  EXPECT_NEAR(volts, 7.65, 1e-12);  // microvolts -> V
  // Motors: nothing written by Open().
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(Get(motor(i) / "command"), "");
    EXPECT_EQ(Get(motor(i) / "duty_cycle_sp"), "0\n");
  }
}

TEST_F(Ev3SysfsTest, DutyCyclesAreRoundedAndClamped) {
  EXPECT_EQ(nfoc::ev3::DutyCycleSp(42.4), 42);
  EXPECT_EQ(nfoc::ev3::DutyCycleSp(-42.6), -43);
  EXPECT_EQ(nfoc::ev3::DutyCycleSp(250.0), 100);
  EXPECT_EQ(nfoc::ev3::DutyCycleSp(-1e300), -100);
  EXPECT_EQ(nfoc::ev3::DutyCycleSp(std::nan("")), 0);
  std::string why;
  const auto b = Ev3Brick::Open(root_.string(), Ev3Ports{}, &why);
  ASSERT_TRUE(b) << why;
  ASSERT_TRUE(b->SetDuty(180.0, -100.7, &why)) << why;
  EXPECT_EQ(Get(motor(2) / "duty_cycle_sp"), "100");
  EXPECT_EQ(Get(motor(0) / "duty_cycle_sp"), "-100");
  EXPECT_EQ(Get(motor(1) / "duty_cycle_sp"), "0\n");  // outA is not ours
  ASSERT_TRUE(b->RunDirect(&why)) << why;
  EXPECT_EQ(Get(motor(2) / "command"), "run-direct");
  ASSERT_TRUE(b->Stop(&why)) << why;
  EXPECT_EQ(Get(motor(2) / "command"), "stop");
  EXPECT_EQ(Get(motor(0) / "command"), "stop");
  EXPECT_EQ(Get(motor(0) / "duty_cycle_sp"), "0");
}

TEST_F(Ev3SysfsTest, MissingAttributeIsRefusedNamingThePath) {
  for (const char* rel :
       {"sys/class/lego-sensor/sensor2/value0", "sys/class/tacho-motor/motor2/count_per_rot",
        "sys/class/tacho-motor/motor0/position", "sys/class/tacho-motor/motor2/duty_cycle_sp",
        "sys/class/power_supply/lego-ev3-battery/voltage_now"}) {
    SetUp();
    fs::remove(root_ / rel);
    std::string why;
    EXPECT_FALSE(Ev3Brick::Open(root_.string(), Ev3Ports{}, &why)) << rel;
    // The attribute's path, or for the battery (any power supply would do) its class directory.
    const std::string parent = (root_ / rel).parent_path().parent_path().string();
    EXPECT_NE(why.find(parent), std::string::npos) << why;
    EXPECT_EQ(why.find('\n'), std::string::npos) << why;
    EXPECT_EQ(Get(motor(2) / "command"), "") << rel;
  }
}

TEST_F(Ev3SysfsTest, WrongSensorOnTheGyroPortIsRefused) {
  Ev3Ports ports;
  ports.gyro = "in2";  // the touch sensor
  std::string why;
  EXPECT_FALSE(Ev3Brick::Open(root_.string(), ports, &why));
  EXPECT_NE(why.find("sensor1/driver_name"), std::string::npos) << why;
  EXPECT_NE(why.find("lego-ev3-touch"), std::string::npos) << why;
  ports.gyro = "in3";
  EXPECT_TRUE(Ev3Brick::Open(root_.string(), ports, &why)) << why;
  // No gyro anywhere: the message names the sensor that is there instead.
  Put(root_ / "sys/class/lego-sensor/sensor2/driver_name", "lego-ev3-color\n");
  EXPECT_FALSE(Ev3Brick::Open(root_.string(), Ev3Ports{}, &why));
  EXPECT_NE(why.find("driver_name"), std::string::npos) << why;
}

TEST_F(Ev3SysfsTest, ValuesThatAreNotNumbersAreReadErrors) {
  std::string why;
  const auto b = Ev3Brick::Open(root_.string(), Ev3Ports{}, &why);
  ASSERT_TRUE(b) << why;
  double rate = 0;
  for (const char* text : {"nan\n", "", "12abc\n", "1.5\n"}) {
    Put(root_ / "sys/class/lego-sensor/sensor2/value0", text);
    EXPECT_FALSE(b->ReadGyro(&rate, &why)) << text;
    EXPECT_NE(why.find("sensor2/value0"), std::string::npos) << why;
  }
  Put(root_ / "sys/class/lego-sensor/sensor2/value0", "3\n");
  Put(root_ / "sys/class/tacho-motor/motor0/count_per_rot", "0\n");
  EXPECT_FALSE(Ev3Brick::Open(root_.string(), Ev3Ports{}, &why));
  EXPECT_NE(why.find("count_per_rot"), std::string::npos) << why;
}

}  // namespace
