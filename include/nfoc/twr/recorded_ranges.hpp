#pragma once
// Range searches too long for `nfoc reproduce`'s budget (a fine rung through the 48 V windup,
// BENCHMARKS.md section 4), run once with `nfoc range --json` and kept in the repository
// (results/ranges/) with how they were run, so that the report can show the step ladders beside the
// claims it measures within its budget. Nothing here re-runs them: the report says they are
// recorded, with the command, commit and machine of each, and its own numbers stay its own.
//
// One file per rung:
//   {
//     "claim":   "range-nfoc-48",        the report's claim id the rung informs
//     "command": "nfoc range ...",       what was run (to repeat it)
//     "commit":  "c164049",              the build it ran on
//     "machine": "2 cores, 24 GiB, ...",  where, and what else ran beside it
//     "wall_s":  7503,                   its wall time [s], > 0
//     "range":   { ... }                 `nfoc range --json`'s output, unchanged
//     "progress": ["range: dt = ..."]     optional: its --progress lines
//   }
// Of "range" this reads scenario, hold, dt [s], resolution_deg, last_stable_deg and
// first_unstable_deg [deg] (a number, or null for none), failure_verdict, runs, and when present
// precision.max_bits, control_failures and proved_falls.
#include <optional>
#include <string>
#include <vector>

#include "nfoc/twr/paper_reproduction.hpp"

namespace nfoc {

struct RecordedRange {
  std::string file;  ///< the file's name, for messages
  std::string claim, command, commit, machine;
  double wall_s = 0.0;
  std::vector<std::string> progress;
  std::string scenario;  ///< TwrScenario::Describe() of the run
  std::string hold;      ///< "control" (the paper's), "rate" or "stage"
  double dt = 0.0;       ///< the rung's step [s]
  double resolution_deg = 0.0;
  std::optional<double> last_stable_deg, first_unstable_deg;
  std::string failure_verdict;  ///< why first_unstable_deg fails
  /// The runs the search made: its probes less those it took from a journal (all of range.runs
  /// when the file lists no probes).
  long runs = 0;
  std::optional<int> max_bits;  ///< the highest working precision any probe reached
  long control_failures = 0, proved_falls = 0;
  int searches = 1;  ///< files merged into this rung (command is the first one's)
};

/// "x6's input held as a rate" for "rate", "the law at every RK4 stage" for "stage", "the
/// control held per step" (the paper's) otherwise.
std::string HoldText(const std::string& hold);

/// Reads one recorded rung. @throws InputError("<file>: <field>", what) for a file that cannot be
/// read, malformed JSON, or a field missing, of the wrong type or out of range (a step or
/// resolution not > 0, a last stable angle not below the first unstable one).
RecordedRange ReadRecordedRange(const std::string& path);

/// Every *.json file of @p dir, in name order. @throws InputError("recorded_dir", ...) when @p dir
/// is not a directory, and ReadRecordedRange's errors.
std::vector<RecordedRange> ReadRecordedRanges(const std::string& dir);

/// The rungs of one claim under one scenario, hold and resolution, coarsest step first (a rung
/// made of several files lists them in file, commit and machine, its runs and wall time summed,
/// the first file's command and the number of searches).
struct RecordedLadder {
  std::string claim, scenario, hold;
  double resolution_deg = 0.0;
  std::vector<RecordedRange> rungs;
  /// As FindStabilisationLimitOverSteps decides it: the two finest rungs' answers differ by at
  /// most the resolution, and each of them is a bracket (a stable and an unstable end).
  bool converged = false;
  /// "67.5, 67.3, 67.3 deg at dt 2.5e-4, 1.25e-4, 6.25e-5 s: converged at 0.1 deg"; "not
  /// converged" otherwise, with the last move.
  std::string Describe() const;
  /// The ladder's answer, the finest rung's last stable pitch [deg]; empty unless converged.
  std::optional<double> ConvergedDeg() const;
  /// Whether the finest rung's first failure is the robot's (it falls, or does not settle), not
  /// a precision cap's stop with the fall unproved.
  bool FirstFailureIsTheRobots() const;
};

/// Groups @p ranges into ladders (in order of first appearance). Files of the same rung are
/// searches over different points of it (a second search below the first one's failure): they
/// make one rung, its stable end the highest of theirs and its failure the lowest.
/// @throws InputError("<file>: range.last_stable_deg", ...) when one has stable what another
/// has fail.
std::vector<RecordedLadder> GroupRecordedLadders(const std::vector<RecordedRange>& ranges);

/// RecordedLaddersTable's title, which the claims' verdicts name.
inline constexpr const char* kRecordedLaddersTitle =
    "Range ladders too long to re-run here (recorded)";

/// The report's section of recorded ladders: one row per rung, its note saying they are recorded
/// and not re-run. @p source names where they were read from.
ReportTable RecordedLaddersTable(const std::vector<RecordedLadder>& ladders,
                                 const std::string& source);

}  // namespace nfoc
