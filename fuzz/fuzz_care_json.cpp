// libFuzzer target: the `nfoc care --input FILE` JSON parser, then (for small problems) what the
// command does with a problem that parses: both CARE methods.
// Contract: ParseCareProblem returns a consistent problem or throws nfoc::InputError; nothing else
// escapes; a solve returns a status, and a successful one a finite stabilising solution.
#include <cstddef>
#include <cstdint>
#include <string>

#include "check.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/care_input.hpp"
#include "nfoc/riccati/care.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nfoc::CareProblem p;
  try {
    p = nfoc::ParseCareProblem(text, "fuzz.json");
  } catch (const nfoc::InputError&) {
    return 0;
  }
  const Eigen::Index n = p.A.rows(), m = p.B.cols();
  if (n < 1 || m < 1 || p.A.cols() != n || p.B.rows() != n || p.Q.rows() != n || p.Q.cols() != n ||
      p.R.rows() != m || p.R.cols() != m)
    nfoc::fuzz::Fail("ParseCareProblem returned inconsistent sizes", nfoc::CareSummary{});
  // The parser accepts up to 200 states; the dense solve of such a problem takes seconds under
  // the sanitizers, and the solver has its own target. Sizes up to 12 cover every code path.
  if (n > 12 || m > 12) return 0;
  for (const auto method : {nfoc::CareMethod::kHamiltonianSchur, nfoc::CareMethod::kSlicotSb02od}) {
    nfoc::CareOptions options;
    options.method = method;
    nfoc::CareWorkspace ws(n, m);
    const nfoc::CareSummary s = nfoc::SolveCare(p.A, p.B, p.Q, p.R, options, ws);
    nfoc::fuzz::CheckUsable(s, ws.P, ws.K, options.residual_tolerance);
  }
  return 0;
}
