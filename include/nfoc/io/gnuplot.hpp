#pragma once
// Figures through the gnuplot program: the caller writes the plot commands, this writes them into
// a script next to the data with the terminal set up, and runs gnuplot for PNG (pngcairo) and SVG.
// A missing gnuplot or a failing script is a typed result, never an exception or a crash: the
// data the figure is drawn from is still there for the caller to report.
#include <string>
#include <string_view>
#include <vector>

namespace nfoc {

struct GnuplotOptions {
  int width = 900;   ///< pixels, both terminals
  int height = 700;  ///< pixels
  std::string font = "Sans,11";
  std::string program = "gnuplot";  ///< looked up on PATH unless it contains a '/'
  bool png = true;
  bool svg = true;

  /// False, and "figure: what was expected" in *why (when given), when no format is asked for
  /// or the size is not positive; Validate() throws that as InputError("figure", what).
  bool IsValid(std::string* why) const;
  void Validate() const;
};

enum class GnuplotStatus {
  kOk,
  kNotFound,  ///< the program could not be started (not installed, not executable)
  kFailed,    ///< it ran and failed (a script error, a killed process) or wrote no figure
};
const char* ToString(GnuplotStatus status);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
GnuplotStatus ParseGnuplotStatus(std::string_view name, std::string_view field = "status");

struct GnuplotResult {
  GnuplotStatus status = GnuplotStatus::kOk;
  std::string message;               ///< empty when kOk; one line otherwise
  std::string script;                ///< path of the script written (<base>.gp)
  std::vector<std::string> outputs;  ///< figures written: <base>.png, <base>.svg
  bool ok() const { return status == GnuplotStatus::kOk; }
};

/// Writes <output_base>.gp and runs gnuplot on it in the directory of @p output_base, so @p body
/// names its data files relative to that directory (a file next to the script by its bare name)
/// and the script can be re-run there by hand: `gnuplot <name>.gp`.
/// @p body holds the plot commands only (no `set terminal` / `set output`): it is run once per
/// format, after a `reset`. On failure gnuplot's messages are kept in <output_base>.log and the
/// first of them is in GnuplotResult::message.
/// @throws InputError("figure", ...) when the script cannot be written or no format is asked for.
GnuplotResult RenderGnuplot(const std::string& body, const std::string& output_base,
                            const GnuplotOptions& options = {});

/// @p text as a gnuplot single-quoted string literal (no escapes inside; ' is written '').
std::string GnuplotQuote(std::string_view text);

}  // namespace nfoc
