#include "nfoc/twr/controllability_map.hpp"

#include <cmath>
#include <iterator>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {

namespace {

// Big enough for any map, small enough that a typo cannot ask for gigabytes.
constexpr std::size_t kMaxMapPoints = 4000000;

constexpr Eigen::Index kX3 = 2, kX4 = 3, kX6 = 5;

void CheckPlantShape(Eigen::Index n, bool with_x6, std::string_view field) {
  if (with_x6 ? n != 6 : n != 5)
    throw InputError(field, with_x6 ? fmt::format("x6 needs the 6-state augmented plant, got {} "
                                                  "states",
                                                  n)
                                    : fmt::format("expected the 5-state TWR model (or x6 for the "
                                                  "6-state augmented one), got {} states",
                                                  n));
}

}  // namespace

ControllabilityPoint ToPoint(const ControllabilityResult& r, double x3_deg, double x4_deg_s,
                             double x6) {
  ControllabilityPoint p;
  p.x3_deg = x3_deg;
  p.x4_deg_s = x4_deg_s;
  p.x6 = x6;
  p.rank_matlab = r.rank_matlab;
  p.rank_rel = r.rank_rel;
  p.rank_scaled = r.rank_scaled;
  p.sigma_ratio = r.sigma_ratio;
  p.matlab_tolerance_ratio = r.matlab_tolerance_ratio;
  p.sigma_ratio_scaled = r.sigma_ratio_scaled;
  p.pbh_margin = r.pbh_margin;
  return p;
}

ControllabilityMap ComputeControllabilityMap(const PlantFactory& make_plant,
                                             const ControllabilityMapSpec& spec) {
  spec.analysis.Validate();
  spec.x3_deg.Validate("x3_deg");
  spec.x4_deg_s.Validate("x4_deg_s");
  if (spec.x6) spec.x6->Validate("x6");

  const unsigned workers = WorkerCount(spec.parallel);
  std::vector<std::unique_ptr<SdcPlant>> plants;
  for (unsigned w = 0; w < workers; ++w) {
    plants.push_back(make_plant());
    if (!plants.back()) throw InputError("plant", "the plant factory returned no plant");
  }
  const Eigen::Index n = plants.front()->state_dim();
  CheckPlantShape(n, spec.x6.has_value(), "plant");

  ControllabilityMap map;
  map.state_dim = n;
  map.x3_deg = spec.x3_deg.Values();
  map.x4_deg_s = spec.x4_deg_s.Values();
  if (spec.x6) map.x6 = spec.x6->Values();
  const std::size_t inner = std::max<std::size_t>(1, map.x6.size());
  const std::size_t rows = map.x3_deg.size() * map.x4_deg_s.size();
  // Compared by division so the product cannot overflow.
  if (rows > kMaxMapPoints / inner)
    throw InputError("grid",
                     fmt::format("{} x {} x {} points is above the limit of {}", map.x3_deg.size(),
                                 map.x4_deg_s.size(), inner, kMaxMapPoints));
  map.points.resize(rows * inner);

  const Eigen::Index m = plants.front()->input_dim();
  ParallelFor(
      rows,
      [&](std::size_t row, unsigned worker) {
        const SdcPlant& plant = *plants[worker];
        Eigen::MatrixXd A(n, n), B(n, m);
        Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
        const std::size_t i3 = row / map.x4_deg_s.size(), i4 = row % map.x4_deg_s.size();
        x(kX3) = map.x3_deg[i3] * kDegToRad;
        x(kX4) = map.x4_deg_s[i4] * kDegToRad;
        for (std::size_t i6 = 0; i6 < inner; ++i6) {
          const double x6 = map.has_x6() ? map.x6[i6] : 0.0;
          if (map.has_x6()) x(kX6) = x6;
          plant.Factorise(x, A, B);
          if (!A.allFinite() || !B.allFinite())
            throw InputError("grid", fmt::format("A(x), B(x) are not finite at x3 = {:g} deg, "
                                                 "x4 = {:g} deg/s, x6 = {:g}",
                                                 map.x3_deg[i3], map.x4_deg_s[i4], x6));
          map.points[map.index(i3, i4, i6)] = ToPoint(AnalyseControllability(A, B, spec.analysis),
                                                      map.x3_deg[i3], map.x4_deg_s[i4], x6);
        }
      },
      spec.parallel);
  return map;
}

TrajectoryControllability ControllabilityAlongTrajectory(const SdcPlant& plant,
                                                         const Eigen::VectorXd& t,
                                                         const Eigen::MatrixXd& x,
                                                         const ControllabilityOptions& options) {
  options.Validate();
  const Eigen::Index n = plant.state_dim();
  if (n != 5 && n != 6)
    throw InputError("plant", fmt::format("expected a 5- or 6-state TWR plant, got {} states", n));
  if (x.rows() != n)
    throw InputError("trajectory",
                     fmt::format("has {} states per sample, the plant {}", x.rows(), n));
  if (t.size() != x.cols())
    throw InputError("trajectory", fmt::format("has {} times for {} samples", t.size(), x.cols()));
  TrajectoryControllability out;
  out.state_dim = n;
  out.has_x6 = n == 6;
  Eigen::MatrixXd A(n, n), B(n, plant.input_dim());
  for (Eigen::Index k = 0; k < x.cols(); ++k) {
    if (!x.col(k).allFinite() || !std::isfinite(t(k))) {
      ++out.skipped;
      continue;
    }
    plant.Factorise(x.col(k), A, B);
    if (!A.allFinite() || !B.allFinite()) {
      ++out.skipped;
      continue;
    }
    out.t.push_back(t(k));
    out.points.push_back(ToPoint(AnalyseControllability(A, B, options), x(kX3, k) * kRadToDeg,
                                 x(kX4, k) * kRadToDeg, out.has_x6 ? x(kX6, k) : 0.0));
  }
  return out;
}

namespace {

void AppendPoint(std::string& out, const ControllabilityPoint& p, bool with_x6) {
  // 17 significant digits: a point read back is the point computed.
  fmt::format_to(std::back_inserter(out), "{:.17g},{:.17g},", p.x3_deg, p.x4_deg_s);
  if (with_x6) fmt::format_to(std::back_inserter(out), "{:.17g},", p.x6);
  fmt::format_to(std::back_inserter(out), "{},{},{:.6e},{:.6e}\n", p.rank_matlab, p.rank_rel,
                 p.sigma_ratio_scaled, p.pbh_margin);
}

constexpr const char* kTail = "rank_matlab,rank_rel,sigma_ratio_scaled,pbh_margin\n";

}  // namespace

std::string ControllabilityMapCsv(const ControllabilityMap& map) {
  std::string out = map.has_x6() ? "x3_deg,x4_deg_s,x6," : "x3_deg,x4_deg_s,";
  out += kTail;
  out.reserve(out.size() + map.points.size() * 80);
  for (const ControllabilityPoint& p : map.points) AppendPoint(out, p, map.has_x6());
  return out;
}

std::string TrajectoryControllabilityCsv(const TrajectoryControllability& tr) {
  std::string out = tr.has_x6 ? "t,x3_deg,x4_deg_s,x6," : "t,x3_deg,x4_deg_s,";
  out += kTail;
  for (std::size_t k = 0; k < tr.points.size(); ++k) {
    fmt::format_to(std::back_inserter(out), "{:.6f},", tr.t[k]);
    AppendPoint(out, tr.points[k], tr.has_x6);
  }
  return out;
}

}  // namespace nfoc
