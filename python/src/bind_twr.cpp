// nfoc.twr: the paper's two-wheel robot (parameters, model, saturation augmentation, scenarios)
// and its sweeps (range, basin, Monte Carlo), which run on every core with the GIL released.
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <fmt/format.h>
#include <pybind11/stl.h>
#include <nlohmann/json.hpp>

#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/basin.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/monte_carlo.hpp"
#include "nfoc/twr/parameters.hpp"
#include "nfoc/twr/range.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sweep_json.hpp"

namespace nfoc::python {
namespace {

// A robot given as a preset name or a RobotSpec.
using RobotArg = std::variant<std::string, RobotSpec>;
RobotSpec Robot(const RobotArg& arg) {
  if (const auto* name = std::get_if<std::string>(&arg)) return PresetSpec(*name);
  return std::get<RobotSpec>(arg);
}

double SaturationVolts(const std::variant<double, std::string>& arg) {
  if (const auto* v = std::get_if<double>(&arg)) return *v;
  const std::string& name = std::get<std::string>(arg);
  if (name == "ev3") return kEv3MotorVolts;
  if (name == "maxon") return kMaxonEc60Volts;
  ThrowInput("saturation", fmt::format("expected 'ev3', 'maxon' or volts, got '{}'", name));
}

// The library's JSON, the CLI's exact shape, as a dict.
py::object FromJson(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

TwrRunOptions RunOptions(double dt, double duration, const std::string& integrator,
                         const std::string& hold = "control") {
  TwrRunOptions run;
  run.sim.dt = dt;
  run.sim.duration = duration;
  if (integrator == "adaptive")
    run.sim.integrator = Integrator::kAdaptive;
  else if (integrator != "rk4")
    ThrowInput("integrator", fmt::format("'{}' is not one of 'rk4', 'adaptive'", integrator));
  run.sim.hold = ParseControlHold(hold);
  run.sim.Validate();
  return run;
}

py::dict MetricsDict(const TwrMetrics& m) {
  py::dict d;
  auto opt = [](const std::optional<double>& v) {
    return v ? py::object(py::float_(*v)) : py::object(py::none());
  };
  d["peak_voltage_V"] = m.peak_voltage_V;
  d["peak_pitch_rate_deg_s"] = m.peak_pitch_rate_deg_s;
  d["peak_pitch_deg"] = m.peak_pitch_deg;
  d["pitch_settling_time_s"] = opt(m.pitch_settling_time_s);
  d["theta_settling_time_s"] = opt(m.theta_settling_time_s);
  d["settling_time_s"] = opt(m.settling_time_s);
  d["final_state"] = py::cast(m.final_state);
  if (m.peak_abs_x6) {
    d["peak_abs_x6"] = m.peak_abs_x6->ToDouble();  // inf past double's range
    d["log10_peak_abs_x6"] = m.peak_abs_x6->Log10Abs();
  } else {
    d["peak_abs_x6"] = py::none();
  }
  return d;
}

std::unique_ptr<TwrExperiment> Build(const TwrScenario& scenario) {
  CareSummary why;
  std::unique_ptr<TwrExperiment> e = TwrExperiment::Build(scenario, &why);
  if (!e) ThrowRiccati(why);
  return e;
}

}  // namespace

void BindTwr(py::module_& root) {
  py::module_ m = root.def_submodule("twr", "The paper's two-wheel robot");

  auto spec = py::class_<RobotSpec>(m, "RobotSpec", R"doc(A robot as a user writes it (SI units).

Fields g m R M H L Jw Jpsi Jm Rm Kb Kt n fm fw; L, Jw, Jpsi None derive by Yamamoto's rules
(L = H/2, Jw = m R^2/2, Jpsi = M L^2/3). resolve() checks every field.)doc");
  spec.def(py::init<>());
  // One property per field, the optional ones None when derived.
#define NFOC_SPEC_FIELD(f) spec.def_readwrite(#f, &RobotSpec::f)
  NFOC_SPEC_FIELD(g);
  NFOC_SPEC_FIELD(m);
  NFOC_SPEC_FIELD(R);
  NFOC_SPEC_FIELD(M);
  NFOC_SPEC_FIELD(H);
  NFOC_SPEC_FIELD(L);
  NFOC_SPEC_FIELD(Jw);
  NFOC_SPEC_FIELD(Jpsi);
  NFOC_SPEC_FIELD(Jm);
  NFOC_SPEC_FIELD(Rm);
  NFOC_SPEC_FIELD(Kb);
  NFOC_SPEC_FIELD(Kt);
  NFOC_SPEC_FIELD(n);
  NFOC_SPEC_FIELD(fm);
  NFOC_SPEC_FIELD(fw);
#undef NFOC_SPEC_FIELD
  spec.def("resolve", &RobotSpec::Resolve,
           "the resolved RobotParameters (InputError naming a bad field)")
      .def("__repr__", [](const RobotSpec& s) {
        const RobotParameters p = s.Resolve();
        return fmt::format("RobotSpec(M={}, H={}, L={}, m={}, R={}, Kt={}, Kb={}, Rm={}, ...)", p.M,
                           p.H, p.L, p.m, p.R, p.Kt, p.Kb, p.Rm);
      });

  auto params =
      py::class_<RobotParameters>(m, "RobotParameters", "Every parameter, resolved (SI).");
#define NFOC_PARAM_FIELD(f) params.def_readonly(#f, &RobotParameters::f)
  NFOC_PARAM_FIELD(g);
  NFOC_PARAM_FIELD(m);
  NFOC_PARAM_FIELD(R);
  NFOC_PARAM_FIELD(M);
  NFOC_PARAM_FIELD(H);
  NFOC_PARAM_FIELD(L);
  NFOC_PARAM_FIELD(Jw);
  NFOC_PARAM_FIELD(Jpsi);
  NFOC_PARAM_FIELD(Jm);
  NFOC_PARAM_FIELD(Rm);
  NFOC_PARAM_FIELD(Kb);
  NFOC_PARAM_FIELD(Kt);
  NFOC_PARAM_FIELD(n);
  NFOC_PARAM_FIELD(fm);
  NFOC_PARAM_FIELD(fw);
#undef NFOC_PARAM_FIELD
  params.def_property_readonly("c", &RobotParameters::c)
      .def_property_readonly("d", &RobotParameters::d);

  m.def("preset", &PresetSpec, py::arg("name") = "ev3", "a built-in robot: 'ev3' or 'nxtway-gs'");
  m.def("preset_names", &PresetNames);
  m.def("uncertain", &UncertainSpec, py::arg("nominal"),
        "Section 4.3's robustness test: M + 0.12 kg, H + 0.05 m");

  py::class_<TwrModel, SdcPlant>(m, "TwrModel", R"doc(Eq. (3): x = [theta, theta_dot, psi, psi_dot,
integral of theta], u = the two motor voltages [V].)doc")
      .def(py::init([](const std::variant<RobotSpec, RobotParameters>& p, const std::string& sdc) {
             const RobotParameters r = std::holds_alternative<RobotSpec>(p)
                                           ? std::get<RobotSpec>(p).Resolve()
                                           : std::get<RobotParameters>(p);
             return std::make_unique<TwrModel>(r, ParseTwrSdc(sdc));
           }),
           py::arg("params"), py::arg("sdc") = "paper",
           "sdc: the factorisation A(x) returns, 'paper', 'pitch' or 'alpha:A' (A in [0, 1])")
      .def_property_readonly("sdc", [](const TwrModel& m) { return m.sdc().ToString(); })
      .def(
          "linearised",
          [](const TwrModel& model) {
            Eigen::MatrixXd A, B;
            model.Linearised(A, B);
            return py::make_tuple(py::cast(std::move(A)), py::cast(std::move(B)));
          },
          "Eq. (4): (A, B) of the model linearised at the upright equilibrium")
      .def_property_readonly("parameters", &TwrModel::parameters);

  py::class_<SaturationAugmentedPlant, SdcPlant>(m, "SaturationAugmentedPlant", R"doc(Section 4.3:
x_c = [x; x6], input w = x6', the base plant's input phi(x6) d with Harrison's smooth
saturation phi of limit lambda. Works on any plant, Python ones included.)doc")
      .def(py::init([](const SdcPlant& base, double limit, std::optional<py::object> direction) {
             Eigen::VectorXd d = Eigen::VectorXd::Ones(base.input_dim());
             if (direction && !direction->is_none()) CopyVector(*direction, "direction", d);
             return std::make_unique<SaturationAugmentedPlant>(base, limit, d);
           }),
           py::arg("base"), py::arg("limit"), py::arg("direction") = py::none(),
           py::keep_alive<1, 2>())
      .def_property_readonly(
          "limit", [](const SaturationAugmentedPlant& p) { return p.saturation().lambda; })
      .def(
          "physical_input",
          [](const SaturationAugmentedPlant& p, py::handle x_in) {
            Eigen::VectorXd x(p.state_dim()), w = Eigen::VectorXd::Zero(1),
                                              v(p.physical_input_dim());
            CopyVector(x_in, "x", x);
            p.PhysicalInput(x, w, v);
            return v;
          },
          py::arg("x"), "phi(x6) d: what the actuators see");
  m.def(
      "saturation_schedule",
      [](const SaturationAugmentedPlant& plant, double R11, const std::string& qc) {
        return AugmentedWeightSchedule(plant.saturation(), R11, ParseQcReading(qc));
      },
      py::arg("plant"), py::arg("R11"), py::arg("qc") = "printed",
      "Q_c(x_c)'s last entry at each update (Section 4.3): 'printed' 2 phi^2 R11 or 'energy'");

  py::class_<TwrScenario>(m, "Scenario", R"doc(One experiment of Section 4.

Scenario(controller='nfoc', params='ev3', *, plant=None, uncertain=False, Q=None, R=None,
saturation=None, saturation_model='augmented', qc='printed', precision='auto', sdc='paper',
q_schedule='none'): designed on params, run on plant (default the same robot; uncertain=True is Section 4.3's
robustness test). Q (5) and R (2) are diagonals (default {20, 1, 1, 1, 5} and {10, 10});
saturation in volts, or 'ev3' (8.3 V), 'maxon' (48 V). NFOC only: sdc 'paper', 'pitch' or
'alpha:A', and q_schedule 'none' or 'B,W' (issue 20; see `nfoc range --help`).)doc")
      .def(py::init([](const std::string& controller, const RobotArg& design,
                       std::optional<RobotArg> plant, bool uncertain, py::object Q, py::object R,
                       std::optional<std::variant<double, std::string>> saturation,
                       const std::string& saturation_model, const std::string& qc,
                       const std::string& precision, const std::string& sdc,
                       const std::string& q_schedule) {
             TwrScenario s;
             s.controller = ParseControllerKind(controller);
             s.design = Robot(design);
             if (uncertain && plant) ThrowInput("uncertain", "give either uncertain or plant");
             if (uncertain) s.plant = UncertainSpec(s.design);
             if (plant) s.plant = Robot(*plant);
             if (!Q.is_none()) s.weights.Q = ToVector(Q, "Q");
             if (!R.is_none()) s.weights.R = ToVector(R, "R");
             if (saturation) s.saturation_V = SaturationVolts(*saturation);
             s.saturation_model = ParseSaturationModel(saturation_model);
             s.qc = ParseQcReading(qc);
             s.precision = ParsePrecision(precision);
             s.sdc = ParseTwrSdc(sdc);
             s.q_schedule = ParseTwrQSchedule(q_schedule);
             s.Validate();
             return s;
           }),
           py::arg("controller") = "nfoc", py::arg("params") = "ev3", py::kw_only(),
           py::arg("plant") = py::none(), py::arg("uncertain") = false, py::arg("Q") = py::none(),
           py::arg("R") = py::none(), py::arg("saturation") = py::none(),
           py::arg("saturation_model") = "augmented", py::arg("qc") = "printed",
           py::arg("precision") = "auto", py::arg("sdc") = "paper", py::arg("q_schedule") = "none")
      .def("describe", &TwrScenario::Describe)
      .def("__repr__",
           [](const TwrScenario& s) { return "<nfoc.twr.Scenario " + s.Describe() + ">"; });

  m.def(
      "run",
      [](const TwrScenario& scenario, double pitch_deg, double pitch_rate_deg_s,
         double reference_deg, double dt, double duration, const std::string& integrator,
         const std::string& hold) {
        TwrRunOptions run = RunOptions(dt, duration, integrator, hold);
        run.pitch_deg = pitch_deg;
        run.pitch_rate_deg_s = pitch_rate_deg_s;
        run.reference_deg = reference_deg;
        std::unique_ptr<TwrExperiment> e = Build(scenario);
        TwrRunResult r;
        {
          py::gil_scoped_release release;
          r = e->Run(run);
        }
        const RunNumerics numerics = r.numerics();
        PySimulation s;
        s.result = std::move(r.sim);
        s.stable = r.stable;
        s.stable_tolerance = std::numeric_limits<double>::quiet_NaN();
        s.verdict = r.verdict;
        s.metrics = MetricsDict(r.metrics);
        if (r.fall) {
          py::dict f;
          f["falls"] = r.fall->falls;
          f["by_s"] = r.fall->by_s;
          f["steps"] = r.fall->steps;
          f["why"] = r.fall->why;
          s.metrics["fall_certificate"] = f;
        }
        if (numerics.max_x6_step) {
          s.metrics["max_x6_step"] = *numerics.max_x6_step;
          s.metrics["x6_step_reversals"] = numerics.x6_step_reversals;
        }
        return s;
      },
      py::arg("scenario"), py::arg("pitch_deg"), py::arg("pitch_rate_deg_s") = 0.0,
      py::arg("reference_deg") = 0.0, py::kw_only(), py::arg("dt") = 1e-3,
      py::arg("duration") = 10.0, py::arg("integrator") = "rk4", py::arg("hold") = "control",
      R"doc(One closed-loop run of the robot from an initial pitch (degrees), judged by the
stability criterion (10 s, |psi| <= 135 deg throughout, |psi(T)| < 1 deg, |psi_dot(T)| < 5
deg/s). x is in error coordinates (x1 = theta - r), SI. Returns nfoc.SimulationResult with
stable, verdict and metrics; a run the controller stopped under a voltage limit has
metrics["fall_certificate"] (falls, by_s, steps, why: nfoc::CertifyFall from where it stopped),
and an augmented plant metrics["max_x6_step"] and ["x6_step_reversals"] (the largest relative
change of x6 over one step past the voltage limit, and the steps that reversed it: above 0.1
the step does not resolve the windup). hold: "control" (the paper's), "rate" (x6's input held
as a rate of x6 past the limit) or "stage" (the law at every RK4 stage: the continuous loop to
fourth order, four updates a step), rk4 only, as `--hold`.)doc");

  m.def(
      "range",
      [](const TwrScenario& scenario, double lo, double hi, double resolution, double scan_step,
         std::optional<double> dt, double min_dt, double duration, unsigned threads,
         std::optional<double> hint, const std::string& hold) {
        TwrRunOptions run =
            RunOptions(dt.value_or(StepLadderOptions{}.first_dt), duration, "rk4", hold);
        RangeSearchOptions search;
        search.lo_deg = lo;
        search.hi_deg = hi;
        search.resolution_deg = resolution;
        search.scan_step_deg = scan_step;
        search.parallel.threads = threads;
        search.hint_deg = hint;
        search.Validate();
        // As the CLI: a given dt is a ladder of one rung, none halves from 1 ms down to min_dt.
        StepLadderOptions ladder;
        if (dt) {
          ladder.first_dt = ladder.min_dt = *dt;
        } else {
          internal::RequirePositive("min_dt", min_dt);
          ladder.min_dt = min_dt;
        }
        RangeLadderResult r;
        {
          py::gil_scoped_release release;
          r = FindStabilisationLimitOverSteps(scenario, run, search, ladder);
        }
        return FromJson(RangeLadderJson(r, scenario, run, search));
      },
      py::arg("scenario"), py::kw_only(), py::arg("lo") = 0.0, py::arg("hi") = 90.0,
      py::arg("resolution") = 0.01, py::arg("scan_step") = 2.5, py::arg("dt") = 1e-3,
      py::arg("min_dt") = StepLadderOptions{}.min_dt, py::arg("duration") = 10.0,
      py::arg("threads") = 0, py::arg("hint") = py::none(), py::arg("hold") = "control",
      R"doc(The largest initial pitch (deg) stabilised, as `nfoc range --dt DT --json` (the same
dict: last_stable_deg, first_unstable_deg, failure_verdict, runs, the precision counts and
peak_abs_x6 of the runs where they apply, steps, ...). dt=None: as `nfoc range --json`, the
search repeated at halved steps from 1 ms until the answer moves by at most the resolution
(not below min_dt). threads=0: every core. hint: a previous answer (deg, within [lo, hi]) that
the first step brackets instead of scanning lo..hi, as `--hint`. hold: as run's.)doc");

  m.def(
      "basin",
      [](const TwrScenario& scenario, std::tuple<double, double, std::size_t> pitch,
         std::tuple<double, double, std::size_t> rate, double dt, double duration,
         unsigned threads) {
        BasinOptions b;
        b.scenario = scenario;
        b.pitch_deg = GridAxis::Linear(std::get<0>(pitch), std::get<1>(pitch), std::get<2>(pitch));
        b.pitch_rate_deg_s =
            GridAxis::Linear(std::get<0>(rate), std::get<1>(rate), std::get<2>(rate));
        b.run = RunOptions(dt, duration, "rk4");
        b.parallel.threads = threads;
        b.Validate();
        BasinMap map;
        {
          py::gil_scoped_release release;
          map = MapBasin(b);
        }
        const auto np = py::ssize_t(map.pitch_values.size()),
                   nr = py::ssize_t(map.rate_values.size());
        py::array_t<bool> stable({nr, np});
        py::array_t<double> settle({nr, np}), stop({nr, np});
        auto st = stable.mutable_unchecked<2>();
        auto se = settle.mutable_unchecked<2>();
        auto sp = stop.mutable_unchecked<2>();
        for (py::ssize_t r = 0; r < nr; ++r)
          for (py::ssize_t p = 0; p < np; ++p) {
            const BasinCell& c = map.cells[std::size_t(r * np + p)];  // pitch fastest
            st(r, p) = c.stable;
            se(r, p) =
                c.settle_time_s ? *c.settle_time_s : std::numeric_limits<double>::quiet_NaN();
            sp(r, p) = c.stop_time_s;
          }
        const nlohmann::json j = BasinJson(map, map.Numerics());
        py::dict d = FromJson(j);
        d["pitch_deg"] = py::cast(map.pitch_values);
        d["pitch_rate_deg_s"] = py::cast(map.rate_values);
        d["stable_map"] = stable;
        d["settle_time_s"] = settle;
        d["stop_time_s"] = stop;
        d["pitch_deg"] = py::module_::import("numpy").attr("asarray")(d["pitch_deg"]);
        d["pitch_rate_deg_s"] = py::module_::import("numpy").attr("asarray")(d["pitch_rate_deg_s"]);
        return d;
      },
      py::arg("scenario"), py::kw_only(),
      py::arg("pitch") = std::make_tuple(-90.0, 90.0, std::size_t(61)),
      py::arg("pitch_rate") = std::make_tuple(-600.0, 600.0, std::size_t(61)), py::arg("dt") = 1e-3,
      py::arg("duration") = 5.0, py::arg("threads") = 0,
      R"doc(Region of attraction over (pitch, pitch rate) grids (lo, hi, count), in degrees, as
`nfoc basin --json` plus the maps: stable_map, settle_time_s (NaN where not stable) and
stop_time_s, each (rate count, pitch count), rows by pitch rate.)doc");

  m.def(
      "montecarlo",
      [](const TwrScenario& scenario, double pitch_deg, std::size_t runs, double spread,
         std::uint64_t seed, std::tuple<double, double> noise, double delay, bool search, double dt,
         double duration, unsigned threads) {
        MonteCarloOptions o;
        o.scenario = scenario;
        o.run = RunOptions(dt, duration, "rk4");
        o.run.pitch_deg = pitch_deg;
        o.runs = runs;
        o.spread = ParameterSpread::Uniform(spread);
        o.seed = seed;
        o.measurement.pitch_noise_deg = std::get<0>(noise);
        o.measurement.pitch_rate_noise_deg_s = std::get<1>(noise);
        o.measurement.delay_steps = DelayInSteps(delay, dt);
        o.search.enabled = search;
        o.parallel.threads = threads;
        o.Validate();
        MonteCarloResult r;
        {
          py::gil_scoped_release release;
          r = RunMonteCarlo(o);
        }
        return FromJson(MonteCarloJson(o, r));
      },
      py::arg("scenario"), py::kw_only(), py::arg("pitch_deg") = 30.0, py::arg("runs") = 100,
      py::arg("spread") = 10.0, py::arg("seed") = 1, py::arg("noise") = std::make_tuple(0.0, 0.0),
      py::arg("delay") = 0.0, py::arg("search") = true, py::arg("dt") = 1e-3,
      py::arg("duration") = 10.0, py::arg("threads") = 0,
      R"doc(Robustness over `runs` robots drawn within +-spread % (M, H, R, m, Kt, Kb, Rm), as
`nfoc montecarlo --json`: success_rate, ci95, worst, max_pitch_95, ... noise = (pitch deg,
pitch rate deg/s) standard deviations; delay in seconds, a multiple of dt.)doc");
}

}  // namespace nfoc::python
