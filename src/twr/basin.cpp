#include "nfoc/twr/basin.hpp"

#include <cmath>
#include <filesystem>
#include <memory>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {

namespace fs = std::filesystem;

bool BasinOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::FirstError(scenario)) return e;
    if (FieldError e = pitch_deg.Check("pitch-range")) return e;
    if (FieldError e = pitch_rate_deg_s.Check("pitch-rate-range")) return e;
    if (pitch_deg.spacing != GridAxis::Spacing::kLinear ||
        pitch_rate_deg_s.spacing != GridAxis::Spacing::kLinear)
      return FieldError{"pitch-range", "basin grids are linear"};
    if (pitch_deg.count * pitch_rate_deg_s.count > 4000000)
      return FieldError{"pitch-range", "the grid may have at most 4e6 cells"};
    if (FieldError e = internal::FirstError(run.sim)) return e;
    if (FieldError e = internal::FirstError(run.criterion)) return e;
    // Every grid pitch is a run's start (the axis is linear, so its ends bound it).
    if (FieldError e = run.criterion.CheckInitialPitch(pitch_deg.lo, "pitch-range")) return e;
    if (FieldError e = run.criterion.CheckInitialPitch(pitch_deg.hi, "pitch-range")) return e;
    return {};
  };
  return internal::ReportValid(check(), why);
}

void BasinOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

double BasinMap::PitchDeg(std::size_t cell) const {
  return pitch_values[cell % pitch_values.size()];
}

double BasinMap::PitchRateDegS(std::size_t cell) const {
  return rate_values[cell / pitch_values.size()];
}

std::size_t BasinMap::StableCount() const {
  std::size_t n = 0;
  for (const BasinCell& c : cells) n += c.stable ? 1 : 0;
  return n;
}

RunNumerics BasinMap::Numerics() const {
  RunNumerics total;
  for (const BasinCell& c : cells) total.Add(c.numerics);
  return total;
}

std::vector<std::size_t> BasinShare(std::size_t cells, int share, int shares) {
  if (shares < 1 || share < 0 || share >= shares)
    throw InputError("share",
                     fmt::format("expected 0 <= share < shares, got {} of {}", share, shares));
  std::vector<std::size_t> out;
  for (std::size_t i = static_cast<std::size_t>(share); i < cells;
       i += static_cast<std::size_t>(shares))
    out.push_back(i);
  return out;
}

BasinCell RunBasinCell(TwrExperiment& experiment, const BasinOptions& options, double pitch_deg,
                       double pitch_rate_deg_s) {
  TwrRunOptions run = options.run;
  run.pitch_deg = pitch_deg;
  run.pitch_rate_deg_s = pitch_rate_deg_s;
  run.sim.record = Record::kSummary;  // a cell needs the last time |psi| >= 1 deg, not x, u, v
  auto* nfoc = dynamic_cast<NfocController*>(&experiment.controller());
  const long fallbacks_before = nfoc ? nfoc->stats().warm_fallbacks : 0;
  const TwrRunResult r = experiment.Run(run);
  BasinCell c;
  c.stable = r.stable;
  c.status = r.sim.status;
  c.stop_time_s = r.sim.stop_time;
  c.fallbacks = nfoc ? nfoc->stats().warm_fallbacks - fallbacks_before : 0;
  c.numerics = r.numerics();
  if (r.stable) {
    // The last sample with |psi| >= final_pitch_deg (RunTwr's threshold on summary row 1);
    // sample k is at k dt exactly, as Trajectory::t(k) was.
    const Eigen::Index last = r.sim.summary.rows[1].last_at_or_above;
    const Eigen::Index size = r.sim.summary.samples;
    c.settle_time_s =
        last < 0 ? 0.0
                 : static_cast<double>(std::min<Eigen::Index>(last + 1, size - 1)) * run.sim.dt;
  }
  return c;
}

BasinMap MapBasin(const BasinOptions& options, const std::vector<std::size_t>& only) {
  options.Validate();
  // One experiment per worker; Simulate resets the controller at the start of every run.
  std::vector<std::unique_ptr<TwrExperiment>> pool(WorkerCount(options.parallel));
  CareSummary why;
  pool[0] = TwrExperiment::Build(options.scenario, &why);
  if (!pool[0]) throw InputError("design", "no stabilising controller: " + why.BriefReport());
  GridMap<BasinCell> grid = MapGrid<BasinCell>(
      options.pitch_deg, options.pitch_rate_deg_s,
      [&](double pitch_deg, double pitch_rate_deg_s, unsigned worker) {
        auto& e = pool[worker];
        if (!e) e = TwrExperiment::Build(options.scenario, nullptr);
        return RunBasinCell(*e, options, pitch_deg, pitch_rate_deg_s);
      },
      options.parallel, only);
  BasinMap map;
  map.options = options;
  map.pitch_values = std::move(grid.first_values);
  map.rate_values = std::move(grid.second_values);
  map.cells = std::move(grid.cells);
  return map;
}

std::string BasinCsv(const BasinMap& map) {
  std::string out =
      "pitch_deg,pitch_rate_deg_s,stable,status,stop_time_s,settle_time_s,fallbacks\n";
  for (std::size_t i = 0; i < map.size(); ++i) {
    const BasinCell& c = map.cells[i];
    out += fmt::format("{},{},{},{},{},{},{}\n", map.PitchDeg(i), map.PitchRateDegS(i),
                       c.stable ? 1 : 0, ToString(c.status), c.stop_time_s,
                       c.settle_time_s ? fmt::format("{}", *c.settle_time_s) : std::string(),
                       c.fallbacks);
  }
  return out;
}

std::optional<double> PaperRangeDeg(const TwrScenario& s) {
  if (s.plant) return std::nullopt;  // the paper's ranges are for the nominal robot
  const bool nfoc = s.controller == ControllerKind::kNfoc;
  if (!s.saturation_V) return nfoc ? 87.2 : 65.7;
  if (*s.saturation_V == kMaxonEc60Volts) return nfoc ? 88.0 : 56.3;
  return std::nullopt;
}

std::string BasinGridDat(const BasinMap& map) {
  // Value: settle time for a stable run, -1 for an unstable one (drawn in grey).
  const BasinOptions& o = map.options;
  std::string grid;
  for (std::size_t j = 0; j < o.pitch_rate_deg_s.count; ++j) {
    for (std::size_t i = 0; i < o.pitch_deg.count; ++i) {
      const BasinCell& c = map.cells[j * o.pitch_deg.count + i];
      grid += fmt::format("{:.10g} {:.10g} {:.6g}\n", map.pitch_values[i], map.rate_values[j],
                          c.stable && c.settle_time_s ? *c.settle_time_s : -1.0);
    }
    grid += "\n";
  }
  return grid;
}

std::string BasinColourScale(const BasinOptions& o) {
  const double tmax = o.run.sim.duration;
  return fmt::format(
      "set cblabel 'time to settle within {:g} deg [s] (grey: not stabilised)'\n"
      "set cbrange [-1:{}]\n"
      "set palette defined (-1 '#bbbbbb', -0.001 '#bbbbbb', 0 '#0d0887', {} '#f0f921')\n",
      o.run.criterion.final_pitch_deg, tmax, tmax);
}

std::string WriteBasin(const BasinMap& map, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError("out", fmt::format("cannot create '{}': {}", dir, ec.message()));
  WriteFileAtomically((fs::path(dir) / "basin.csv").string(), BasinCsv(map), "out");
  WriteFileAtomically((fs::path(dir) / "basin_grid.dat").string(), BasinGridDat(map), "out");

  const BasinOptions& o = map.options;
  const double tmax = o.run.sim.duration;
  std::string marks;
  if (const auto range = PaperRangeDeg(o.scenario))
    marks = fmt::format(
        "set arrow from {0},graph 0 to {0},graph 1 nohead dt 2 lw 2 lc rgb 'black' front\n"
        "set arrow from -{0},graph 0 to -{0},graph 1 nohead dt 2 lw 2 lc rgb 'black' front\n"
        "set label 'paper: +-{0:g} deg at zero rate' at {0},graph 1.02 center front\n",
        *range);
  const std::string body = fmt::format(
      "set title {} noenhanced\n"
      "set xlabel 'initial pitch x3 [deg]'\nset ylabel 'initial pitch rate x4 [deg/s]'\n"
      "set xrange [{}:{}]\nset yrange [{}:{}]\n"
      "{}{}plot 'basin_grid.dat' using 1:2:3 with image notitle\n",
      GnuplotQuote(fmt::format("region of attraction: {}, dt {:g} s, {:g} s runs, {} of {} stable",
                               o.scenario.Describe(), o.run.sim.dt, tmax, map.StableCount(),
                               map.size())),
      o.pitch_deg.lo, o.pitch_deg.hi, o.pitch_rate_deg_s.lo, o.pitch_rate_deg_s.hi,
      BasinColourScale(o), marks);
  const GnuplotResult g = RenderGnuplot(body, (fs::path(dir) / "basin").string());
  return g.ok() ? std::string() : g.message;
}

}  // namespace nfoc
