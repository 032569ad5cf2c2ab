#pragma once
// A range search's journal: one JSON line per run as it ends, so that a search stopped before its
// end (a session's time limit, a restart) resumes without repeating its runs: through the 48 V
// windup a search at a fine step outlasts a session (BENCHMARKS.md section 4).
//
// Each line holds the search it belongs to (@p search: whatever identifies the runs' settings,
// compared as a whole), the step dt [s], and the run: pitch_deg, stable, verdict and its numerics
// exactly (precision counts, peak |x6| as mantissa and binary exponent, the x6 step measures,
// control failures and proved falls). A resumed search takes a run from the journal when the
// search, dt and pitch all match, and runs everything else.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "nfoc/experiments/range_search.hpp"

namespace nfoc {

/// One journal line (no newline) for run @p probe at step @p dt of @p search.
std::string RangeJournalLine(const nlohmann::json& search, double dt, const RangeProbe& probe);

struct RangeJournal {
  std::vector<std::pair<double, RangeProbe>> runs;  ///< (dt, run) of the matching search
  long other_lines = 0;                             ///< lines of other searches, not used
  /// The run at (@p dt, @p pitch_deg), equal to a relative 1e-9; none when not journalled.
  std::optional<RangeProbe> Find(double dt, double pitch_deg) const;
};

/// The runs of @p search in the journal at @p path; an absent file is an empty journal.
/// @throws InputError("journal", "line N: what") for a line that is not a journal line.
RangeJournal ReadRangeJournal(const std::string& path, const nlohmann::json& search);

}  // namespace nfoc
