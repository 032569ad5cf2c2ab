#pragma once
// Section 4 of the paper, regenerated: every numerical claim re-measured and set beside the
// printed value, the time-series figures redrawn, all written to one directory.
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace nfoc {

/// How a claim came out, set where the claim is measured (never read back from the verdict).
enum class ClaimOutcome {
  kMatches,          ///< ours agrees with the paper within the tolerance the verdict states
  kDiffers,          ///< measured, and not the paper's value (Claim::reason says how)
  kNotReproducible,  ///< could not be measured as the paper describes (Claim::reason says why)
  kOursOnly,         ///< our own addition beside the paper, with no printed value to match
};
/// "matches", "differs", "not_reproducible", "ours_only": stable, used in claims.json.
const char* ToString(ClaimOutcome outcome);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
ClaimOutcome ParseClaimOutcome(std::string_view name, std::string_view field = "outcome");

/// The section of the claims measured on the robot as it really is (issue 17): the report gives
/// them a table of their own under this heading.
inline constexpr const char* kRealEv3Section = "On a real EV3";

struct Claim {
  std::string id;        ///< "range-nfoc", ...
  std::string section;   ///< where the paper says it
  std::string claim;     ///< what the paper says
  std::string paper;     ///< its value
  std::string ours;      ///< our value
  std::string settings;  ///< how ours was obtained
  std::string verdict;   ///< matches / differs by ... / not reproduced, and why
  ClaimOutcome outcome = ClaimOutcome::kNotReproducible;
  /// One line, for the report's summary: how ours differs, or why it could not be measured
  /// (empty when it matches).
  std::string reason{};
  /// Stems of the figures that show it ("fig06", "table41"), in the order to link them; none
  /// when no figure does.
  std::vector<std::string> figures{};
};

/// A table of our own beside the claims (the recovery bound against every controller): a
/// section of the report with its title, a note on how it was computed, and its figures.
struct ReportTable {
  std::string id;     ///< anchor, e.g. "bound"
  std::string title;  ///< the section's heading
  std::string note;   ///< how it was computed (settings, what --quick changes)
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  ///< each header.size() cells
  std::vector<std::string> figures{};          ///< figure stems it shows
};

struct ReproduceOptions {
  std::string out_dir = "out";
  /// Smaller ladders and a coarser resolution (for tests and a first look): every claim is still
  /// measured, with the settings printed beside it.
  bool quick = false;
  unsigned threads = 0;
  /// A directory of recorded range ladders (recorded_ranges.hpp), read before anything runs and
  /// shown as their own section, each ladder's answer also beside its claim; empty: none.
  std::string recorded_dir;
  /// Extra figures (the controllability maps) drawn by the caller into out_dir; each returns the
  /// figure file names it wrote, relative to out_dir.
  std::vector<std::function<std::vector<std::string>(const std::string& out_dir)>> extra_figures;
  /// Claims the caller measured while drawing them (the x6 edges of Figures 16, 17): called once
  /// every extra figure is drawn, their rows go into the report after the others.
  std::vector<std::function<std::vector<Claim>()>> extra_claims;
};

struct ReproduceReport {
  std::vector<Claim> claims;
  std::vector<std::string> figures;   ///< files written, relative to out_dir
  std::vector<std::string> warnings;  ///< figures that could not be drawn, with the cause
  std::vector<ReportTable> tables;    ///< our own sections after the claims
  double seconds = 0.0;
  /// Wall time by part of the run, in order (they add up to seconds, less the report's writing).
  std::vector<std::pair<std::string, double>> section_seconds;
};

/// Runs everything and writes out_dir/README.md, out_dir/index.html, out_dir/claims.json and the
/// figures. @throws InputError when out_dir cannot be created or written.
ReproduceReport ReproducePaper(const ReproduceOptions& options);

}  // namespace nfoc
