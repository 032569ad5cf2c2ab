#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <system_error>
#include <thread>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/basin.hpp"
#include "nfoc/twr/sweep_json.hpp"
#include "process_group.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {

namespace {

// A cell travels between ranks as five doubles.
constexpr std::size_t kCellWords = 5;

void Pack(const BasinCell& c, std::vector<double>& out) {
  out.push_back(c.stable ? 1.0 : 0.0);
  out.push_back(static_cast<double>(static_cast<int>(c.status)));
  out.push_back(c.stop_time_s);
  out.push_back(c.settle_time_s ? *c.settle_time_s : std::numeric_limits<double>::quiet_NaN());
  out.push_back(static_cast<double>(c.fallbacks));
}

BasinCell Unpack(const double* w) {
  BasinCell c;
  c.stable = w[0] != 0.0;
  c.status = static_cast<RunStatus>(static_cast<int>(w[1]));
  c.stop_time_s = w[2];
  if (!std::isnan(w[3])) c.settle_time_s = w[3];
  c.fallbacks = static_cast<long>(w[4]);
  return c;
}

}  // namespace

Command AddBasin(CLI::App& app) {
  struct Opts {
    ScenarioOptions scenario;
    SamplingOptions sampling;
    std::string pitch_range = "-90:90:61", rate_range = "-600:600:61", out;
    double dt = 1e-3, duration = 5.0;
    unsigned threads = 0;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "basin",
      "region of attraction: one run per initial (pitch, pitch rate) on a grid, as CSV and an "
      "image; under mpirun the grid is split across the ranks");
  o->scenario.Add(*sub);
  o->sampling.Add(*sub);
  sub->add_option("--pitch-range", o->pitch_range, "initial pitch grid A:B:N [deg]")
      ->capture_default_str();
  sub->add_option("--pitch-rate-range", o->rate_range, "initial pitch-rate grid A:B:N [deg/s]")
      ->capture_default_str();
  sub->add_option("--dt", o->dt, "step [s]")->capture_default_str();
  sub->add_option("--duration", o->duration, "length of each run [s]")->capture_default_str();
  sub->add_option("--threads", o->threads,
                  "worker threads per process (0: the machine's cores shared among the processes "
                  "on it)")
      ->capture_default_str();
  sub->add_option("--out", o->out, "directory for basin.csv, basin_grid.dat, basin.png/svg")
      ->required()
      ->check(NonEmpty());
  sub->add_flag("--json", o->json, "print the summary as JSON");
  return [o]() {
    BasinOptions b;
    b.scenario = o->scenario.Build();
    b.pitch_deg = ParseGridAxis(o->pitch_range, "--pitch-range", GridAxis::Spacing::kLinear);
    b.pitch_rate_deg_s =
        ParseGridAxis(o->rate_range, "--pitch-rate-range", GridAxis::Spacing::kLinear);
    b.run.sim.dt = o->dt;
    b.run.sim.duration = o->duration;
    o->sampling.Apply(o->scenario, b.scenario, b.run.sim);
    AsFlag("pitch-range", "--pitch-range", [&] { b.Validate(); });
    // An unwritable --out is found before the sweep, not after it.
    if (std::error_code ec; !std::filesystem::create_directories(o->out, ec) && ec)
      throw InputError("--out", fmt::format("cannot create '{}': {}", o->out, ec.message()));
    const ProcessGroup group;  // after validation: every rank refuses bad input the same way
    b.parallel.threads = o->threads > 0
                             ? o->threads
                             : std::max(1u, std::thread::hardware_concurrency() /
                                                static_cast<unsigned>(group.local_size()));
    if (group.is_root()) b.parallel.progress_label = "basin";

    const std::size_t total = b.pitch_deg.count * b.pitch_rate_deg_s.count;
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::size_t> mine = BasinShare(total, group.rank(), group.size());
    BasinMap map = MapBasin(b, mine);
    std::vector<double> packed;
    packed.reserve(mine.size() * kCellWords);
    for (std::size_t i : mine) Pack(map.cells[i], packed);
    const auto gathered = group.GatherToRoot(packed);
    // Per-cell precision counts vary in length: each process sends its share's total instead.
    RunNumerics mine_total;
    for (std::size_t i : mine) mine_total.Add(map.cells[i].numerics);
    const auto gathered_numerics = group.GatherToRoot(PackNumerics(mine_total));
    if (!group.is_root()) return 0;
    RunNumerics numerics;
    for (const auto& w : gathered_numerics) numerics.Add(UnpackNumerics(w));
    for (int r = 0; r < group.size(); ++r) {
      const std::vector<std::size_t> share = BasinShare(total, r, group.size());
      const std::vector<double>& w = gathered[static_cast<std::size_t>(r)];
      if (w.size() != share.size() * kCellWords)
        throw std::runtime_error(
            fmt::format("rank {} sent {} words for {} cells", r, w.size(), share.size()));
      for (std::size_t k = 0; k < share.size(); ++k)
        map.cells[share[k]] = Unpack(w.data() + k * kCellWords);
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::string figure_problem = WriteBasin(map, o->out);

    long fallbacks = 0;
    for (const BasinCell& c : map.cells) fallbacks += c.fallbacks;
    const std::optional<double> paper = PaperRangeDeg(b.scenario);
    if (o->json) {
      // The summary the Python module gives too, plus this run's processes and files.
      nlohmann::json j = BasinJson(map, numerics);
      j["processes"] = group.size();
      j["threads_per_process"] = b.parallel.threads;
      j["wall_s"] = seconds;
      j["csv"] = (std::filesystem::path(o->out) / "basin.csv").string();
      j["figure_problem"] = figure_problem;
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << fmt::format(
          "{}; criterion: {}\n  {} x {} grid: {} of {} initial states stabilised ({:.1f} %)\n"
          "  {} process(es) x {} thread(s), {:.1f} s; NFOC warm-path fallbacks: {}\n"
          "  written: {}/basin.csv, basin_grid.dat{}\n",
          b.scenario.Describe(), b.run.criterion.Describe(), b.pitch_deg.count,
          b.pitch_rate_deg_s.count, map.StableCount(), map.size(),
          100.0 * static_cast<double>(map.StableCount()) / static_cast<double>(map.size()),
          group.size(), b.parallel.threads, seconds, fallbacks, o->out,
          figure_problem.empty() ? ", basin.png, basin.svg" : "");
      if (const std::string n = DescribeRunNumerics(numerics); !n.empty())
        std::cout << "  over the cells' runs: " << n << "\n";
      if (paper)
        std::cout << fmt::format("  the paper's single-angle range, marked: {:.1f} deg\n", *paper);
      if (!figure_problem.empty()) std::cout << "  no figure: " << figure_problem << "\n";
    }
    return 0;
  };
}

}  // namespace nfoc::cli
