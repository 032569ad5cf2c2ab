#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/care_input.hpp"
#include "nfoc/io/care_json.hpp"
#include "nfoc/riccati/care.hpp"

namespace nfoc::cli {

Command AddCare(CLI::App& app) {
  struct Opts {
    std::string input;
    std::string method = "hamiltonian-schur";
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("care", "solve A'P + PA - PBR^-1B'P + Q = 0 from a JSON file");
  sub->add_option("--input", o->input, "JSON file with A, B, Q, R as arrays of rows")
      ->check(NonEmpty())
      ->required();
  sub->add_option("--method", o->method, "hamiltonian-schur or slicot-sb02od")
      ->capture_default_str();
  sub->add_flag("--json", o->json, "print P, K, residual and status as JSON");
  return [o]() {
    CareOptions options;
    if (o->method == "hamiltonian-schur")
      options.method = CareMethod::kHamiltonianSchur;
    else if (o->method == "slicot-sb02od")
      options.method = CareMethod::kSlicotSb02od;
    else
      throw InputError(
          "--method",
          fmt::format("unknown '{}', expected hamiltonian-schur or slicot-sb02od", o->method));
    const CareProblem p = LoadCareProblem(o->input);
    CareWorkspace ws(p.A.rows(), p.B.cols());
    const CareSummary s = SolveCare(p.A, p.B, p.Q, p.R, options, ws);
    if (o->json)
      std::cout << CareSolutionJson(s, ws.P, ws.K).dump(2) << "\n";
    else
      std::cout << CareSolutionReport(s, ws.P, ws.K);
    if (!s.IsUsable()) {
      std::cerr << "nfoc care: " << s.BriefReport() << "\n";
      return kExitNumerical;
    }
    return 0;
  };
}

}  // namespace nfoc::cli
