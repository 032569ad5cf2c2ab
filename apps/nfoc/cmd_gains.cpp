#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/gains.hpp"

namespace nfoc::cli {

Command AddGains(CLI::App& app) {
  struct Opts {
    std::string controller = "nfoc";
    double pitch_deg = 0.0, pitch_rate_deg_s = 0.0;
    bool json = false;
    std::string sdc = "paper", q_schedule = "none";
    RobotOptions robot;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("gains", "print the 2 x 5 gain K (u = -K x), SI units");
  sub->add_option("--controller", o->controller, "loc or nfoc")->capture_default_str();
  sub->add_option("--pitch", o->pitch_deg, "pitch x3 at which NFOC freezes A(x), B(x) [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--pitch-rate", o->pitch_rate_deg_s, "pitch rate x4 [deg/s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--sdc", o->sdc,
                  "NFOC's SDC factorisation: paper, pitch or alpha:A (A in [0, 1])")
      ->capture_default_str();
  sub->add_option("--q-schedule", o->q_schedule, "NFOC's Q(x): none or B[,W] (see range --help)")
      ->capture_default_str();
  sub->add_flag("--json", o->json, "print a JSON object with key K");
  o->robot.Add(*sub);
  return [o]() {
    TwrGainOptions g;
    g.controller =
        AsFlag("controller", "--controller", [&] { return ParseControllerKind(o->controller); });
    g.pitch_deg = o->pitch_deg;
    g.pitch_rate_deg_s = o->pitch_rate_deg_s;
    g.sdc = ParseTwrSdc(o->sdc, "--sdc");
    g.q_schedule = ParseTwrQSchedule(o->q_schedule, "--q-schedule");
    AsFlags({{"pitch_deg", "--pitch"},
             {"pitch_rate_deg_s", "--pitch-rate"},
             {"sdc", "--sdc"},
             {"q_schedule", "--q-schedule"}},
            [&] { g.Validate(); });
    const TwrConfig cfg = o->robot.Load();
    const TwrGainResult r = ComputeTwrGain(cfg.robot.Resolve(), cfg.weights, g);
    if (!r.ok()) std::cerr << "nfoc gains: no stabilising gain: " << r.care.BriefReport() << "\n";
    if (o->json)
      std::cout << TwrGainJson(g, r).dump(2) << "\n";
    else
      std::cout << TwrGainReport(g, r);
    return r.ok() ? 0 : kExitNumerical;
  };
}

}  // namespace nfoc::cli
