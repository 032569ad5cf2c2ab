// The TOML config parser (nfoc::ParseTwrConfig): a key given replaces the base value, a key left
// out keeps it, L / Jw / Jpsi follow Yamamoto's rules unless given, and every bad input is an
// InputError whose field() names the key, on one line.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "nfoc/error.hpp"
#include "nfoc/twr/config.hpp"

namespace nfoc {
namespace {

TwrConfig Parse(const std::string& text, const TwrConfig& base = {}) {
  return ParseTwrConfig(text, "test.toml", base);
}

// The parse must fail with field() == @p field, and what() on one line starting with the field.
void ExpectFieldError(const std::string& text, const std::string& field) {
  try {
    Parse(text);
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(field + ": ", 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

TEST(Config, EmptyTextKeepsTheBase) {
  const TwrConfig cfg = Parse("");
  const RobotSpec ev3 = Ev3Spec();
  EXPECT_EQ(cfg.robot.M, ev3.M);
  EXPECT_EQ(cfg.robot.Kt, ev3.Kt);
  EXPECT_FALSE(cfg.robot.L.has_value());
  EXPECT_EQ(cfg.weights.Q, TwrWeights{}.Q);
  EXPECT_EQ(cfg.weights.R, TwrWeights{}.R);
}

TEST(Config, EveryRobotKeyIsRead) {
  // Distinct values, so a key written into the wrong field shows.
  const TwrConfig cfg = Parse(
      "[robot]\ng = 9.8\nm = 0.06\nR = 0.03\nM = 0.7\nH = 0.2\nL = 0.09\nJw = 2e-5\n"
      "Jpsi = 3e-3\nJm = 2e-5\nRm = 7.0\nKb = 0.5\nKt = 0.3\nn = 2\nfm = 0.003\nfw = 0.001\n");
  const RobotSpec& r = cfg.robot;
  EXPECT_EQ(r.g, 9.8);
  EXPECT_EQ(r.m, 0.06);
  EXPECT_EQ(r.R, 0.03);
  EXPECT_EQ(r.M, 0.7);
  EXPECT_EQ(r.H, 0.2);
  EXPECT_EQ(r.L, 0.09);
  EXPECT_EQ(r.Jw, 2e-5);
  EXPECT_EQ(r.Jpsi, 3e-3);
  EXPECT_EQ(r.Jm, 2e-5);
  EXPECT_EQ(r.Rm, 7.0);
  EXPECT_EQ(r.Kb, 0.5);
  EXPECT_EQ(r.Kt, 0.3);
  EXPECT_EQ(r.n, 2.0);  // a TOML integer is a number too
  EXPECT_EQ(r.fm, 0.003);
  EXPECT_EQ(r.fw, 0.001);
}

TEST(Config, OverrideKeepsTheOtherKeysOfTheBase) {
  TwrConfig base;
  base.robot = NxtwayGsSpec();
  const TwrConfig cfg = Parse("[robot]\nM = 0.7\n", base);
  EXPECT_EQ(cfg.robot.M, 0.7);
  EXPECT_EQ(cfg.robot.m, NxtwayGsSpec().m);  // 0.03, not the EV3's 0.05
  EXPECT_EQ(cfg.robot.R, NxtwayGsSpec().R);
  EXPECT_EQ(cfg.robot.H, NxtwayGsSpec().H);
}

TEST(Config, DerivedInertiasFollowTheOverriddenBody) {
  // The Section 4.3 body: L = H / 2 = 0.13, Jpsi = M L^2 / 3 from the new M and H.
  const RobotParameters p = Parse("[robot]\nM = 0.76\nH = 0.26\n").robot.Resolve();
  EXPECT_DOUBLE_EQ(p.L, 0.13);
  EXPECT_DOUBLE_EQ(p.Jpsi, 0.76 * 0.13 * 0.13 / 3.0);
  EXPECT_DOUBLE_EQ(p.Jw, 0.05 * 0.027 * 0.027 / 2.0);
}

TEST(Config, GivenInertiasAreNotDerived) {
  const RobotParameters p = Parse("[robot]\nH = 0.3\nL = 0.1\nJw = 1e-4\n").robot.Resolve();
  EXPECT_EQ(p.L, 0.1);  // not H / 2 = 0.15
  EXPECT_EQ(p.Jw, 1e-4);
  EXPECT_DOUBLE_EQ(p.Jpsi, 0.64 * 0.1 * 0.1 / 3.0);  // derived from the given L
  const RobotParameters q = Parse("[robot]\nJpsi = 5e-3\n").robot.Resolve();
  EXPECT_EQ(q.Jpsi, 5e-3);
  EXPECT_DOUBLE_EQ(q.L, 0.105);
}

TEST(Config, WeightsAreRead) {
  const TwrConfig cfg = Parse("[weights]\nQ = [1, 2.5, 3, 0, 5]\nR = [1, 2]\n");
  ASSERT_EQ(cfg.weights.Q.size(), 5);
  EXPECT_EQ(cfg.weights.Q(1), 2.5);
  EXPECT_EQ(cfg.weights.Q(3), 0.0);  // Q >= 0: a zero weight is allowed
  ASSERT_EQ(cfg.weights.R.size(), 2);
  EXPECT_EQ(cfg.weights.R(1), 2.0);
}

TEST(Config, DeadMotorIsNotAnInputError) {
  // Kt = 0 is a physical robot whose design has no stabilising solution: the Riccati solver
  // reports that (exit 1 from the CLI), the parser must let it through.
  EXPECT_EQ(Parse("[robot]\nKt = 0\n").robot.Kt, 0.0);
}

TEST(Config, SyntaxErrorNamesTheFileAndLine) {
  try {
    Parse("[robot]\nM = = 1\n");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "test.toml");
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
}

TEST(Config, UnknownTable) {
  ExpectFieldError("[motor]\nKt = 1\n", "motor");
}
TEST(Config, TopLevelKeyIsNotATable) {
  ExpectFieldError("M = 1\n", "M");
}
TEST(Config, RobotNotATable) {
  ExpectFieldError("robot = 3\n", "robot");
}
TEST(Config, UnknownRobotKey) {
  ExpectFieldError("[robot]\nmass = 1\n", "robot.mass");
}
TEST(Config, UnknownWeightsKey) {
  ExpectFieldError("[weights]\nS = [1]\n", "weights.S");
}
TEST(Config, StringForNumber) {
  ExpectFieldError("[robot]\nM = \"0.64\"\n", "robot.M");
}
TEST(Config, BoolForNumber) {
  ExpectFieldError("[robot]\nKt = true\n", "robot.Kt");
}
TEST(Config, ArrayForNumber) {
  ExpectFieldError("[robot]\nH = [0.2]\n", "robot.H");
}
TEST(Config, SubTableForNumber) {
  ExpectFieldError("[robot.g]\nx = 1\n", "robot.g");
}
TEST(Config, NanRejected) {
  ExpectFieldError("[robot]\nM = nan\n", "robot.M");
}
TEST(Config, InfRejected) {
  ExpectFieldError("[robot]\ng = -inf\n", "robot.g");
}
TEST(Config, NegativeMass) {
  ExpectFieldError("[robot]\nM = -0.64\n", "robot.M");
}
TEST(Config, NegativeWheelMass) {
  ExpectFieldError("[robot]\nm = -1\n", "robot.m");
}
TEST(Config, ZeroResistance) {
  ExpectFieldError("[robot]\nRm = 0\n", "robot.Rm");
}
TEST(Config, NegativeFriction) {
  ExpectFieldError("[robot]\nfm = -0.1\n", "robot.fm");
}
TEST(Config, GivenLengthNotPositive) {
  ExpectFieldError("[robot]\nL = 0\n", "robot.L");
}
TEST(Config, GivenInertiaNegative) {
  ExpectFieldError("[robot]\nJpsi = -1e-3\n", "robot.Jpsi");
}
TEST(Config, DerivedInertiaOverflows) {
  // Each value finite, the derived M L^2 / 3 is not.
  ExpectFieldError("[robot]\nM = 1e300\nH = 1e300\n", "robot.Jpsi");
}
TEST(Config, QWrongLength) {
  ExpectFieldError("[weights]\nQ = [1, 2, 3]\n", "weights.Q");
}
TEST(Config, RWrongLength) {
  ExpectFieldError("[weights]\nR = [1]\n", "weights.R");
}
TEST(Config, QNotAnArray) {
  ExpectFieldError("[weights]\nQ = 20\n", "weights.Q");
}
TEST(Config, QEntryNotANumber) {
  ExpectFieldError("[weights]\nQ = [20, 1, \"1\", 1, 5]\n", "weights.Q[2]");
}
TEST(Config, QEntryNegative) {
  ExpectFieldError("[weights]\nQ = [20, -1, 1, 1, 5]\n", "weights.Q[1]");
}
TEST(Config, QEntryNan) {
  ExpectFieldError("[weights]\nQ = [20, 1, 1, 1, nan]\n", "weights.Q[4]");
}
TEST(Config, REntryZero) {
  ExpectFieldError("[weights]\nR = [10, 0]\n", "weights.R[1]");
}
TEST(Config, REntryNegative) {
  ExpectFieldError("[weights]\nR = [-10, 10]\n", "weights.R[0]");
}
TEST(Config, REntryInf) {
  ExpectFieldError("[weights]\nR = [inf, 10]\n", "weights.R[0]");
}

class ConfigFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("nfoc_test_config_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::filesystem::path dir_;
};

TEST_F(ConfigFile, LoadsFromDisk) {
  const auto path = dir_ / "robot.toml";
  std::ofstream(path) << "[robot]\nM = 0.76\n";
  EXPECT_EQ(LoadTwrConfig(path.string(), {}).robot.M, 0.76);
}

TEST_F(ConfigFile, EmptyFileIsValid) {
  const auto path = dir_ / "empty.toml";
  std::ofstream{path};
  EXPECT_EQ(LoadTwrConfig(path.string(), {}).robot.M, Ev3Spec().M);
}

TEST_F(ConfigFile, MissingFileNamesConfig) {
  try {
    LoadTwrConfig((dir_ / "missing.toml").string(), {});
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "config");
    EXPECT_NE(std::string(e.what()).find("missing.toml"), std::string::npos) << e.what();
  }
}

TEST_F(ConfigFile, DirectoryIsNotAnEmptyConfig) {
  // An ifstream opens a directory and reads nothing; that must not pass as "no overrides".
  try {
    LoadTwrConfig(dir_.string(), {});
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "config");
  }
}

TEST_F(ConfigFile, ErrorsNameTheFile) {
  const auto path = dir_ / "broken.toml";
  std::ofstream(path) << "[robot\n";
  try {
    LoadTwrConfig(path.string(), {});
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), path.string());
  }
}

}  // namespace
}  // namespace nfoc
