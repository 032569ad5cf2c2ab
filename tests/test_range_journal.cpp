// The range search's journal (nfoc/twr/range_journal.hpp, `nfoc range --journal`): a run read
// back is the run written, numerics exactly; a resumed search reuses the journalled runs and
// gives the answer of the search that was never stopped.
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/range_journal.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

RangeProbe WoundUpFall() {
  RangeProbe p;
  p.pitch_deg = 67.3;
  p.stable = false;
  p.verdict = "unstable: stopped at t = 1.1713 s, |psi| exceeded 135 deg";
  PrecisionCounts c;
  c.double_updates = 143555;
  c.multiprecision = {{128, 210}, {27968, 12}};
  c.max_bits = 27968;
  p.numerics.precision = c;
  p.numerics.peak_abs_x6 = ScaledValue{0.731, 12415};  // about 1e3737: past double's range
  p.numerics.max_x6_step = std::numeric_limits<double>::infinity();
  p.numerics.x6_step_reversals = 3;
  p.numerics.control_failures = 1;
  p.numerics.proved_falls = 1;
  return p;
}

class Journal : public testing_cli::CliTest {
 protected:
  fs::path Path() const { return dir_ / "journal.jsonl"; }
  void WriteText(const std::string& text) const { std::ofstream(Path()) << text; }
};

TEST_F(Journal, ARunReadsBackExactly) {
  const json key = {{"options", {"saturation=48"}}};
  const RangeProbe p = WoundUpFall();
  WriteText(RangeJournalLine(key, 6.25e-5, p) + "\n" +
            RangeJournalLine({{"options", {"saturation=24"}}}, 6.25e-5, p) + "\n");
  const RangeJournal j = ReadRangeJournal(Path().string(), key);
  ASSERT_EQ(j.runs.size(), 1u);
  EXPECT_EQ(j.other_lines, 1);
  const auto q = j.Find(6.25e-5, 67.3);
  ASSERT_TRUE(q);
  EXPECT_FALSE(j.Find(1.25e-4, 67.3));
  EXPECT_FALSE(j.Find(6.25e-5, 67.4));
  EXPECT_EQ(q->verdict, p.verdict);
  EXPECT_EQ(q->stable, p.stable);
  ASSERT_TRUE(q->numerics.precision && q->numerics.peak_abs_x6 && q->numerics.max_x6_step);
  EXPECT_EQ(q->numerics.precision->double_updates, 143555);
  EXPECT_EQ(q->numerics.precision->multiprecision, p.numerics.precision->multiprecision);
  EXPECT_EQ(q->numerics.precision->max_bits, 27968);
  EXPECT_EQ(q->numerics.peak_abs_x6->mantissa, 0.731);  // JSON keeps a double's 17 digits
  EXPECT_EQ(q->numerics.peak_abs_x6->exponent, 12415);
  EXPECT_EQ(*q->numerics.max_x6_step, std::numeric_limits<double>::infinity());
  EXPECT_EQ(q->numerics.x6_step_reversals, 3);
  EXPECT_EQ(q->numerics.control_failures, 1);
  EXPECT_EQ(q->numerics.proved_falls, 1);
}

TEST_F(Journal, ALastLineCutShortIsDroppedAndADamagedOneRefused) {
  const json key = {{"options", json::array()}};
  const std::string line = RangeJournalLine(key, 1e-3, WoundUpFall());
  EXPECT_TRUE(ReadRangeJournal((dir_ / "none.jsonl").string(), key).runs.empty());
  WriteText(line + "\n" + line.substr(0, line.size() / 2));  // killed mid-write
  EXPECT_EQ(ReadRangeJournal(Path().string(), key).runs.size(), 1u);
  WriteText(line.substr(0, line.size() / 2) + "\n" + line + "\n");
  try {
    ReadRangeJournal(Path().string(), key);
    ADD_FAILURE() << "a damaged line was read";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "journal");
    EXPECT_NE(std::string(e.what()).find("line 1"), std::string::npos) << e.what();
  }
}

TEST_F(Journal, AResumedSearchReusesItsRunsAndGivesTheSameAnswer) {
  const std::vector<std::string> args = {
      "range", "--controller", "loc", "--dt",   "1e-3",      "--duration",
      "3",     "--lo",         "20",  "--hi",   "80",        "--resolution",
      "1",     "--scan-step",  "10",  "--json", "--journal", Path().string()};
  const testing_cli::CliResult full = Run(args);
  ASSERT_EQ(full.code, 0) << full.err;
  const json a = json::parse(full.out);
  std::size_t runs = 0;
  for (const auto& s : a.at("steps")) runs += s.at("runs").get<std::size_t>();
  ASSERT_GE(runs, 6u);  // the scan and then the bisection inside its bracket
  ASSERT_FALSE(a.at("last_stable_deg").is_null());

  // Stopped after its first two runs: the journal holds those alone.
  std::ifstream in(Path());
  std::string first, second;
  std::getline(in, first);
  std::getline(in, second);
  in.close();
  WriteText(first + "\n" + second + "\n");
  const testing_cli::CliResult resumed = Run(args);
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  json b = json::parse(resumed.out);
  std::size_t reused = 0;
  for (auto& s : b.at("steps"))
    for (auto& p : s.at("probes")) {
      reused += p.at("reused").get<bool>() ? 1 : 0;
      p["reused"] = false;  // the one field that differs from the unstopped search
    }
  EXPECT_EQ(reused, 2u);
  EXPECT_EQ(b, a);
  // The runs it made are journalled after the reused ones: a third search runs none.
  std::size_t lines = 0;
  std::ifstream again(Path());
  for (std::string l; std::getline(again, l);) ++lines;
  EXPECT_EQ(lines, runs);
  const testing_cli::CliResult third = Run(args);
  ASSERT_EQ(third.code, 0) << third.err;
  // Named: a loop over a temporary's member would outlive the temporary.
  const json c = json::parse(third.out);
  for (const auto& s : c.at("steps"))
    for (const auto& p : s.at("probes")) EXPECT_TRUE(p.at("reused").get<bool>());

  // Another option is another search: nothing reused.
  std::vector<std::string> other = args;
  other[6] = "2.5";  // --duration
  const testing_cli::CliResult o = Run(other);
  ASSERT_EQ(o.code, 0) << o.err;
  const json d = json::parse(o.out);
  for (const auto& s : d.at("steps"))
    for (const auto& p : s.at("probes")) EXPECT_FALSE(p.at("reused").get<bool>());
}

TEST_F(Journal, ThePrecisionCapIsPartOfTheSearchGivenOrNot) {
  // Where a run through the windup stops depends on the cap: a journal made under another cap,
  // or under another default, must not be resumed; the default given explicitly is the same
  // search.
  const std::vector<std::string> args = {
      "range", "--controller", "loc", "--dt",   "1e-3",      "--duration",
      "1",     "--lo",         "20",  "--hi",   "40",        "--resolution",
      "5",     "--scan-step",  "10",  "--json", "--journal", Path().string()};
  const auto reused = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> a = args;
    a.insert(a.end(), extra.begin(), extra.end());
    const testing_cli::CliResult r = Run(a);
    EXPECT_EQ(r.code, 0) << r.err;
    std::size_t n = 0, all = 0;
    const json out = json::parse(r.out);  // named, as above
    for (const auto& s : out.at("steps"))
      for (const auto& p : s.at("probes")) {
        ++all;
        n += p.at("reused").get<bool>() ? 1 : 0;
      }
    return std::pair{n, all};
  };
  const auto [none, made] = reused({});
  ASSERT_GE(made, 2u);
  EXPECT_EQ(none, 0u);
  const int cap = PrecisionOptions{}.max_bits;
  std::ifstream in(Path());
  std::string first;
  std::getline(in, first);
  EXPECT_NE(first.find("max-precision=" + std::to_string(cap)), std::string::npos) << first;
  EXPECT_EQ(reused({"--max-precision", std::to_string(cap)}), std::pair(made, made));
  EXPECT_EQ(reused({"--max-precision", std::to_string(cap / 2)}).first, 0u);
  // A line of the key before the cap joined it, when the default cap was another.
  std::string old_key = first;
  const std::string entry = "\"max-precision=" + std::to_string(cap) + "\"";
  const std::size_t at = old_key.find(entry);
  ASSERT_NE(at, std::string::npos) << old_key;
  const bool after_comma = at > 0 && old_key[at - 1] == ',';
  old_key.erase(after_comma ? at - 1 : at, entry.size() + (after_comma ? 1 : 0));
  ASSERT_TRUE(json::accept(old_key)) << old_key;
  WriteText(old_key + "\n");
  EXPECT_EQ(reused({}).first, 0u);
}

TEST_F(Journal, ADamagedJournalIsBadInput) {
  WriteText("not json\n{}\n");
  testing_cli::ExpectInputError(
      Run({"range", "--controller", "loc", "--dt", "1e-3", "--duration", "0.2", "--lo", "10",
           "--hi", "20", "--journal", Path().string()}),
      "--journal");
}

}  // namespace
}  // namespace nfoc
