// The recorded range ladders (results/ranges/, nfoc/twr/recorded_ranges.hpp): the repository's
// files read and still describe the scenarios the report's claims run; the ladder's convergence
// rule is FindStabilisationLimitOverSteps'; malformed files are refused naming the file and field.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/recorded_ranges.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kRepoDir = std::string(NFOC_SOURCE_DIR) + "/results/ranges";

json Rung(double dt, std::optional<double> stable, std::optional<double> unstable) {
  json range = {{"scenario", "nfoc, 48 V (augmented, Q_c printed)"},
                {"hold", "rate"},
                {"dt", dt},
                {"resolution_deg", 0.1},
                {"last_stable_deg", stable ? json(*stable) : json(nullptr)},
                {"first_unstable_deg", unstable ? json(*unstable) : json(nullptr)},
                {"failure_verdict", "unstable: stopped at t = 1 s, |psi| exceeded 135 deg"},
                {"runs", 5},
                {"precision", {{"max_bits", 2048}}},
                {"control_failures", 0},
                {"proved_falls", 0}};
  return {{"claim", "range-nfoc-48"}, {"command", "nfoc range --json"},
          {"commit", "abc1234"},      {"machine", "test"},
          {"wall_s", 60.0},           {"range", range}};
}

class RecordedFiles : public testing_cli::CliTest {
 protected:
  void Write(const std::string& name, const json& j) const {
    std::ofstream(dir_ / name) << j.dump(1);
  }
  void WriteText(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
  }
  // The InputError's field for reading dir_ (or "" when it reads).
  std::string ErrorField() const {
    try {
      GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
    } catch (const InputError& e) {
      return e.field();
    }
    return "";
  }
};

TEST(RecordedRanges, RepositoryFilesReadAndRunTheirClaimsScenarios) {
  const std::vector<RecordedLadder> ladders = GroupRecordedLadders(ReadRecordedRanges(kRepoDir));
  ASSERT_FALSE(ladders.empty());
  TwrScenario nominal;
  nominal.saturation_V = 48.0;
  TwrScenario uncertain = nominal;
  uncertain.plant = UncertainSpec(uncertain.design);
  for (const RecordedLadder& l : ladders) {
    // A Describe() that changed would leave the ladder beside no claim (a warning in the report).
    if (l.claim == "range-nfoc-48")
      EXPECT_EQ(l.scenario, nominal.Describe());
    else if (l.claim == "range-nfoc-48-uncertain")
      EXPECT_EQ(l.scenario, uncertain.Describe());
    else
      ADD_FAILURE() << "a ladder for claim " << l.claim << ", which the report does not measure";
    for (std::size_t i = 1; i < l.rungs.size(); ++i)
      EXPECT_LT(l.rungs[i].dt, l.rungs[i - 1].dt) << l.claim;
    for (const RecordedRange& r : l.rungs) {
      EXPECT_FALSE(r.command.empty()) << r.file;
      EXPECT_NE(r.command.find("--dt"), std::string::npos) << r.file << ": a rung is one step";
      // Every rung rests on a run: made by its search, or taken back from the journal of a
      // search stopped before it could write its record (one --progress line a probe either way).
      EXPECT_TRUE(r.runs >= 1 || !r.progress.empty()) << r.file;
    }
  }
}

TEST_F(RecordedFiles, ConvergedWhenTheTwoFinestRungsAgreeWithinTheResolution) {
  Write("a.json", Rung(2.5e-4, 67.5, 67.6));
  Write("b.json", Rung(6.25e-5, 67.3, 67.4));  // read before c, sorted by step all the same
  Write("c.json", Rung(1.25e-4, 67.3, 67.4));
  const auto ladders = GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
  ASSERT_EQ(ladders.size(), 1u);
  ASSERT_EQ(ladders[0].rungs.size(), 3u);
  EXPECT_EQ(ladders[0].rungs[0].dt, 2.5e-4);
  EXPECT_EQ(ladders[0].rungs[2].dt, 6.25e-5);
  EXPECT_TRUE(ladders[0].converged);
  EXPECT_NE(ladders[0].Describe().find("67.5, 67.3, 67.3 deg"), std::string::npos)
      << ladders[0].Describe();
  EXPECT_NE(ladders[0].Describe().find("converged at 0.1 deg"), std::string::npos);
  EXPECT_EQ(ladders[0].ConvergedDeg(), 67.3);
  EXPECT_TRUE(ladders[0].FirstFailureIsTheRobots());  // Rung's verdict: |psi| exceeded 135 deg
  const ReportTable t = RecordedLaddersTable(ladders, "here");
  EXPECT_EQ(t.rows.size(), 3u);
  for (const auto& row : t.rows) EXPECT_EQ(row.size(), t.header.size());
  EXPECT_NE(t.note.find("does not re-run"), std::string::npos);
}

TEST_F(RecordedFiles, NotConvergedWhenTheLastHalvingMovesMoreThanTheResolution) {
  Write("a.json", Rung(2.5e-4, 67.5, 67.6));
  Write("b.json", Rung(1.25e-4, 67.3, 67.4));
  const auto ladders = GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
  ASSERT_EQ(ladders.size(), 1u);
  EXPECT_FALSE(ladders[0].converged);
  EXPECT_NE(ladders[0].Describe().find("-0.2 deg"), std::string::npos) << ladders[0].Describe();
  EXPECT_FALSE(ladders[0].ConvergedDeg());
}

TEST_F(RecordedFiles, AFinestRungStoppedByTheCapHasNoPhysicalFirstFailure) {
  json stop = Rung(6.25e-5, 67.3, 67.4);
  stop["range"]["failure_verdict"] =
      "unstable: stopped at t = 1.3 s, nfoc could not form a control: CARE precision_exhausted";
  json proved = stop;
  proved["range"]["failure_verdict"] =
      "unstable: falls: from the state at t = 1.3 s, where the run stopped, no |v| <= 48 V keeps "
      "|psi| <= 135 deg; it stopped because nfoc could not form a control";
  Write("a.json", Rung(1.25e-4, 67.3, 67.4));
  for (const auto& [finest, physical] : {std::pair{stop, false}, std::pair{proved, true}}) {
    Write("b.json", finest);
    const auto ladders = GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
    ASSERT_EQ(ladders.size(), 1u);
    EXPECT_EQ(ladders[0].ConvergedDeg(), 67.3);
    EXPECT_EQ(ladders[0].FirstFailureIsTheRobots(), physical) << finest["range"]["failure_verdict"];
  }
}

TEST_F(RecordedFiles, AnUnbracketedFinestRungIsNotConverged) {
  // The search's hi end held: the answer is only "at least 67.4".
  Write("a.json", Rung(1.25e-4, 67.3, 67.4));
  Write("b.json", Rung(6.25e-5, 67.4, std::nullopt));
  const auto ladders = GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
  ASSERT_EQ(ladders.size(), 1u);
  EXPECT_FALSE(ladders[0].converged);
  EXPECT_NE(ladders[0].Describe().find("not bracketed"), std::string::npos);
  EXPECT_NE(ladders[0].Describe().find("67.3, >= 67.4 deg"), std::string::npos)
      << ladders[0].Describe();
}

TEST_F(RecordedFiles, TwoSearchesOfOneRungMakeOneBracket) {
  // The first search's low end failed; a second one below it found the stable side.
  Write("a.json", Rung(1.25e-4, 67.5, 67.6));
  Write("b.json", Rung(6.25e-5, std::nullopt, 67.3));
  json c = Rung(6.25e-5, 67.2, std::nullopt);
  c["commit"] = "def5678";
  Write("c.json", c);
  const auto ladders = GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
  ASSERT_EQ(ladders.size(), 1u);
  ASSERT_EQ(ladders[0].rungs.size(), 2u);
  const RecordedRange& r = ladders[0].rungs[1];
  EXPECT_EQ(r.last_stable_deg, 67.2);
  EXPECT_EQ(r.first_unstable_deg, 67.3);
  EXPECT_EQ(r.runs, 10);
  EXPECT_EQ(r.wall_s, 120.0);
  EXPECT_EQ(r.file, "b.json + c.json");
  EXPECT_EQ(r.commit, "abc1234, def5678");
  EXPECT_EQ(r.searches, 2);
  const ReportTable t = RecordedLaddersTable(ladders, "here");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_NE(t.rows[1].back().find("1 more searches of this step, files b.json + c.json"),
            std::string::npos)
      << t.rows[1].back();
  EXPECT_FALSE(ladders[0].converged);  // 67.5 then 67.2
  EXPECT_NE(ladders[0].Describe().find("-0.3 deg"), std::string::npos) << ladders[0].Describe();
}

TEST_F(RecordedFiles, AtOneFailurePitchTheRobotsFateIsShownOverASolversStop) {
  // The same rung searched twice: once stopped by a precision cap, once (a higher cap) to the
  // fall. Either file may be read first, and either pitch may be an --ascend walk's sum of
  // steps, which misses 66.7 by one rounding.
  const std::string stop =
      "unstable: stopped at t = 1.8 s, nfoc could not form a control: CARE precision_exhausted; "
      "fall not proved: no a-priori box";
  const double walked = 66.6 + 0.1;
  ASSERT_NE(walked, 66.7);  // what makes the case
  for (const auto& [stop_file, fall_file] :
       {std::pair{"a.json", "b.json"}, std::pair{"b.json", "a.json"}})
    for (const auto& [stop_pitch, fall_pitch] :
         {std::pair{66.7, 66.7}, std::pair{walked, 66.7}, std::pair{66.7, walked}}) {
      json s = Rung(6.25e-5, 66.6, stop_pitch);
      s["range"]["failure_verdict"] = stop;
      Write(stop_file, s);
      Write(fall_file, Rung(6.25e-5, 66.6, fall_pitch));
      const auto ladders = GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
      ASSERT_EQ(ladders.size(), 1u);
      ASSERT_EQ(ladders[0].rungs.size(), 1u);
      EXPECT_EQ(ladders[0].rungs[0].failure_verdict,
                "unstable: stopped at t = 1 s, |psi| exceeded 135 deg")
          << "stop read from " << stop_file << " at " << stop_pitch << ", fall at " << fall_pitch;
    }
}

TEST_F(RecordedFiles, RunsTakenFromAJournalAreNotCountedAgain) {
  json j = Rung(1.25e-4, 55.0, std::nullopt);
  j["range"]["runs"] = 2;
  j["range"]["steps"] = {
      {{"probes",
        {{{"pitch_deg", 54.9}, {"reused", true}}, {{"pitch_deg", 55.0}, {"reused", false}}}}}};
  Write("a.json", j);
  EXPECT_EQ(ReadRecordedRange((dir_ / "a.json").string()).runs, 1);
}

TEST_F(RecordedFiles, OtherHoldsAndClaimsAreOtherLadders) {
  json b = Rung(1.25e-4, 71.6, 71.7);
  b["range"]["hold"] = "control";
  json c = Rung(1.25e-4, 63.9, 64.0);
  c["claim"] = "range-nfoc-48-uncertain";
  json d = Rung(2.5e-4, 66.6, 66.7);
  d["range"]["hold"] = "stage";
  Write("a.json", Rung(1.25e-4, 67.3, 67.4));
  Write("b.json", b);
  Write("c.json", c);
  Write("d.json", d);
  const std::vector<RecordedLadder> ladders =
      GroupRecordedLadders(ReadRecordedRanges(dir_.string()));
  ASSERT_EQ(ladders.size(), 4u);
  EXPECT_EQ(std::count_if(ladders.begin(), ladders.end(),
                          [](const RecordedLadder& l) { return l.hold == "stage"; }),
            1);
  EXPECT_EQ(HoldText("stage"), "the law at every RK4 stage");
}

TEST_F(RecordedFiles, MalformedFilesNameTheFileAndTheField) {
  Write("a.json", Rung(1.25e-4, 67.3, 67.4));
  EXPECT_EQ(ErrorField(), "");
  json j = Rung(1.25e-4, 67.3, 67.4);
  j["range"].erase("dt");
  Write("b.json", j);
  EXPECT_EQ(ErrorField(), "b.json: range.dt");
  j["range"]["dt"] = -1e-4;
  Write("b.json", j);
  EXPECT_EQ(ErrorField(), "b.json: range.dt");
  j["range"]["dt"] = 1e-4;
  j["range"]["hold"] = "value";
  Write("b.json", j);
  EXPECT_EQ(ErrorField(), "b.json: range.hold");
  j["range"]["hold"] = "rate";
  j["range"]["last_stable_deg"] = 67.5;  // above first_unstable_deg, 67.4
  Write("b.json", j);
  EXPECT_EQ(ErrorField(), "b.json: range.last_stable_deg");
  j["range"]["last_stable_deg"] = "67.3";
  Write("b.json", j);
  EXPECT_EQ(ErrorField(), "b.json: range.last_stable_deg");
  j["range"]["last_stable_deg"] = 67.3;
  j.erase("commit");
  Write("b.json", j);
  EXPECT_EQ(ErrorField(), "b.json: commit");
  WriteText("b.json", "{\"claim\": ");
  EXPECT_EQ(ErrorField(), "b.json: file");
  Write("b.json", Rung(1.25e-4, 67.4, std::nullopt));  // a.json has 67.4 fail
  EXPECT_EQ(ErrorField(), "b.json: range.last_stable_deg");
  fs::remove(dir_ / "b.json");
  EXPECT_EQ(ErrorField(), "");
  EXPECT_THROW(ReadRecordedRanges((dir_ / "missing").string()), InputError);
}

TEST_F(RecordedFiles, ReproduceRefusesABadDirectoryBeforeRunning) {
  // Exit 2 and one line naming the flag or the file, before any experiment runs.
  testing_cli::ExpectInputError(Run({"reproduce", "--out", (dir_ / "out").string(), "--recorded",
                                     (dir_ / "missing").string()}),
                                "--recorded");
  json j = Rung(1.25e-4, 67.3, 67.4);
  j["range"]["runs"] = 0;
  fs::create_directories(dir_ / "bad");
  std::ofstream(dir_ / "bad" / "r.json") << j.dump();
  testing_cli::ExpectInputError(
      Run({"reproduce", "--out", (dir_ / "out").string(), "--recorded", (dir_ / "bad").string()}),
      "r.json: range.runs");
}

TEST_F(RecordedFiles, TheRecorderWritesWhatTheReaderReads) {
  if (std::system("command -v python3 >/dev/null 2>&1") != 0) GTEST_SKIP() << "no python3";
  const fs::path out = dir_ / "loc.json";
  const std::string cmd =
      "python3 " +
      testing_cli::ShellQuote(std::string(NFOC_SOURCE_DIR) + "/scripts/record-range.py") +
      " range-loc " + testing_cli::ShellQuote(out.string()) + " -- " +
      testing_cli::ShellQuote(NFOC_CLI_PATH) +
      " range --controller loc --dt 1e-3 --duration 0.3 --lo 10 --hi 20 --resolution 2.5"
      " --scan-step 5 --progress --json 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const RecordedRange r = ReadRecordedRange(out.string());
  EXPECT_EQ(r.claim, "range-loc");
  EXPECT_EQ(r.command.rfind("nfoc range --controller loc --dt 1e-3", 0), 0u) << r.command;
  EXPECT_FALSE(r.commit.empty());
  EXPECT_NE(r.machine.find("cores"), std::string::npos) << r.machine;
  EXPECT_GT(r.wall_s, 0.0);
  EXPECT_EQ(r.dt, 1e-3);
  EXPECT_EQ(r.hold, "control");
  EXPECT_EQ(r.resolution_deg, 2.5);
  EXPECT_EQ(static_cast<long>(r.progress.size()), r.runs);  // one --progress line per run
  // The commit is the one the binary says it was built from, and a --commit that contradicts it
  // writes nothing.
  const testing_cli::CliResult version = testing_cli::RunCli(dir_, {"--version"});
  const std::string::size_type at = version.out.find("(commit ");
  ASSERT_NE(at, std::string::npos) << version.out;
  const std::string built = version.out.substr(at + 8, version.out.find(')', at) - at - 8);
  const json recorded = nlohmann::json::parse(testing_cli::ReadAll(out));
  EXPECT_EQ(recorded["range"]["build"]["commit"], built);
  if (built != "unknown") {
    EXPECT_EQ(r.commit, built);
  }
  const fs::path stated = dir_ / "stated.json";
  std::string with_commit = cmd;
  with_commit.replace(with_commit.find(" range-loc "), 11, " --commit deadbee range-loc ");
  with_commit.replace(with_commit.find(testing_cli::ShellQuote(out.string())),
                      testing_cli::ShellQuote(out.string()).size(),
                      testing_cli::ShellQuote(stated.string()));
  if (built == "unknown") {  // a binary that cannot say: --commit is what the record keeps
    ASSERT_EQ(std::system(with_commit.c_str()), 0) << with_commit;
    EXPECT_EQ(ReadRecordedRange(stated.string()).commit, "deadbee");
  } else {
    EXPECT_NE(std::system(with_commit.c_str()), 0) << with_commit;
    EXPECT_FALSE(fs::exists(stated));
  }
  // A command that fails writes nothing.
  const fs::path bad = dir_ / "bad.json";
  const std::string failing =
      "python3 " +
      testing_cli::ShellQuote(std::string(NFOC_SOURCE_DIR) + "/scripts/record-range.py") +
      " range-loc " + testing_cli::ShellQuote(bad.string()) + " -- " +
      testing_cli::ShellQuote(NFOC_CLI_PATH) + " range --dt -1 --json 2>/dev/null";
  EXPECT_NE(std::system(failing.c_str()), 0);
  EXPECT_FALSE(fs::exists(bad));
}

}  // namespace
}  // namespace nfoc
