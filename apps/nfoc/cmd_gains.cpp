#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/run.hpp"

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
    const ControllerKind kind =
        AsFlag("controller", "--controller", [&] { return ParseControllerKind(o->controller); });
    RequireFiniteFlag("--pitch", o->pitch_deg);
    RequireFiniteFlag("--pitch-rate", o->pitch_rate_deg_s);
    const TwrSdc sdc = ParseTwrSdc(o->sdc, "--sdc");
    const TwrQSchedule schedule = ParseTwrQSchedule(o->q_schedule, "--q-schedule");
    if (kind != ControllerKind::kNfoc && (!sdc.IsPaper() || !schedule.IsConstant()))
      throw InputError(sdc.IsPaper() ? "--q-schedule" : "--sdc",
                       "applies to the NFOC controller only");
    const TwrConfig cfg = o->robot.Load();
    const TwrModel model(cfg.robot.Resolve(), sdc);
    ControllerDesign design = DesignTwrController(kind, model, cfg.weights, {}, schedule);
    CareSummary summary = design.summary;
    if (design.controller && kind == ControllerKind::kNfoc) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
      x(2) = o->pitch_deg * kDegToRad;
      x(3) = o->pitch_rate_deg_s * kDegToRad;
      summary = static_cast<NfocController&>(*design.controller).UpdateGain(x);
    }
    if (!summary.IsUsable()) {
      std::cerr << "nfoc gains: no stabilising gain: " << summary.BriefReport() << "\n";
      if (o->json) {
        nlohmann::json j;
        j["care"] = ToJson(summary);
        std::cout << j.dump(2) << "\n";
      }
      return kExitNumerical;
    }
    const Eigen::MatrixXd& K = design.controller->gain();
    if (o->json) {
      nlohmann::json j;
      j["controller"] = o->controller;
      if (kind == ControllerKind::kNfoc) {
        j["sdc"] = sdc.ToString();
        j["q_schedule"] = schedule.ToString();
      }
      j["pitch_deg"] = o->pitch_deg;
      j["pitch_rate_deg_s"] = o->pitch_rate_deg_s;
      j["K"] = ToJson(K);
      j["state"] = {"theta", "theta_dot", "psi", "psi_dot", "theta_int"};
      j["care"] = ToJson(summary);
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    std::cout << fmt::format(
                     "K ({}{}), u = -K x; rows v1, v2; columns theta, theta_dot, psi, "
                     "psi_dot, theta_int (SI)\n",
                     o->controller,
                     kind == ControllerKind::kNfoc
                         ? fmt::format(" frozen at x3 = {:g} deg, x4 = {:g} deg/s", o->pitch_deg,
                                       o->pitch_rate_deg_s)
                         : std::string(", on the linearised model"))
              << FormatMatrix(K, 3) << summary.BriefReport() << "\n";
    return 0;
  };
}

}  // namespace nfoc::cli
