#include "nfoc/experiments/range_search.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

bool RangeSearchOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::CheckFinite("lo", lo_deg)) return e;
    if (FieldError e = internal::CheckFinite("hi", hi_deg)) return e;
    if (!(hi_deg > lo_deg))
      return FieldError{"hi", fmt::format("must exceed lo ({} <= {})", hi_deg, lo_deg)};
    if (FieldError e = internal::CheckPositive("resolution", resolution_deg)) return e;
    if (FieldError e = internal::CheckPositive("scan_step", scan_step_deg)) return e;
    if (scan_step_deg < resolution_deg)
      return FieldError{"scan_step", "must be at least the resolution"};
    if (hint_deg && ascend) return FieldError{"hint", "cannot be given with ascend"};
    if (hint_deg) {
      if (FieldError e = internal::CheckFinite("hint", *hint_deg)) return e;
      if (*hint_deg < lo_deg || *hint_deg > hi_deg)
        return FieldError{"hint", fmt::format("must lie in [lo, hi] = [{}, {}]", lo_deg, hi_deg)};
    }
    if ((hi_deg - lo_deg) / resolution_deg > 1e7)
      return FieldError{"resolution", "gives more than 1e7 grid points"};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void RangeSearchOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

namespace {

RangeResult Search(const StabilityProbe& probe, const RangeSearchOptions& o) {
  RangeResult result;
  // Grid points are lo + i * resolution, computed from integers so they print exactly.
  const double res = o.resolution_deg;
  const auto grid_max = static_cast<long>(std::floor((o.hi_deg - o.lo_deg) / res + 1e-9));
  const auto scan_stride = std::max(1L, std::lround(o.scan_step_deg / res));
  // lo + i res can round an ulp past hi (lo 0.3, res 0.1, hi 135): the grid ends at hi, which the
  // caller may have chosen as the last start its probe accepts.
  auto at = [&](long i) { return std::min(o.hi_deg, o.lo_deg + static_cast<double>(i) * res); };

  // Each grid point runs at most once: the hint's widening keeps one end of the last bracket.
  std::map<long, RangeProbe> known;
  auto run = [&](const std::vector<long>& points, const ParallelOptions& parallel) {
    std::vector<long> missing;
    for (long i : points)
      if (!known.count(i) && std::find(missing.begin(), missing.end(), i) == missing.end())
        missing.push_back(i);
    std::vector<RangeProbe> got(missing.size());
    ParallelFor(
        missing.size(), [&](std::size_t k, unsigned w) { got[k] = probe(at(missing[k]), w); },
        parallel);
    for (std::size_t k = 0; k < missing.size(); ++k) {
      result.probes.push_back(got[k]);
      known.emplace(missing[k], got[k]);
    }
    std::vector<RangeProbe> out;
    for (long i : points) out.push_back(known.at(i));
    return out;
  };

  long good = 0, bad = 0;
  std::string bad_verdict;
  if (o.ascend) {
    for (long i = 0; i <= grid_max; i += 2) {
      std::vector<long> pair = {i};
      if (i + 1 <= grid_max) pair.push_back(i + 1);
      const std::vector<RangeProbe> got = run(pair, o.parallel);
      for (std::size_t k = 0; k < got.size(); ++k) {
        if (got[k].stable) continue;
        if (pair[k] == 0) {
          result.first_unstable_deg = at(0);
        } else {
          result.last_stable_deg = at(pair[k] - 1);
          result.first_unstable_deg = at(pair[k]);
        }
        result.failure_verdict = got[k].verdict;
        if (k == 0 && got.size() == 2 && got[1].stable)
          result.stable_above_failure.push_back(got[1].pitch_deg);
        return result;
      }
    }
    result.last_stable_deg = at(grid_max);
    return result;
  }
  if (o.hint_deg) {
    // Bracket around the hint: widen each side until it holds, so the hint only saves work.
    const long h = std::clamp(std::lround((*o.hint_deg - o.lo_deg) / res), 0L, grid_max);
    long width = std::max(2L, std::lround(0.25 / res));
    long lo_i = std::max(0L, h - width), hi_i = std::min(grid_max, h + width);
    for (;;) {
      const std::vector<RangeProbe> got = run({lo_i, hi_i}, o.parallel);
      const bool lo_ok = got[0].stable || lo_i == 0;
      const bool hi_ok = !got[1].stable || hi_i == grid_max;
      if (lo_ok && hi_ok) {
        if (!got[0].stable) {  // even lo fails
          result.first_unstable_deg = at(lo_i);
          result.failure_verdict = got[0].verdict;
          return result;
        }
        if (got[1].stable) {  // even hi holds
          result.last_stable_deg = at(hi_i);
          return result;
        }
        good = lo_i;
        bad = hi_i;
        bad_verdict = got[1].verdict;
        break;
      }
      width *= 2;
      if (!lo_ok) {
        hi_i = lo_i;  // lo failed: the boundary is below it
        lo_i = std::max(0L, lo_i - width);
      } else {
        lo_i = hi_i;  // hi held: the boundary is above it
        hi_i = std::min(grid_max, hi_i + width);
      }
    }
  } else {
    std::vector<long> scan;
    for (long i = 0; i < grid_max; i += scan_stride) scan.push_back(i);
    scan.push_back(grid_max);
    const std::vector<RangeProbe> scanned = run(scan, o.parallel);

    std::size_t first_fail = scan.size();
    for (std::size_t k = 0; k < scan.size(); ++k)
      if (!scanned[k].stable) {
        first_fail = k;
        break;
      }
    if (first_fail == scan.size()) {
      result.last_stable_deg = at(grid_max);
      return result;
    }
    for (std::size_t k = first_fail + 1; k < scan.size(); ++k)
      if (scanned[k].stable) result.stable_above_failure.push_back(scanned[k].pitch_deg);
    if (first_fail == 0) {
      result.first_unstable_deg = at(scan[0]);
      result.failure_verdict = scanned[0].verdict;
      return result;
    }
    good = scan[first_fail - 1];
    bad = scan[first_fail];
    bad_verdict = scanned[first_fail].verdict;
  }
  ParallelOptions inner = o.parallel;
  inner.progress_label.clear();
  while (bad - good > 1) {
    // Two probes cut the bracket in three (one when only one grid point is left inside).
    std::vector<long> cuts;
    const long span = bad - good;
    if (span == 2) {
      cuts = {good + 1};
    } else {
      cuts = {good + span / 3, good + (2 * span) / 3};
      if (cuts[0] == good) cuts[0] = good + 1;
      if (cuts[1] <= cuts[0]) cuts[1] = cuts[0] + 1;
    }
    const std::vector<RangeProbe> got = run(cuts, inner);
    // The lowest failing cut bounds the bracket from above; stable cuts below it from below.
    for (std::size_t k = 0; k < cuts.size(); ++k) {
      if (!got[k].stable) {
        bad = cuts[k];
        bad_verdict = got[k].verdict;
        break;
      }
      good = cuts[k];
    }
  }
  result.last_stable_deg = at(good);
  result.first_unstable_deg = at(bad);
  result.failure_verdict = bad_verdict;
  return result;
}

}  // namespace

RangeResult FindStabilisationLimit(const StabilityProbe& probe, const RangeSearchOptions& o) {
  o.Validate();
  StabilityProbe logged = probe;
  std::mutex lock;  // outlives `logged`, which lives only for this call
  if (o.on_probe) {
    logged = [&probe, &o, &lock](double pitch_deg, unsigned worker) {
      RangeProbe p = probe(pitch_deg, worker);
      const std::lock_guard<std::mutex> hold(lock);
      o.on_probe(p);
      return p;
    };
  }
  RangeResult result = Search(logged, o);
  for (const RangeProbe& p : result.probes) result.numerics.Add(p.numerics);
  return result;
}

}  // namespace nfoc
