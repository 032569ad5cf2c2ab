// The nfoc command line's interface contract, checked by running the built binary:
// exit codes (0 done, 1 numerical failure, 2 bad input), a single stderr line naming the field
// for every kind of bad input, the JSON keys scripts rely on, the CSV layout, and the paper's
// gains (Section 4.2 K_l, Table 4.1) as the user sees them.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "nfoc/version.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using Result = nfoc::testing_cli::CliResult;
using nfoc::testing_cli::ExpectInputError;
using nfoc::testing_cli::ReadAll;

class Cli : public nfoc::testing_cli::CliTest {
 protected:
  fs::path Write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
};

bool AllFinite(const json& j) {
  if (j.is_number()) return std::isfinite(j.get<double>());
  if (j.is_array())
    return std::all_of(j.begin(), j.end(), [](const json& e) { return AllFinite(e); });
  return false;
}

// Paper rows, printed to 3 decimals: |k - printed| <= 5e-4 is "equal to the printed digits".
constexpr double kPrintedTol = 5e-4;
using Row = std::array<double, 5>;

void ExpectGainRows(const json& K, const Row& expected) {
  ASSERT_TRUE(K.is_array());
  ASSERT_EQ(K.size(), 2u);
  for (const json& row : K) {
    ASSERT_TRUE(row.is_array());
    ASSERT_EQ(row.size(), 5u);
    for (size_t j = 0; j < 5; ++j) {
      ASSERT_TRUE(row[j].is_number());
      EXPECT_NEAR(row[j].get<double>(), expected[j], kPrintedTol) << "column " << j;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Help.

TEST_F(Cli, HelpOnEverySubcommandExitsZero) {
  for (const std::string sub : {"gains", "simulate", "care"}) {
    const Result r = Run({sub, "--help"});
    EXPECT_EQ(r.code, 0) << sub << ": " << r.err;
    EXPECT_NE(r.out.find(sub == "care" ? "--input" : "--controller"), std::string::npos) << sub;
  }
  const Result top = Run({"--help"});
  EXPECT_EQ(top.code, 0);
  EXPECT_NE(top.out.find("simulate"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// gains: the paper's numbers through the command line.

// The package's version and the commit the binary was built from: a commit of this repository
// (not necessarily its HEAD, which may have moved since the build), "+dirty" when the build had
// uncommitted changes, "unknown" only outside a git checkout.
TEST_F(Cli, VersionIsThePackagesVersionAndTheCommitItWasBuiltFrom) {
  const Result r = Run({"--version"});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string head = std::string("nfoc ") + nfoc::kVersion + " (commit ", tail = ")\n";
  ASSERT_EQ(r.out.rfind(head, 0), 0u) << r.out;
  ASSERT_GT(r.out.size(), head.size() + tail.size()) << r.out;
  ASSERT_EQ(r.out.substr(r.out.size() - tail.size()), tail) << r.out;
  std::string commit = r.out.substr(head.size(), r.out.size() - head.size() - tail.size());
  const std::string git = "git -C " + nfoc::testing_cli::ShellQuote(NFOC_SOURCE_DIR);
  if (commit == "unknown") {
    EXPECT_NE(std::system((git + " rev-parse HEAD >/dev/null 2>&1").c_str()), 0)
        << "the source tree is a git checkout, but the binary does not know its commit";
    return;
  }
  if (commit.size() > 6 && commit.ends_with("+dirty")) commit.resize(commit.size() - 6);
  ASSERT_GE(commit.size(), 7u) << r.out;
  EXPECT_EQ(commit.find_first_not_of("0123456789abcdef"), std::string::npos) << r.out;
  EXPECT_EQ(std::system((git + " cat-file -e " + commit + "^{commit} 2>/dev/null").c_str()), 0)
      << commit << " is not a commit of " << NFOC_SOURCE_DIR;
}

TEST_F(Cli, GainsLocJsonIsThePapersKl) {
  const Result r = Run({"gains", "--controller", "loc", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.contains("K"));
  ExpectGainRows(j["K"], {-1.391, -1.449, -59.848, -7.168, -0.5});
}

TEST_F(Cli, GainsNfocJsonReproducesTable41) {
  const std::array<Row, 6> table = {{
      {-1.391, -1.449, -59.848, -7.168, -0.5},
      {-1.391, -1.449, -59.852, -7.169, -0.5},
      {-1.391, -1.449, -59.867, -7.171, -0.5},
      {-1.391, -1.449, -59.891, -7.175, -0.5},
      {-1.391, -1.449, -59.925, -7.180, -0.5},
      {-1.391, -1.449, -59.968, -7.187, -0.5},
  }};
  for (int deg = 0; deg <= 5; ++deg) {
    SCOPED_TRACE("x3 = " + std::to_string(deg) + " deg");
    const Result r =
        Run({"gains", "--controller", "nfoc", "--pitch", std::to_string(deg), "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    ExpectGainRows(json::parse(r.out).at("K"), table[static_cast<size_t>(deg)]);
  }
}

TEST_F(Cli, GainsTextPrintsTheRoundedRows) {
  const Result r = Run({"gains", "--controller", "nfoc", "--pitch", "5"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("[-1.391, -1.449, -59.968, -7.187, -0.500]"), std::string::npos) << r.out;
}

// ---------------------------------------------------------------------------------------------
// simulate: JSON summary and CSV.

TEST_F(Cli, SimulateJsonHasTheSummaryKeys) {
  const Result r = Run({"simulate", "--controller", "loc", "--pitch", "5", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.at("stable").is_boolean());
  EXPECT_TRUE(j["stable"].get<bool>());  // 5 deg is well inside LOC's region (Section 4.2)
  for (const char* key : {"peak_voltage_V", "peak_pitch_rate_deg_s", "settling_time_s"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    EXPECT_TRUE(AllFinite(j[key])) << key << " = " << j[key];
  }
  EXPECT_GT(j["peak_voltage_V"].get<double>(), 0.0);
  ASSERT_TRUE(j.contains("final_state"));
  EXPECT_EQ(j["final_state"].size(), 5u);
  EXPECT_TRUE(AllFinite(j["final_state"]));
  EXPECT_FALSE(j.contains("reason"));  // it ran to the end
}

TEST_F(Cli, SimulateThatStopsEarlySaysWhyAndExitsOne) {
  // 89 deg is far outside what either controller recovers from: the run is cut at |psi| = 135.
  const Result r = Run({"simulate", "--controller", "loc", "--pitch", "89", "--json"});
  EXPECT_EQ(r.code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_FALSE(j.at("stable").get<bool>());
  ASSERT_TRUE(j.contains("reason"));
  EXPECT_NE(j["reason"].get<std::string>().find("psi"), std::string::npos) << j["reason"];
  EXPECT_TRUE(j.at("settling_time_s").is_null());  // never a NaN standing in for "none"
}

struct CsvTable {
  std::string header;
  std::vector<std::vector<double>> rows;
  bool all_finite = true;
  bool all_eight = true;
};

CsvTable ParseCsv(const std::string& text) {
  CsvTable t;
  std::istringstream in(text);
  std::getline(in, t.header);
  for (std::string line; std::getline(in, line);) {
    std::vector<double> row;
    std::istringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || *end != '\0' || !std::isfinite(v)) t.all_finite = false;
      row.push_back(v);
    }
    t.all_eight = t.all_eight && row.size() == 8;
    t.rows.push_back(std::move(row));
  }
  return t;
}

TEST_F(Cli, SimulateCsvWithDefaultsHasOneRowPerStep) {
  const fs::path csv = dir_ / "run.csv";
  const Result r = Run({"simulate", "--controller", "nfoc", "--pitch", "5", "--csv", csv.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const CsvTable t = ParseCsv(ReadAll(csv));
  EXPECT_EQ(t.header, "t,theta,theta_dot,psi,psi_dot,theta_int,v1,v2");
  // Defaults dt = 0.001 s, duration = 10 s: samples t = 0, dt, ..., 10.
  EXPECT_EQ(t.rows.size(), 10001u);
  EXPECT_TRUE(t.all_eight);
  EXPECT_TRUE(t.all_finite);
  ASSERT_FALSE(t.rows.empty());
  // Row 0 is the initial state in SI: psi = 5 deg in rad (printed to 10 significant digits).
  EXPECT_NEAR(t.rows.front()[3], 5.0 * M_PI / 180.0, 1e-9);
  EXPECT_NEAR(t.rows.back()[0], 10.0, 1e-6);  // t printed to 6 decimals
}

TEST_F(Cli, SimulateSaturatedJsonCountsPrecisionAndCsvHasX6AndW) {
  // 48 V, Q_c printed, from 55 deg at the coarsest RK4 step: x6 winds up to about 5e17, where
  // double cannot certify the updates and MPFR does.
  const fs::path csv = dir_ / "sat.csv";
  const Result r = Run({"simulate", "--controller", "nfoc", "--saturation", "48", "--pitch", "55",
                        "--dt", "2.5e-4", "--duration", "2", "--json", "--csv", csv.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.contains("precision")) << r.out;
  EXPECT_GT(j["precision"]["double"].get<long>(), 0);
  EXPECT_GT(j["precision"]["max_bits"].get<int>(), 53);
  EXPECT_FALSE(j["precision"]["multiprecision"].empty());
  ASSERT_TRUE(j.contains("peak_abs_x6"));
  EXPECT_GT(j["peak_abs_x6"].get<double>(), 1e10);
  const std::string text = ReadAll(csv);
  EXPECT_EQ(text.substr(0, text.find('\n')), "t,theta,theta_dot,psi,psi_dot,theta_int,v1,v2,x6,w");
}

// The sweeps' summaries total the precision counts of their runs, with the largest |x6|: the
// same fields as one run's, over every run the sweep made.
void ExpectWindupNumerics(const nlohmann::json& j, const std::string& what) {
  ASSERT_TRUE(j.contains("precision")) << what << ": " << j.dump();
  EXPECT_GT(j["precision"]["double"].get<long>(), 0) << what;
  EXPECT_GT(j["precision"]["max_bits"].get<int>(), 53) << what;
  long mp = 0;
  for (const auto& [bits, count] : j["precision"]["multiprecision"].items()) {
    EXPECT_LE(std::stoi(bits), j["precision"]["max_bits"].get<int>()) << what;
    mp += count.get<long>();
  }
  EXPECT_GT(mp, 0) << what;
  ASSERT_TRUE(j.contains("peak_abs_x6")) << what;
  EXPECT_GT(j["peak_abs_x6"].get<double>(), 1e10) << what;
}

TEST_F(Cli, SweepSummariesTotalThePrecisionAndPeakX6OfTheirRuns) {
  // 48 V, printed Q_c, from 52.5-55 deg at the coarsest RK4 step, runs cut at 0.3 s: each one
  // passes through the windup (x6 about 1e17 at 55 deg), where MPFR certifies the updates.
  const Result range = Run({"range", "--controller", "nfoc", "--saturation", "48", "--dt", "2.5e-4",
                            "--duration", "0.3", "--lo", "52.5", "--hi", "55", "--resolution",
                            "2.5", "--scan-step", "2.5", "--json"});
  ASSERT_EQ(range.code, 0) << range.err;
  ExpectWindupNumerics(nlohmann::json::parse(range.out), "range");
  const Result basin = Run({"basin", "--controller", "nfoc", "--saturation", "48", "--dt", "2.5e-4",
                            "--duration", "0.3", "--pitch-range", "52.5:55:2", "--pitch-rate-range",
                            "0:10:2", "--out", (dir_ / "basin").string(), "--json"});
  ASSERT_EQ(basin.code, 0) << basin.err;
  ExpectWindupNumerics(nlohmann::json::parse(basin.out), "basin");
  const Result mc =
      Run({"montecarlo", "--controller", "nfoc", "--saturation", "48", "--dt", "2.5e-4",
           "--duration", "0.3", "--pitch", "55", "--runs", "2", "--no-search", "--json"});
  ASSERT_EQ(mc.code, 0) << mc.err;
  ExpectWindupNumerics(nlohmann::json::parse(mc.out), "montecarlo");
  // LOC has no Riccati updates to count and, unsaturated, no x6.
  const Result loc =
      Run({"range", "--controller", "loc", "--dt", "1e-3", "--duration", "0.3", "--lo", "10",
           "--hi", "12.5", "--resolution", "2.5", "--scan-step", "2.5", "--json"});
  ASSERT_EQ(loc.code, 0) << loc.err;
  const nlohmann::json lj = nlohmann::json::parse(loc.out);
  EXPECT_FALSE(lj.contains("precision"));
  EXPECT_FALSE(lj.contains("peak_abs_x6"));
}

TEST_F(Cli, RangeProgressLogsEachRunToStderr) {
  const std::vector<std::string> args = {
      "range", "--controller", "loc", "--dt",         "1e-3", "--duration",  "0.3", "--lo",
      "10",    "--hi",         "20",  "--resolution", "2.5",  "--scan-step", "5",   "--json"};
  const Result quiet = Run(args);
  std::vector<std::string> with = args;
  with.push_back("--progress");
  const Result loud = Run(with);
  ASSERT_EQ(loud.code, 0) << loud.err;
  EXPECT_EQ(loud.out, quiet.out);  // the result itself is unchanged
  const nlohmann::json j = nlohmann::json::parse(loud.out);
  std::size_t probes = 0;
  for (const auto& step : j.at("steps")) probes += step.at("runs").get<std::size_t>();
  std::istringstream lines(loud.err);
  std::size_t logged = 0;
  for (std::string line; std::getline(lines, line);) {
    EXPECT_EQ(line.rfind("range: dt = 0.001 s, ", 0), 0u) << line;
    ++logged;
  }
  EXPECT_EQ(logged, probes);
  EXPECT_GT(probes, 0u);
  // Each rung lists its runs as the log gave them: one per run, the stable ones below the answer.
  EXPECT_EQ(j.at("lo_deg"), 10.0);
  EXPECT_EQ(j.at("hi_deg"), 20.0);
  EXPECT_TRUE(j.at("hint_deg").is_null());
  EXPECT_FALSE(j.contains("precision_cap_bits"));  // LOC has no multiprecision path
  for (const auto& step : j.at("steps")) {
    ASSERT_EQ(step.at("probes").size(), step.at("runs").get<std::size_t>());
    for (const auto& p : step.at("probes")) {
      const double pitch = p.at("pitch_deg").get<double>();
      const std::string verdict = p.at("verdict").get<std::string>();
      EXPECT_NE(loud.err.find(" deg: " + verdict), std::string::npos) << verdict;
      EXPECT_EQ(p.at("stable").get<bool>(), verdict.rfind("stable", 0) == 0) << verdict;
      if (!step.at("last_stable_deg").is_null() && step.at("stable_above_failure_deg").empty() &&
          p.at("stable").get<bool>()) {
        EXPECT_LE(pitch, step.at("last_stable_deg").get<double>() + 1e-9);
      }
    }
  }
}

TEST_F(Cli, RangeAscendingGivesTheBisectionsAnswer) {
  const std::vector<std::string> args = {
      "range", "--controller", "loc",  "--dt", "1e-3",         "--duration", "3",
      "--lo",  "60",           "--hi", "70",   "--resolution", "0.5",        "--json"};
  const Result bisected = Run(args);
  std::vector<std::string> up = args;
  up.push_back("--ascend");
  const Result ascended = Run(up);
  ASSERT_EQ(bisected.code, 0) << bisected.err;
  ASSERT_EQ(ascended.code, 0) << ascended.err;
  const nlohmann::json b = nlohmann::json::parse(bisected.out);
  const nlohmann::json a = nlohmann::json::parse(ascended.out);
  ASSERT_FALSE(b.at("last_stable_deg").is_null());
  EXPECT_EQ(a.at("last_stable_deg"), b.at("last_stable_deg"));
  EXPECT_EQ(a.at("first_unstable_deg"), b.at("first_unstable_deg"));
  std::vector<std::string> hinted = up;
  hinted.insert(hinted.end(), {"--hint", "65"});
  ExpectInputError(Run(hinted), "--hint");
}

TEST_F(Cli, SimulateCsvFollowsDtAndDuration) {
  const fs::path csv = dir_ / "coarse.csv";
  const Result r = Run({"simulate", "--controller", "loc", "--pitch", "3", "--dt", "0.01",
                        "--duration", "2", "--csv", csv.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const CsvTable t = ParseCsv(ReadAll(csv));
  ASSERT_EQ(t.rows.size(), 201u);  // 2 / 0.01 + 1
  EXPECT_TRUE(t.all_finite);
  for (size_t k = 0; k < t.rows.size(); ++k)
    ASSERT_NEAR(t.rows[k][0], 0.01 * static_cast<double>(k), 1e-6) << "row " << k;
}

TEST_F(Cli, SimulateAdaptiveIntegratorRuns) {
  const Result r = Run({"simulate", "--controller", "nfoc", "--pitch", "5", "--integrator",
                        "adaptive", "--duration", "2", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(AllFinite(json::parse(r.out).at("final_state")));
}

TEST_F(Cli, UnwritableCsvPathIsOneLineExitTwo) {
  const fs::path csv = dir_ / "no_such_dir" / "run.csv";
  ExpectInputError(Run({"simulate", "--pitch", "5", "--duration", "0.1", "--csv", csv.string()}),
                   "--csv");
  EXPECT_FALSE(fs::exists(csv));
}

// ---------------------------------------------------------------------------------------------
// care.

constexpr const char* kDoubleIntegrator =
    R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})";

TEST_F(Cli, CareDoubleIntegratorJson) {
  const fs::path in = Write("di.json", kDoubleIntegrator);
  const Result r = Run({"care", "--input", in.string(), "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  for (const char* key : {"P", "K", "residual", "status"}) ASSERT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["status"], "success");
  // Closed form P = [[sqrt3, 1], [1, sqrt3]], K = [1, sqrt3]. A well-conditioned 2 x 2: the
  // Schur method is accurate to a few eps, so 1e-12 leaves room and still catches a wrong root.
  const double s3 = std::sqrt(3.0);
  ASSERT_EQ(j["P"].size(), 2u);
  EXPECT_NEAR(j["P"][0][0].get<double>(), s3, 1e-12);
  EXPECT_NEAR(j["P"][0][1].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["P"][1][0].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["P"][1][1].get<double>(), s3, 1e-12);
  EXPECT_NEAR(j["K"][0][0].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["K"][0][1].get<double>(), s3, 1e-12);
  EXPECT_LT(j["residual"].get<double>(), 1e-12);
}

TEST_F(Cli, CareDoubleIntegratorText) {
  const fs::path in = Write("di.json", kDoubleIntegrator);
  const Result r = Run({"care", "--input", in.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("1.73205080756887"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("residual"), std::string::npos);
}

TEST_F(Cli, CareUnstabilisableIsExitOneWithStatus) {
  // x2' = x2 is unstable and B does not reach it.
  const fs::path in =
      Write("unstab.json",
            R"({"A": [[1, 0], [0, 1]], "B": [[1], [0]], "Q": [[1, 0], [0, 1]], "R": [[1]]})");
  const Result r = Run({"care", "--input", in.string(), "--json"});
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(json::parse(r.out).at("status"), "not_stabilisable");
  EXPECT_NE(r.err.find("stabilisable"), std::string::npos) << r.err;
  const Result text = Run({"care", "--input", in.string()});
  EXPECT_EQ(text.code, 1);
  EXPECT_EQ(std::count(text.err.begin(), text.err.end(), '\n'), 1) << text.err;
}

// An indefinite Q is accepted whenever a stabilising solution exists (as SLICOT and icare do):
// x' = x + u, q = -0.5 has p = 1 + sqrt(0.5). With q = -2 there is none (Hamiltonian eigenvalues
// +-i): exit 1 with the status, not exit 2.
TEST_F(Cli, CareIndefiniteQ) {
  const Result ok =
      Run({"care", "--input",
           Write("q.json", R"({"A": [[1]], "B": [[1]], "Q": [[-0.5]], "R": [[1]]})").string(),
           "--json"});
  ASSERT_EQ(ok.code, 0) << ok.err;
  // A perfectly conditioned scalar: 1e-14 is a few tens of ulps.
  EXPECT_NEAR(json::parse(ok.out).at("P")[0][0].get<double>(), 1 + std::sqrt(0.5), 1e-14);
  const Result none =
      Run({"care", "--input",
           Write("none.json", R"({"A": [[1]], "B": [[1]], "Q": [[-2]], "R": [[1]]})").string(),
           "--json"});
  EXPECT_EQ(none.code, 1) << none.err;
  EXPECT_EQ(json::parse(none.out).at("status"), "imaginary_axis_eigenvalues");
}

// The text output prints P and K to round-trip precision: the numbers a user copies are the P
// whose residual is reported.
TEST_F(Cli, CareTextPrintsTheReturnedP) {
  const Result r =
      Run({"care", "--input",
           Write("s.json", R"({"A": [[1]], "B": [[1]], "Q": [[1e-7]], "R": [[1e5]]})").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const Result j =
      Run({"care", "--input",
           Write("s2.json", R"({"A": [[1]], "B": [[1]], "Q": [[1e-7]], "R": [[1e5]]})").string(),
           "--json"});
  ASSERT_EQ(j.code, 0) << j.err;
  const double p = json::parse(j.out).at("P")[0][0].get<double>();
  const std::string::size_type at = r.out.find('[');
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_EQ(std::stod(r.out.substr(at + 1)), p) << r.out;
}

// A failed solve's JSON holds no closed loop: null like P and K, never uninitialised numbers
// (which print as denormals such as 6.9e-310). One problem with no stabilising solution
// because (A, B) is not stabilisable, one because the Hamiltonian has eigenvalues on the
// imaginary axis (x'' = -x, Q = 0), each by both methods.
TEST_F(Cli, CareFailureJsonHasNoClosedLoop) {
  const fs::path unstab =
      Write("unstab.json",
            R"({"A": [[1, 0], [0, -1]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})");
  const fs::path axis =
      Write("axis.json",
            R"({"A": [[0, 1], [-1, 0]], "B": [[0], [1]], "Q": [[0, 0], [0, 0]], "R": [[1]]})");
  for (const fs::path& in : {unstab, axis}) {
    for (const std::string method : {"hamiltonian-schur", "slicot-sb02od"}) {
      const std::string where = in.filename().string() + " " + method;
      const Result r = Run({"care", "--input", in.string(), "--method", method, "--json"});
      EXPECT_EQ(r.code, 1) << where << ": " << r.err;
      const json j = json::parse(r.out);
      EXPECT_NE(j.at("status"), "success") << where;
      EXPECT_TRUE(j.at("closed_loop_eigenvalues").is_null()) << where << ": " << j.dump();
      EXPECT_TRUE(j.at("P").is_null()) << where;
      EXPECT_TRUE(j.at("K").is_null()) << where;
      // No number anywhere in the output is a denormal: what uninitialised doubles look like.
      for (const auto& item : j.items()) {
        if (item.value().is_number_float()) {
          EXPECT_NE(std::fpclassify(item.value().get<double>()), FP_SUBNORMAL)
              << where << ": " << item.key() << " = " << item.value();
        }
      }
    }
  }
  // A success still lists them: two for the double integrator, both with Re < 0.
  const Result ok =
      Run({"care", "--input", Write("di.json", kDoubleIntegrator).string(), "--json"});
  ASSERT_EQ(ok.code, 0) << ok.err;
  const json eig = json::parse(ok.out).at("closed_loop_eigenvalues");
  ASSERT_EQ(eig.size(), 2u) << eig.dump();
  for (const auto& e : eig) EXPECT_LT(e[0].get<double>(), 0.0) << eig.dump();
}

// Starts at the edge of the stability criterion's +-135 deg are legitimate: a run from 135 deg
// is judged (LOC does not recover: exit 1 with a verdict, not exit 2), and a range search ending at
// 135 deg runs, including a grid whose last point lo + i res rounds an ulp past 135 (lo 0.3,
// resolution 0.1).
TEST_F(Cli, StartsAtTheCriterionEdgeAreRun) {
  for (const std::string pitch : {"135", "-135"}) {
    const Result r =
        Run({"simulate", "--controller", "loc", "--pitch", pitch, "--duration", "0.1", "--json"});
    EXPECT_EQ(r.code, 1) << pitch << ": " << r.err;
    const json j = json::parse(r.out);
    EXPECT_EQ(j.at("pitch_deg").get<double>(), std::stod(pitch));
    EXPECT_FALSE(j.at("stable").get<bool>());
  }
  const Result range =
      Run({"range", "--controller", "loc", "--dt", "1e-3", "--duration", "0.3", "--lo", "0.3",
           "--hi", "135", "--resolution", "0.1", "--scan-step", "15", "--json"});
  // Exit 2 (a refused start) if any probe's pitch lay past --hi.
  EXPECT_EQ(range.code, 0) << range.err;
}

// ---------------------------------------------------------------------------------------------
// Bad input: one test per kind. {cfg} is replaced by a TOML file holding `toml`, {json} by a
// JSON file holding `json_text`, {dir} by the test's temporary directory.

struct BadInput {
  const char* name;
  std::vector<std::string> args;
  const char* field;  // must appear in the one stderr line
  const char* toml = "";
  const char* json_text = "";
};

const std::vector<BadInput>& BadInputs() {
  static const std::vector<BadInput> cases = {
      // TOML file.
      {"TomlSyntax", {"gains", "--config", "{cfg}"}, "cfg.toml", "[robot\nM = 1\n"},
      {"TomlUnreadable", {"gains", "--config", "{dir}/missing.toml"}, "config"},
      {"TomlIsADirectory", {"gains", "--config", "{dir}"}, "config"},
      {"TomlUnknownTable", {"gains", "--config", "{cfg}"}, "motor", "[motor]\nKt = 1\n"},
      {"TomlUnknownRobotKey", {"gains", "--config", "{cfg}"}, "robot.mass", "[robot]\nmass = 1\n"},
      {"TomlUnknownWeightsKey", {"gains", "--config", "{cfg}"}, "weights.S", "[weights]\nS = 1\n"},
      {"TomlWrongType", {"gains", "--config", "{cfg}"}, "robot.M", "[robot]\nM = \"heavy\"\n"},
      {"TomlArrayForScalar", {"gains", "--config", "{cfg}"}, "robot.H", "[robot]\nH = [0.2]\n"},
      {"TomlNan", {"gains", "--config", "{cfg}"}, "robot.M", "[robot]\nM = nan\n"},
      {"TomlInf", {"gains", "--config", "{cfg}"}, "robot.Rm", "[robot]\nRm = inf\n"},
      {"TomlNegativeMass", {"gains", "--config", "{cfg}"}, "robot.m", "[robot]\nm = -0.05\n"},
      {"TomlZeroRadius", {"gains", "--config", "{cfg}"}, "robot.R", "[robot]\nR = 0\n"},
      {"TomlRZero", {"gains", "--config", "{cfg}"}, "weights.R[1]", "[weights]\nR = [10, 0]\n"},
      {"TomlRNegative", {"gains", "--config", "{cfg}"}, "weights.R[0]", "[weights]\nR = [-1, 1]\n"},
      {"TomlQNegative",
       {"gains", "--config", "{cfg}"},
       "weights.Q[2]",
       "[weights]\nQ = [20, 1, -1, 1, 5]\n"},
      {"TomlQNan",
       {"gains", "--config", "{cfg}"},
       "weights.Q[4]",
       "[weights]\nQ = [20, 1, 1, 1, nan]\n"},
      {"TomlQWrongLength",
       {"gains", "--config", "{cfg}"},
       "weights.Q",
       "[weights]\nQ = [1, 2, 3]\n"},
      {"TomlRWrongLength",
       {"gains", "--config", "{cfg}"},
       "weights.R",
       "[weights]\nR = [1, 2, 3]\n"},
      {"TomlQNotArray", {"gains", "--config", "{cfg}"}, "weights.Q", "[weights]\nQ = 5\n"},
      {"TomlConfigOnSimulate",
       {"simulate", "--pitch", "5", "--config", "{cfg}"},
       "robot.M",
       "[robot]\nM = nan\n"},
      // A key holding a newline must not split the error over two lines.
      {"TomlKeyWithNewline", {"gains", "--config", "{cfg}"}, "robot.a", "[robot]\n\"a\\nb\" = 1\n"},
      {"ConfigEmptyPath", {"gains", "--config", ""}, "--config"},
      // Flags.
      {"DtZero", {"simulate", "--pitch", "5", "--dt", "0"}, "--dt"},
      {"DtNegative", {"simulate", "--pitch", "5", "--dt", "-0.001"}, "--dt"},
      {"DurationNegative", {"simulate", "--pitch", "5", "--duration", "-1"}, "--duration"},
      {"PitchNotANumber", {"gains", "--pitch", "abc"}, "--pitch"},
      {"PitchEmpty", {"gains", "--pitch", ""}, "--pitch"},
      {"PitchTrailingJunk", {"simulate", "--pitch", "5deg"}, "--pitch"},
      {"PitchNan", {"simulate", "--pitch", "nan"}, "--pitch"},
      {"PitchOverflow", {"gains", "--pitch", "1e400"}, "--pitch"},
      // Outside the stability criterion's +-135 deg: failed before it starts (and 1e308 would
      // print a 309-digit peak).
      {"PitchHuge", {"simulate", "--pitch", "1e308"}, "--pitch"},
      {"PitchBeyondCriterion", {"simulate", "--controller", "loc", "--pitch", "135.5"}, "--pitch"},
      {"PitchBeyondCriterionNegative", {"simulate", "--pitch", "-136"}, "--pitch"},
      {"MonteCarloPitchBeyondCriterion", {"montecarlo", "--pitch", "140"}, "--pitch"},
      {"MonteCarloHiBeyondCriterion", {"montecarlo", "--pitch", "10", "--hi", "150"}, "--hi"},
      {"RangeHiBeyondCriterion", {"range", "--controller", "loc", "--hi", "180"}, "--hi"},
      {"RangeLoBeyondCriterion", {"range", "--controller", "loc", "--lo", "-140"}, "--lo"},
      {"RangeHintOutsideLoHi", {"range", "--controller", "loc", "--hint", "95"}, "--hint"},
      {"BasinPitchRangeBeyondCriterion",
       {"basin", "--pitch-range", "-150:0:5", "--out", "{dir}/basin"},
       "--pitch-range"},
      {"CtrbTrajectoryPitchBeyondCriterion",
       {"ctrb", "--trajectory-pitch", "1e308", "--out", "{dir}/ctrb"},
       "--trajectory-pitch"},
      {"PitchRateNotANumber", {"gains", "--pitch-rate", "fast"}, "--pitch-rate"},
      {"DtNotANumber", {"simulate", "--pitch", "5", "--dt", "1ms"}, "--dt"},
      {"ReferenceNotANumber", {"simulate", "--pitch", "5", "--reference", "x"}, "--reference"},
      {"PitchMissingOnSimulate", {"simulate", "--controller", "loc"}, "--pitch"},
      {"PitchMissingValue", {"gains", "--pitch"}, "--pitch"},
      {"UnknownController", {"gains", "--controller", "pid"}, "--controller"},
      {"UnknownControllerOnSimulate",
       {"simulate", "--pitch", "5", "--controller", "pid"},
       "--controller"},
      {"UnknownParams", {"gains", "--params", "segway"}, "--params"},
      {"UnknownIntegrator", {"simulate", "--pitch", "5", "--integrator", "euler"}, "--integrator"},
      {"UnknownHold", {"simulate", "--pitch", "5", "--hold", "gain"}, "--hold"},
      {"RateHoldWithAdaptive",
       {"simulate", "--pitch", "5", "--hold", "rate", "--integrator", "adaptive"},
       "--hold"},
      {"RangeRateHoldWithPeriod",
       {"range", "--controller", "loc", "--hold", "rate", "--period", "0.004", "--dt", "1e-3"},
       "--hold"},
      {"CsvEmptyPath", {"simulate", "--pitch", "5", "--csv", ""}, "--csv"},
      {"UnknownFlag", {"gains", "--gain", "1"}, "--gain"},
      {"UnknownCommand", {"frobnicate"}, "frobnicate"},
      {"CareMissingInput", {"care"}, "--input"},
      {"CareEmptyInput", {"care", "--input", ""}, "--input"},
      {"CareUnknownMethod", {"care", "--input", "{json}", "--method", "newton"}, "--method"},
      // CARE JSON.
      {"CareUnreadable", {"care", "--input", "{dir}/missing.json"}, "input"},
      {"CareMalformed", {"care", "--input", "{json}"}, "in.json", "", R"({"A": [[0, 1], [0, 0])"},
      {"CareNotAnObject", {"care", "--input", "{json}"}, "in.json", "", "[1, 2]"},
      {"CareRagged",
       {"care", "--input", "{json}"},
       "A[1]",
       "",
       R"({"A": [[0, 1], [0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})"},
      {"CareNonSquareA",
       {"care", "--input", "{json}"},
       "A",
       "",
       R"({"A": [[0, 1, 2], [0, 0, 3]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})"},
      {"CareBRowsMismatch",
       {"care", "--input", "{json}"},
       "B",
       "",
       R"({"A": [[0, 1], [0, 0]], "B": [[0]], "Q": [[1, 0], [0, 1]], "R": [[1]]})"},
      {"CareMissingKey",
       {"care", "--input", "{json}"},
       "R",
       "",
       R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]]})"},
      {"CareUnknownKey",
       {"care", "--input", "{json}"},
       "S",
       "",
       R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]], "S": 1})"},
      {"CareRepeatedKey",
       {"care", "--input", "{json}"},
       "A",
       "",
       R"({"A": [[0, 1], [0, 0]], "A": [[1, 0], [0, 1]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})"},
      {"CareNonNumber",
       {"care", "--input", "{json}"},
       "B[1][0]",
       "",
       R"({"A": [[0, 1], [0, 0]], "B": [[0], ["1"]], "Q": [[1, 0], [0, 1]], "R": [[1]]})"},
      {"CareHugeNumber",
       {"care", "--input", "{json}"},
       "A[0][1]",
       "",
       R"({"A": [[0, 1e400], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[1]]})"},
      {"CareRNotPositiveDefinite",
       {"care", "--input", "{json}"},
       "R",
       "",
       R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 0], [0, 1]], "R": [[0]]})"},
      // Singular, though Cholesky passes by one rounding: bad input (exit 2), not a solve that
      // ends "inaccurate" (exit 1).
      {"CareRSingular",
       {"care", "--input", "{json}", "--json"},
       "R: is singular to working precision",
       "",
       R"({"A": [[1, 0], [0, 1]], "B": [[1, 0], [0, 1]], "Q": [[1, 0], [0, 1]], "R": [[2, 2], [2, 2]]})"},
      {"CareRSingularSlicot",
       {"care", "--input", "{json}", "--method", "slicot-sb02od"},
       "R: is singular to working precision",
       "",
       R"({"A": [[1, 0], [0, 1]], "B": [[1, 0], [0, 1]], "Q": [[1, 0], [0, 1]], "R": [[2, 2], [2, 2]]})"},
      {"PrecisionWord",
       {"simulate", "--pitch", "10", "--saturation", "48", "--precision", "quad"},
       "--precision"},
      {"PrecisionTooFewBits",
       {"simulate", "--pitch", "10", "--saturation", "48", "--precision", "32"},
       "--precision"},
      {"PrecisionFraction", {"range", "--saturation", "48", "--precision", "256.5"}, "--precision"},
      {"MaxPrecisionBelowStart",
       {"simulate", "--pitch", "10", "--saturation", "48", "--max-precision", "100"},
       "--max-precision"},
      // Issue 20: the SDC family, Q(x) and the search.
      {"SdcAlphaAboveOne", {"simulate", "--pitch", "5", "--sdc", "alpha:1.5"}, "--sdc"},
      {"SdcAlphaNegative", {"range", "--sdc", "alpha:-0.1"}, "--sdc"},
      {"SdcUnknownName", {"basin", "--sdc", "diagonal", "--out", "{dir}"}, "--sdc"},
      {"SdcOnLoc", {"simulate", "--pitch", "5", "--controller", "loc", "--sdc", "pitch"}, "--sdc"},
      {"SdcOnGains", {"gains", "--sdc", "alpha:x"}, "--sdc"},
      {"SdcOnCtrb", {"ctrb", "--sdc", "alpha:2", "--out", "{dir}"}, "--sdc"},
      {"QScheduleBelowRange", {"montecarlo", "--pitch", "5", "--q-schedule", "-1"}, "--q-schedule"},
      {"QScheduleNotNumbers", {"simulate", "--pitch", "5", "--q-schedule", "1,x"}, "--q-schedule"},
      {"SdcSearchAlpha", {"sdc", "--alphas", "0,1.2"}, "--alphas"},
      {"SdcSearchLimit", {"sdc", "--limits", "none,-3"}, "--limits"},
      {"SdcSearchQSchedule", {"sdc", "--q-schedules", "0,nan"}, "--q-schedules"},
      {"SdcSearchHi", {"sdc", "--hi", "170"}, "--hi"},
      {"SdcSearchQc", {"sdc", "--qc", "both"}, "--qc"},
      {"CareQNotSymmetric",
       {"care", "--input", "{json}"},
       "Q",
       "",
       R"({"A": [[0, 1], [0, 0]], "B": [[0], [1]], "Q": [[1, 2], [0, 1]], "R": [[1]]})"},
  };
  return cases;
}

class CliBadInput : public Cli, public ::testing::WithParamInterface<BadInput> {};

std::string Substitute(std::string s, const std::string& key, const std::string& value) {
  for (auto pos = s.find(key); pos != std::string::npos; pos = s.find(key, pos + value.size()))
    s.replace(pos, key.size(), value);
  return s;
}

TEST_P(CliBadInput, IsOneLineNamingTheFieldWithExitTwo) {
  const BadInput& c = GetParam();
  const fs::path cfg = Write("cfg.toml", c.toml);
  const fs::path in = Write("in.json", *c.json_text ? c.json_text : kDoubleIntegrator);
  std::vector<std::string> args;
  for (std::string a : c.args) {
    a = Substitute(a, "{cfg}", cfg.string());
    a = Substitute(a, "{json}", in.string());
    args.push_back(Substitute(a, "{dir}", dir_.string()));
  }
  ExpectInputError(Run(args), c.field);
}

INSTANTIATE_TEST_SUITE_P(Kinds, CliBadInput, ::testing::ValuesIn(BadInputs()),
                         [](const ::testing::TestParamInfo<BadInput>& info) {
                           return std::string(info.param.name);
                         });

// ---------------------------------------------------------------------------------------------
// No stabilising design: exit 1 with the cause, not a crash and not exit 2.

TEST_F(Cli, DeadMotorGainsIsExitOneNamingTheCause) {
  const fs::path cfg = Write("dead.toml", "[robot]\nKt = 0\n");  // no actuation at all
  for (const std::string controller : {"loc", "nfoc"}) {
    const Result r = Run({"gains", "--controller", controller, "--config", cfg.string()});
    EXPECT_EQ(r.code, 1) << controller << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("not stabilisable"), std::string::npos) << r.err;
    EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
  }
}

TEST_F(Cli, DeadMotorSimulateJsonSaysWhy) {
  const fs::path cfg = Write("dead.toml", "[robot]\nKt = 0\n");
  const Result r = Run({"simulate", "--pitch", "5", "--config", cfg.string(), "--json"});
  EXPECT_EQ(r.code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_FALSE(j.at("stable").get<bool>());
  EXPECT_NE(j.at("reason").get<std::string>().find("stabilisable"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// A config changes the answer (it is read, not just validated).

TEST_F(Cli, ConfigOverridesChangeTheGain) {
  const fs::path same = Write("same.toml", "[robot]\nM = 0.64\n[weights]\nR = [10, 10]\n");
  const fs::path heavier = Write("heavy.toml", "[robot]\nM = 0.76\nH = 0.26\n");
  const auto K = [&](const fs::path& cfg) {
    const Result r = Run({"gains", "--controller", "loc", "--json", "--config", cfg.string()});
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out).at("K");
  };
  ExpectGainRows(K(same), {-1.391, -1.449, -59.848, -7.168, -0.5});
  // The Section 4.3 body (M + 0.12 kg, H + 5 cm) needs a visibly larger pitch gain.
  EXPECT_LT(K(heavier)[0][2].get<double>(), -59.848 - 1.0);
}

}  // namespace
