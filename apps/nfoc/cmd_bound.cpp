#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/bound.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {

Command AddBound(CLI::App& app) {
  struct Opts {
    RobotOptions robot;
    std::string saturation;
    std::vector<double> box;
    TwrBoundOptions bound;
    std::string out;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "bound",
      "the largest initial pitch from which ANY voltage history |v| <= lambda recovers the robot "
      "(the physical bound on every controller's range), by IPOPT on a direct transcription");
  o->robot.Add(*sub);
  sub->add_option("--saturation", o->saturation,
                  "voltage limit lambda: ev3 (8.3 V), maxon (48 V) or volts; omitted: unlimited");
  sub->add_option("--box", o->box,
                  "upright box half-widths WHEEL_RATE,PITCH,PITCH_RATE [deg/s, deg, deg/s] "
                  "(default 10,1,5)")
      ->delimiter(',')
      ->check(RealNumber());
  sub->add_flag("--linearised", o->bound.linearised,
                "the linearised model (Eq. 4), where the bound is Hu and Lin's slab");
  sub->add_option("--resolution", o->bound.resolution_deg, "bisection resolution [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--hi", o->bound.hi_deg, "highest pitch searched [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--horizon", o->bound.horizon_s, "time allowed to reach the box [s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--intervals", o->bound.intervals, "transcription intervals")
      ->capture_default_str();
  sub->add_option("--out", o->out, "directory for bound.csv and bound.png/svg")->check(NonEmpty());
  sub->add_flag("--json", o->json, "print the result as JSON");
  return [o]() {
    const TwrConfig cfg = o->robot.Load();
    TwrBoundOptions b = o->bound;
    if (!o->saturation.empty()) b.saturation_V = ParseSaturationVolts(o->saturation);
    if (!o->box.empty()) {
      if (o->box.size() != 3)
        throw InputError("--box", fmt::format("expected 3 half-widths, got {}", o->box.size()));
      b.box.wheel_rate_deg_s = o->box[0];
      b.box.pitch_deg = o->box[1];
      b.box.pitch_rate_deg_s = o->box[2];
    }
    // The library names its fields; the user needs the flag to change.
    AsFlags({{"box", "--box"},
             {"resolution", "--resolution"},
             {"hi", "--hi"},
             {"horizon", "--horizon"},
             {"intervals", "--intervals"},
             {"saturation", "--saturation"}},
            [&] { b.Validate(); });
    if (!o->out.empty())
      if (std::error_code ec; !std::filesystem::create_directories(o->out, ec) && ec)
        throw InputError("--out", fmt::format("cannot create '{}': {}", o->out, ec.message()));
    const TwrBoundResult r = ComputeTwrBound(cfg.robot.Resolve(), cfg.weights, b);
    std::optional<TwrBoundFiles> files;
    if (!o->out.empty() && r.ok())
      files = TwrBoundFiles{o->out,
                            AsFlag("out", "--out", [&] { return WriteTwrBound(r, b, o->out); })};
    if (o->json)
      std::cout << TwrBoundJson(r, b, files ? &*files : nullptr).dump(2) << "\n";
    else
      std::cout << TwrBoundReport(r, b, files ? &*files : nullptr);
    return r.ok() ? 0 : kExitNumerical;
  };
}

}  // namespace nfoc::cli
