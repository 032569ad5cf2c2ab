#include "nfoc/twr/range_journal.hpp"

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {
namespace {

using nlohmann::json;

bool Same(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), 1e-300);
}

json NumericsJson(const RunNumerics& n) {
  json j = json::object();
  if (n.precision) {
    json mp = json::array();
    for (const auto& [bits, count] : n.precision->multiprecision) mp.push_back({bits, count});
    j["precision"] = {{"double", n.precision->double_updates},
                      {"multiprecision", mp},
                      {"max_bits", n.precision->max_bits}};
  }
  if (n.peak_abs_x6)
    j["peak_abs_x6"] = {{"mantissa", n.peak_abs_x6->mantissa},
                        {"exponent", n.peak_abs_x6->exponent}};
  if (n.max_x6_step) {
    // A non-finite step (x6 from zero) is kept as a string: JSON has no infinity.
    j["max_x6_step"] = std::isfinite(*n.max_x6_step) ? json(*n.max_x6_step) : json("inf");
  }
  j["x6_step_reversals"] = n.x6_step_reversals;
  j["control_failures"] = n.control_failures;
  j["proved_falls"] = n.proved_falls;
  return j;
}

RunNumerics NumericsFromJson(const json& j) {
  RunNumerics n;
  if (const auto p = j.find("precision"); p != j.end()) {
    PrecisionCounts c;
    c.double_updates = p->at("double").get<long>();
    for (const json& e : p->at("multiprecision"))
      c.multiprecision.emplace_back(e.at(0).get<int>(), e.at(1).get<long>());
    c.max_bits = p->at("max_bits").get<int>();
    n.precision = c;
  }
  if (const auto p = j.find("peak_abs_x6"); p != j.end())
    n.peak_abs_x6 = ScaledValue{p->at("mantissa").get<double>(), p->at("exponent").get<int>()};
  if (const auto p = j.find("max_x6_step"); p != j.end())
    n.max_x6_step = p->is_string() ? std::numeric_limits<double>::infinity() : p->get<double>();
  n.x6_step_reversals = j.at("x6_step_reversals").get<long>();
  n.control_failures = j.at("control_failures").get<long>();
  n.proved_falls = j.at("proved_falls").get<long>();
  return n;
}

}  // namespace

std::string RangeJournalLine(const json& search, double dt, const RangeProbe& probe) {
  const json j = {{"search", search},
                  {"dt", dt},
                  {"pitch_deg", probe.pitch_deg},
                  {"stable", probe.stable},
                  {"verdict", probe.verdict},
                  {"numerics", NumericsJson(probe.numerics)}};
  return j.dump();
}

std::optional<RangeProbe> RangeJournal::Find(double dt, double pitch_deg) const {
  for (const auto& [d, p] : runs)
    if (Same(d, dt) && Same(p.pitch_deg, pitch_deg)) return p;
  return std::nullopt;
}

RangeJournal ReadRangeJournal(const std::string& path, const json& search) {
  RangeJournal out;
  std::ifstream in(path, std::ios::binary);
  if (!in) return out;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t start = 0;
  for (long number = 1; start < text.size(); ++number) {
    const std::size_t end = text.find('\n', start);
    const bool complete = end != std::string::npos;
    const std::string line = text.substr(start, complete ? end - start : std::string::npos);
    start = complete ? end + 1 : text.size();
    if (line.empty()) continue;
    try {
      const json j = json::parse(line);
      if (j.at("search") != search) {
        ++out.other_lines;
        continue;
      }
      RangeProbe p{j.at("pitch_deg").get<double>(), j.at("stable").get<bool>(),
                   j.at("verdict").get<std::string>(), NumericsFromJson(j.at("numerics"))};
      const double dt = j.at("dt").get<double>();
      if (!std::isfinite(dt) || !(dt > 0.0) || !std::isfinite(p.pitch_deg))
        throw InputError("journal",
                         fmt::format("line {}: dt and pitch_deg must be finite", number));
      out.runs.emplace_back(dt, std::move(p));
    } catch (const json::exception& e) {
      // A last line without its newline is a write the kill cut short: that run is run again.
      if (!complete) break;
      throw InputError("journal",
                       fmt::format("line {}: not a journal line ({})", number, e.what()));
    }
  }
  return out;
}

}  // namespace nfoc
