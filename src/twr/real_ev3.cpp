#include "real_ev3.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/experiments/parallel.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/twr/range.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc::internal {
namespace {

namespace fs = std::filesystem;

constexpr double kEv3Period = 0.004;  // NXTway-GS's and its EV3 ports' loop
constexpr double kGyroRange = 440.0;  // deg/s, GyroParams' default
constexpr const char* kSection = kRealEv3Section;

// How the controller meets the robot: the sample period (0: at every 1 ms RK4 step, the paper's
// procedure) and whether it sees the EV3's sensors through the EKF.
struct Loop {
  double period = 0.0;
  bool ev3 = false;
};

struct Design {
  const char* label;
  ControllerKind kind;
  SaturationModel model;
};

const Design kLocAugmented{"LOC (augmented)", ControllerKind::kLoc, SaturationModel::kAugmented};
const Design kLocClip{"LOC (clipped)", ControllerKind::kLoc, SaturationModel::kClip};
const Design kNfoc{"NFOC", ControllerKind::kNfoc, SaturationModel::kAugmented};

TwrScenario Make(const Design& d, std::optional<double> volts, const Loop& loop) {
  TwrScenario s;
  s.controller = d.kind;
  s.saturation_V = volts;
  s.saturation_model = d.model;
  // The brick computes in double: an update double cannot certify is one the EV3 cannot make,
  // and the run stops there (counted unstable). It also keeps the windup's multiprecision runs,
  // minutes each, out of this section.
  s.precision.mode = PrecisionMode::kDouble;
  if (loop.ev3) {
    SensorLoopOptions so;
    so.sensors = SensorSet::kEv3;
    so.estimator = EstimatorKind::kEkf;
    so.period_s = loop.period > 0.0 ? loop.period : 1e-3;
    if (volts) so.params.drive.battery_V = *volts;
    s.sensing = so;
    s.sensor_seed = 1;
  }
  return s;
}

// The paper's criterion for every loop: with the EKF the EV3 runs settle inside it (the wheel
// rate is filtered, not differenced, so there is no limit cycle of encoder counts).
TwrRunOptions RunOptions(const Loop& loop) {
  TwrRunOptions r;
  r.sim.dt = 1e-3;
  r.sim.control_period = loop.period;
  r.sim.record = Record::kSummary;
  return r;
}

std::string LoopName(const Loop& loop) {
  if (loop.period == 0.0) return "every 1 ms RK4 step, exact state (the paper's procedure)";
  return fmt::format("{:g} ms zero-order hold, {}", loop.period * 1e3,
                     loop.ev3 ? "EV3 gyro, encoders and duty drive, EKF" : "exact state");
}

std::string Deg(std::optional<double> v) {
  return v ? fmt::format("{:.1f} deg", *v) : std::string("none");
}

struct Job {
  TwrScenario scenario;
  TwrRunOptions run;
  std::optional<double> range;
};

class Jobs {
 public:
  // The index of the search for (design, volts, loop), shared by every row that needs it.
  std::size_t Add(const Design& d, std::optional<double> volts, const Loop& loop) {
    const std::string key =
        fmt::format("{}|{}|{}|{}", d.label, volts ? *volts : 0.0, loop.period, loop.ev3);
    auto [it, fresh] = index_.try_emplace(key, jobs_.size());
    if (fresh) jobs_.push_back({Make(d, volts, loop), RunOptions(loop), std::nullopt});
    return it->second;
  }
  void Run(const ReproduceOptions& o) {
    RangeSearchOptions search;
    search.lo_deg = 0.0;
    search.hi_deg = 90.0;
    search.resolution_deg = o.quick ? 2.0 : 0.1;
    search.scan_step_deg = o.quick ? 10.0 : 2.5;
    search.parallel.threads = 1;  // each search on one worker, the searches side by side
    resolution_ = search.resolution_deg;
    scan_ = search.scan_step_deg;
    // Searches side by side, one worker each (as the paper's ranges): the answer of each does not
    // depend on the thread count, nor the noise of a run (seeded from its initial pitch).
    ParallelOptions outer;
    outer.threads = o.threads;
    outer.progress_label = "ev3 ranges";
    ParallelFor(
        jobs_.size(),
        [&](std::size_t i, unsigned) {
          Job& j = jobs_[i];
          j.range =
              FindStabilisationLimit(MakeTwrProbe(j.scenario, j.run, 1), search).last_stable_deg;
        },
        outer);
  }
  std::optional<double> operator[](std::size_t i) const { return jobs_[i].range; }
  std::string Search() const {
    return fmt::format(
        "searched 0-90 deg, scan {:g} deg, resolution {:g} deg; 10 s runs, RK4 "
        "substeps of 1 ms; the controller computes in double",
        scan_, resolution_);
  }

 private:
  std::vector<Job> jobs_;
  std::map<std::string, std::size_t> index_;
  double resolution_ = 0.0, scan_ = 0.0;
};

// Records, at every control sample, the truth and the estimate the controller ran on.
class EstimateTrace final : public ControllerWrapper {
 public:
  EstimateTrace(Controller& loop, const SensedController& sensed, double period)
      : ControllerWrapper(loop), sensed_(sensed), period_(period) {}
  bool Compute(const ConstVecRef& x, VecRef u) override {
    const bool ok = inner_.Compute(x, u);
    const Eigen::VectorXd& e = sensed_.last_estimate();
    csv += fmt::format("{:.4f},{:.5g},{:.5g},{:.5g},{:.5g}\n", static_cast<double>(k_) * period_,
                       x(2) * kRadToDeg, e(2) * kRadToDeg, x(3) * kRadToDeg, e(3) * kRadToDeg);
    ++k_;
    return ok;
  }
  void Reset() override {
    inner_.Reset();
    csv = "# t_s,psi_deg,psi_hat_deg,psi_dot_deg_s,psi_dot_hat_deg_s\n";
    k_ = 0;
  }
  std::string csv;

 private:
  const SensedController& sensed_;
  double period_;
  long k_ = 0;
};

}  // namespace

RealEv3Section MeasureRealEv3(const ReproduceOptions& o) {
  RealEv3Section out;
  Jobs jobs;
  const Loop ev3{kEv3Period, true}, ideal{kEv3Period, false}, per_step{};
  const Design designs[] = {kLocAugmented, kLocClip, kNfoc};
  const double batteries[] = {8.3, 6.5};
  std::size_t table[2][3][3];
  for (int b = 0; b < 2; ++b)
    for (int d = 0; d < 3; ++d) {
      table[b][d][0] = jobs.Add(designs[d], batteries[b], ev3);
      table[b][d][1] = jobs.Add(designs[d], batteries[b], ideal);
      table[b][d][2] = jobs.Add(designs[d], batteries[b], per_step);
    }
  const double periods_ms[] = {1, 2, 4, 8, 16};
  const Design swept[] = {kLocAugmented, kNfoc};
  std::size_t sweep[2][2][5];  // [design][unlimited, 8.3 V][period]
  for (int d = 0; d < 2; ++d)
    for (int v = 0; v < 2; ++v)
      for (int p = 0; p < 5; ++p)
        sweep[d][v][p] = jobs.Add(swept[d], v ? std::optional<double>(8.3) : std::nullopt,
                                  Loop{periods_ms[p] * 1e-3, false});
  jobs.Run(o);

  // The ranges at a battery, one row per design.
  for (int b = 0; b < 2; ++b)
    for (int d = 0; d < 3; ++d) {
      Claim c;
      c.id = fmt::format("ev3-range-{}-{:g}V",
                         d == 0   ? "loc-augmented"
                         : d == 1 ? "loc-clip"
                                  : "nfoc",
                         batteries[b]);
      c.section = kSection;
      c.claim = fmt::format("{} on the EV3 at {:g} V{}: the largest initial pitch stabilised",
                            designs[d].label, batteries[b], b ? " (a tired battery)" : "");
      c.paper = "not studied (exact state, continuous control, 48 V)";
      c.ours = fmt::format("EV3 sensors, 4 ms: {}; exact state, 4 ms: {}; every 1 ms step: {}",
                           Deg(jobs[table[b][d][0]]), Deg(jobs[table[b][d][1]]),
                           Deg(jobs[table[b][d][2]]));
      c.settings =
          fmt::format("{}; the limit lambda = the battery, {:g} V; {}; {}; {}; {}; noise seed 1",
                      Make(designs[d], batteries[b], ev3).Describe(), batteries[b], LoopName(ev3),
                      LoopName(ideal), LoopName(per_step), jobs.Search());
      c.verdict = "ours: the robot as it really is, beside the paper's idealisation";
      c.outcome = ClaimOutcome::kOursOnly;
      if (d == 2 && b == 0) c.figures = {"ev3_estimate"};
      out.claims.push_back(std::move(c));
    }

  // How the range falls with the period: one figure, and the paper's two unlimited ranges set
  // against the 4 ms ones.
  std::string dat =
      "# period_ms,loc_unlimited,nfoc_unlimited,loc_8.3V,nfoc_8.3V (deg; nan: none)\n";
  std::string rows;
  for (int p = 0; p < 5; ++p) {
    dat += fmt::format("{:g}", periods_ms[p]);
    for (int v = 0; v < 2; ++v)
      for (int d = 0; d < 2; ++d) {
        const auto r = jobs[sweep[d][v][p]];
        dat += r ? fmt::format(",{:.2f}", *r) : std::string(",nan");
      }
    dat += "\n";
    rows += fmt::format("{}{:g} ms: LOC {} / NFOC {} unlimited, {} / {} at 8.3 V", p ? "; " : "",
                        periods_ms[p], Deg(jobs[sweep[0][0][p]]), Deg(jobs[sweep[1][0][p]]),
                        Deg(jobs[sweep[0][1][p]]), Deg(jobs[sweep[1][1][p]]));
  }
  out.data.push_back({"ev3_period.dat", dat});
  out.figures.push_back(
      {"ev3_period",
       "set datafile separator ','\nset grid\nset key bottom left\nset logscale x 2\nset xlabel "
       "'control period [ms]'\n"
       "set ylabel 'largest initial pitch stabilised [deg]'\nset title 'On a real EV3: the "
       "range against the sample period (exact state)'\nset datafile missing 'nan'\n"
       "plot 'ev3_period.dat' using 1:2 with linespoints lw 2 title 'LOC, unlimited', "
       "'' using 1:3 with linespoints lw 2 title 'NFOC, unlimited', "
       "'' using 1:4 with linespoints lw 2 dt 2 title 'LOC (augmented), 8.3 V', "
       "'' using 1:5 with linespoints lw 2 dt 2 title 'NFOC, 8.3 V'\n",
       900, 600});
  {
    Claim c;
    c.id = "ev3-period";
    c.section = kSection;
    c.claim = "How far the range falls as the control period grows (1-16 ms)";
    c.paper = "not studied";
    c.ours = rows;
    c.settings = fmt::format(
        "zero-order hold at each period, exact state, LOC continuous K_l, "
        "NFOC the frozen CARE per sample; {}",
        jobs.Search());
    c.verdict = "ours";
    c.outcome = ClaimOutcome::kOursOnly;
    c.figures = {"ev3_period"};
    out.claims.push_back(std::move(c));
  }
  const struct {
    const char* id;
    const char* what;
    double paper;
    std::size_t job;
  } sampled[] = {{"range-nfoc-4ms", "NFOC stabilisation range, sampled at the EV3's 4 ms", 87.2,
                  sweep[1][0][2]},
                 {"range-loc-4ms", "LOC stabilisation range, sampled at the EV3's 4 ms", 65.7,
                  sweep[0][0][2]}};
  for (const auto& s : sampled) {
    Claim c;
    c.id = s.id;
    c.section = "Sec. 4.2";
    c.claim = s.what;
    c.paper = fmt::format("{:.1f} deg", s.paper);
    c.ours = Deg(jobs[s.job]);
    c.settings =
        fmt::format("no voltage limit, 4 ms zero-order hold, exact state; {}", jobs.Search());
    const double tol = o.quick ? 2.0 : 0.1;  // the search's resolution
    if (!jobs[s.job]) {
      c.verdict = "not reproduced: unstable from the smallest angle searched";
      c.outcome = ClaimOutcome::kNotReproducible;
      c.reason = "unstable from 0 deg";
    } else {
      const double diff = *jobs[s.job] - s.paper;
      const bool match = std::abs(diff) <= tol + 1e-9;
      c.verdict = fmt::format(
          "{} The paper never states whether it simulated a sampled "
          "controller; this row asks what its range is if it did, at 4 ms",
          match ? fmt::format("matches (within {:g} deg).", tol)
                : fmt::format("differs by {:+.1f} deg.", diff));
      c.outcome = match ? ClaimOutcome::kMatches : ClaimOutcome::kDiffers;
      if (!match)
        c.reason =
            fmt::format("{} sampled at 4 ms against the paper's {:.1f} deg", c.ours, s.paper);
    }
    c.figures = {"ev3_period"};
    out.claims.push_back(std::move(c));
  }

  // The share of each capture range whose run the gyro cannot report: unlimited, per 1 ms step
  // (the paper's runs), on a grid from 0 to the range.
  for (int d = 0; d < 2; ++d) {
    const auto range = jobs[sweep[d][0][0]];  // 1 ms: the paper's procedure
    Claim c;
    c.id = fmt::format("ev3-gyro-{}", d ? "nfoc" : "loc");
    c.section = kSection;
    c.claim = fmt::format(
        "{}: the share of its capture range whose run exceeds the gyro's "
        "+-{:g} deg/s",
        d ? "NFOC" : "LOC", kGyroRange);
    c.paper = "not studied (the paper's robot sees its exact state)";
    c.outcome = ClaimOutcome::kOursOnly;
    c.verdict = "ours: those runs need a rate the EV3 gyro cannot report";
    if (!range) {
      c.ours = "no capture range";
    } else {
      const double step = o.quick ? 5.0 : 1.0;
      std::vector<double> pitches;
      for (double p = step; p <= *range + 1e-9; p += step) pitches.push_back(p);
      std::vector<double> peaks(pitches.size(), 0.0);
      const TwrScenario s = Make(swept[d], std::nullopt, per_step);
      ParallelOptions par;
      par.threads = o.threads;
      std::vector<std::unique_ptr<TwrExperiment>> pool(WorkerCount(par));
      ParallelFor(
          pitches.size(),
          [&](std::size_t i, unsigned w) {
            if (!pool[w]) pool[w] = TwrExperiment::Build(s, nullptr);
            if (!pool[w]) return;
            TwrRunOptions r = RunOptions(per_step);
            r.pitch_deg = pitches[i];
            peaks[i] = pool[w]->Run(r).metrics.peak_pitch_rate_deg_s;
          },
          par);
      std::size_t over = 0;
      double first_over = 0.0;
      for (std::size_t i = 0; i < pitches.size(); ++i)
        if (peaks[i] > kGyroRange) {
          if (over == 0) first_over = pitches[i];
          ++over;
        }
      const double share = pitches.empty() ? 0.0 : static_cast<double>(over) / pitches.size();
      c.ours = fmt::format(
          "{:.0f} % ({} of {} runs from {:g} to {:.1f} deg){}; peak {:.0f} "
          "deg/s from {:g} deg",
          100 * share, over, pitches.size(), step, *range,
          over ? fmt::format(", from {:g} deg up", first_over) : std::string(),
          peaks.empty() ? 0.0 : peaks.back(), pitches.empty() ? 0.0 : pitches.back());
      c.settings = fmt::format("{}, {}; one run every {:g} deg up to the range {}", s.Describe(),
                               LoopName(per_step), step, Deg(range));
    }
    out.claims.push_back(std::move(c));
  }

  // One 4 ms NFOC run on the EV3 at 8.3 V, the EKF's estimate beside the truth, from inside
  // its range (at 80 % of it, in whole degrees).
  {
    const auto nfoc_range = jobs[table[0][2][0]];
    const double pitch = nfoc_range ? std::max(1.0, std::floor(0.8 * *nfoc_range)) : 1.0;
    const TwrScenario s = Make(kNfoc, 8.3, ev3);
    CareSummary why;
    auto e = TwrExperiment::Build(s, &why);
    if (!e) throw InputError("design", why.BriefReport());
    TwrRunOptions r = RunOptions(ev3);
    r.pitch_deg = pitch;
    r.sim.duration = 3.0;
    EstimateTrace trace(e->loop_controller(), *e->sensed(), kEv3Period);
    e->SeedSensors(e->RunSeed(r));
    RunTwr(e->plant(), trace, r);
    out.data.push_back({"ev3_estimate.csv", trace.csv});
    out.figures.push_back(
        {"ev3_estimate",
         fmt::format("set datafile separator ','\nset grid\nset xlabel 't [s]'\n"
                     "set multiplot layout 3,1 title 'On a real EV3: NFOC at 8.3 V from {:g} "
                     "deg, 4 ms, the EKF on the EV3 gyro and encoders'\n"
                     "set ylabel 'pitch x_3 [deg]'\nplot 'ev3_estimate.csv' using 1:2 with "
                     "lines lw 2 title 'truth', '' using 1:3 with lines lw 1.5 dt 2 title "
                     "'estimate'\nset ylabel 'pitch rate x_4 [deg/s]'\nplot "
                     "'ev3_estimate.csv' using 1:4 with lines lw 2 title 'truth', '' using 1:5 "
                     "with lines lw 1.5 dt 2 title 'estimate'\nset ylabel 'estimate - truth "
                     "[deg, deg/s]'\nplot 'ev3_estimate.csv' using 1:($3-$2) with lines lw "
                     "1.5 title 'pitch', '' using 1:($5-$4) with lines lw 1 title 'pitch "
                     "rate'\nunset multiplot\n",
                     pitch),
         1000, 900});
  }
  return out;
}

}  // namespace nfoc::internal
