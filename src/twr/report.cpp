#include "nfoc/twr/report.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <filesystem>
#include <map>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"

namespace nfoc {

const char* ToString(ClaimOutcome outcome) {
  switch (outcome) {
    case ClaimOutcome::kMatches:
      return "matches";
    case ClaimOutcome::kDiffers:
      return "differs";
    case ClaimOutcome::kNotReproducible:
      return "not_reproducible";
    case ClaimOutcome::kOursOnly:
      return "ours_only";
  }
  return "unknown";
}

ClaimOutcome ParseClaimOutcome(std::string_view name, std::string_view field) {
  return internal::ParseName(name, field,
                             {ClaimOutcome::kMatches, ClaimOutcome::kDiffers,
                              ClaimOutcome::kNotReproducible, ClaimOutcome::kOursOnly});
}

namespace {

namespace fs = std::filesystem;

constexpr std::array<ClaimOutcome, 4> kOutcomes = {ClaimOutcome::kMatches, ClaimOutcome::kDiffers,
                                                   ClaimOutcome::kNotReproducible,
                                                   ClaimOutcome::kOursOnly};

static_assert(kOutcomes[0] == ClaimOutcome::kMatches && kOutcomes[1] == ClaimOutcome::kDiffers &&
                  kOutcomes[2] == ClaimOutcome::kNotReproducible &&
                  kOutcomes[3] == ClaimOutcome::kOursOnly,
              "kOutcomes in the enum's order: Counts indexes by the enum's value");

// What a reader sees: the outcome in words (the colour only repeats it).
const char* Label(ClaimOutcome o) {
  switch (o) {
    case ClaimOutcome::kMatches:
      return "matches";
    case ClaimOutcome::kDiffers:
      return "differs";
    case ClaimOutcome::kNotReproducible:
      return "not reproducible";
    case ClaimOutcome::kOursOnly:
      return "ours only";
  }
  return "unknown";
}

// The summary's headings, by count.
std::string Counted(ClaimOutcome o, std::size_t n) {
  switch (o) {
    case ClaimOutcome::kMatches:
      return fmt::format("{} {}", n, n == 1 ? "matches" : "match");
    case ClaimOutcome::kDiffers:
      return fmt::format("{} {}", n, n == 1 ? "differs" : "differ");
    case ClaimOutcome::kNotReproducible:
      return fmt::format("{} not reproducible", n);
    case ClaimOutcome::kOursOnly:
      return fmt::format("{} ours only (no paper value to match)", n);
  }
  return fmt::format("{} unknown", n);
}

std::string CssClass(ClaimOutcome o) {
  return std::string("outcome-") + ToString(o);
}

std::string HtmlEscape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char ch : s) {
    switch (ch) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      case '\'':
        o += "&#39;";
        break;
      default:
        o += ch;
    }
  }
  return o;
}

// A file name as a relative URL: everything but the unreserved characters percent-encoded, so
// that a '#', '?' or space in a name cannot turn it into another address.
std::string UrlPath(const std::string& s) {
  std::string o;
  for (unsigned char ch : s) {
    if (std::isalnum(ch) || ch == '-' || ch == '_' || ch == '.' || ch == '~')
      o += static_cast<char>(ch);
    else
      o += fmt::format("%{:02X}", ch);
  }
  return o;
}

// An id or fragment for HTML: letters, digits, '-', '_' kept, anything else '-'.
std::string Anchor(const std::string& prefix, const std::string& s) {
  std::string o = prefix;
  for (unsigned char ch : s)
    o += std::isalnum(ch) || ch == '-' || ch == '_' ? static_cast<char>(ch) : '-';
  return o;
}

// Text inside a Markdown table cell or list item: one line, no pipe ending the cell, nothing
// read as emphasis, a link or HTML.
std::string MdEscape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    switch (ch) {
      case '\n':
      case '\r':
        o += ' ';
        break;
      case '<':
        o += "&lt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '\\':
      case '`':
      case '*':
      case '|':
      case '[':
      case ']':
        o += '\\';
        o += ch;
        break;
      default:
        o += ch;
    }
  }
  return o;
}

// The verdict's first sentence (without its full stop) and the rest: the verdicts join their
// parts with ". " and a capital letter.
std::pair<std::string, std::string> FirstSentence(const std::string& s) {
  for (std::size_t i = 0; i + 2 < s.size(); ++i)
    if (s[i] == '.' && s[i + 1] == ' ' && std::isupper(static_cast<unsigned char>(s[i + 2])))
      return {s.substr(0, i), s.substr(i + 2)};
  return {s, ""};
}

// Figure 2-22 and Table 4.1 as the paper cites them (Table 4.1 between Figures 11 and 12),
// with the paper's captions (its LaTeX spelt out).
struct PaperFigure {
  const char* stem;
  const char* label;
  const char* caption;
};
constexpr PaperFigure kPaperFigures[] = {
    {"fig02", "Figure 2", "Rank of Controllability Test Matrix of the TWR model"},
    {"fig03", "Figure 3", "The tracking controls of x_1 of TWR using NFOC and LOC"},
    {"fig04", "Figure 4",
     "The stabilising controls of TWR using NFOC from varying initial x_3 shown in the legend"},
    {"fig05", "Figure 5",
     "Rank of Controllability Test Matrix and dynamical evolutions of x_3 and x_4, starting from "
     "x_3 = 30 deg and x_4 = 0 deg/s, controlled by NFOC"},
    {"fig06", "Figure 6",
     "The stabilisation of TWR using NFOC from initial pitch angle x_3 = 87.2 deg"},
    {"fig07", "Figure 7",
     "Rank of Controllability Test Matrix and dynamical evolutions of x_3 and x_4, starting from "
     "x_3 = 87.2 deg, controlled by NFOC"},
    {"fig08", "Figure 8",
     "Uncontrollable system from the initial pitch angles x_3 = 87.3 deg, "
     "using NFOC"},
    {"fig09", "Figure 9",
     "Rank of Controllability Test Matrix and dynamical evolutions of x_3 and x_4, starting from "
     "x_3 = 87.3 deg, controlled by NFOC"},
    {"fig10", "Figure 10",
     "Rank of Controllability Test Matrix and dynamical evolutions of x_3 and x_4, starting from "
     "x_3 = 90 deg, controlled by NFOC"},
    {"fig11", "Figure 11",
     "Stabilisation of the TWR using LOC and NFOC methods from initial pitch angle x_3 = 5 deg"},
    {"table41", "Table 4.1", "NFOC gains K_n(x) for a small range of x_3"},
    {"fig12", "Figure 12",
     "Stabilisation of the TWR using LOC and NFOC methods from initial pitch angle x_3 = 65.7 deg"},
    {"fig13", "Figure 13",
     "Unstable performance of the TWR controlled by LOC from initial pitch angle x_3 = 65.8 deg"},
    {"fig14", "Figure 14",
     "Stable performance of the TWR controlled by NFOC from initial pitch angle x_3 = 65.8 deg"},
    {"fig15", "Figure 15",
     "Rank of Controllability Test Matrix of the TWR model with motor voltage input saturations"},
    {"fig16", "Figure 16",
     "Rank of Controllability Test Matrix Cross-sectional Plot when x_4 is fixed at x_4 = 0 deg/s"},
    {"fig17", "Figure 17",
     "Rank of Controllability Test Matrix Cross-sectional Plot when x_3 is fixed at x_3 = 0 deg"},
    {"fig18", "Figure 18",
     "Rank of Controllability Test Matrix of the TWR model with motor voltage input saturated at "
     "48V"},
    {"fig19", "Figure 19",
     "The stabilisation of TWR with control saturated at 48V using NFOC, from initial pitch angle "
     "x_3 = 88.0 deg"},
    {"fig20", "Figure 20",
     "The stabilisation of TWR with control saturated at 48V using LOC and NFOC, from initial "
     "pitch angle x_3 = 56.3 deg"},
    {"fig21", "Figure 21",
     "The stabilisation of TWR when subject to model uncertainties with control saturated at 48V "
     "using LOC and NFOC, from initial pitch angle x_3 = 36.4 deg"},
    {"fig22", "Figure 22",
     "The stabilisation of TWR when subject to model uncertainties with control saturated at 48V "
     "using NFOC, from initial pitch angle x_3 = 76.6 deg"},
};

const PaperFigure* FindPaperFigure(const std::string& stem) {
  for (const auto& f : kPaperFigures)
    if (stem == f.stem) return &f;
  return nullptr;
}

std::string FigureLabel(const std::string& stem) {
  const PaperFigure* f = FindPaperFigure(stem);
  return f ? f->label : stem;
}

bool EndsWith(const std::string& s, const std::string& tail) {
  return s.size() > tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// The image files of one figure.
struct FigureFiles {
  std::string png, svg;
};

std::map<std::string, FigureFiles> FigureFilesByStem(const std::vector<std::string>& files) {
  std::map<std::string, FigureFiles> out;
  for (const auto& f : files) {
    if (EndsWith(f, ".png")) out[f.substr(0, f.size() - 4)].png = f;
    if (EndsWith(f, ".svg")) out[f.substr(0, f.size() - 4)].svg = f;
  }
  return out;
}

// kOutcomes lists the outcomes in their enum order.
std::size_t Index(ClaimOutcome o) {
  return static_cast<std::size_t>(o);
}

// The number of claims of each outcome, by Index.
std::array<std::size_t, kOutcomes.size()> Counts(const std::vector<Claim>& claims) {
  std::array<std::size_t, kOutcomes.size()> n{};
  for (const auto& c : claims)
    if (Index(c.outcome) < n.size()) ++n[Index(c.outcome)];
  return n;
}

std::string CountsLine(const std::vector<Claim>& claims) {
  const auto n = Counts(claims);
  std::string s = fmt::format("{} claims: ", claims.size());
  for (std::size_t k = 0; k < kOutcomes.size(); ++k)
    s += fmt::format("{}{}", k ? ", " : "", Counted(kOutcomes[k], n[k]));
  return s;
}

// "gains 1 s, Section 4.2's runs 12 s, ..." or "".
std::string SectionTimes(const ReportInput& in) {
  std::string s;
  for (const auto& [name, seconds] : in.section_seconds)
    s += fmt::format("{}{} {:.0f} s", s.empty() ? "" : ", ", name, seconds);
  return s;
}

std::string Generated(const ReportInput& in) {
  const std::string parts = SectionTimes(in);
  return fmt::format("Generated by `nfoc reproduce{}` in {:.0f} s{}.", in.quick ? " --quick" : "",
                     in.seconds, parts.empty() ? "" : " (" + parts + ")");
}

const char* kCriterion =
    "Stability criterion (one for every controller): the run reaches 10 s with finite states, "
    "|psi| never above 135 deg, and at 10 s |psi| < 1 deg and |psi_dot| < 5 deg/s.";

// Why a differing or unreproduced claim is listed: its reason, or its verdict's first sentence
// when the claim gave none.
std::string SummaryReason(const Claim& c) {
  return c.reason.empty() ? FirstSentence(c.verdict).first : c.reason;
}

constexpr const char* kCss =
    "body{font-family:sans-serif;max-width:1280px;margin:auto;padding:0 1em;line-height:1.35}"
    "table{border-collapse:collapse;width:100%}"
    "td,th{border:1px solid #999;padding:4px;vertical-align:top;font-size:90%;text-align:left}"
    "th{background:#f0f0f0}"
    "small{color:#555}"
    "td.figures,details summary{white-space:nowrap}"
    "details summary{cursor:pointer;color:#333}"
    ".badge,td.outcome{font-weight:bold;white-space:nowrap}"
    ".badge{display:inline-block;padding:2px 8px;margin:2px;border-radius:4px;border:1px solid}"
    ".outcome-matches{background:#dafbe1;color:#116329;border-color:#4ac26b}"
    ".outcome-differs{background:#fff1c2;color:#7d4e00;border-color:#d4a72c}"
    ".outcome-not_reproducible{background:#ffebe9;color:#a40e26;border-color:#ff8182}"
    ".outcome-ours_only{background:#eeeeee;color:#444;border-color:#aaa}"
    "figure{margin:2em 0;border-top:1px solid #ccc;padding-top:1em}"
    "figure img{max-width:100%;height:auto}"
    "figcaption{font-size:90%;margin-top:.5em}";

}  // namespace

ReportInput MakeReportInput(const ReproduceReport& report, bool quick) {
  ReportInput in;
  in.claims = report.claims;
  in.figures = report.figures;
  in.warnings = report.warnings;
  in.tables = report.tables;
  in.seconds = report.seconds;
  in.section_seconds = report.section_seconds;
  in.quick = quick;
  return in;
}

std::vector<std::string> FigureStems(const std::vector<std::string>& files) {
  const auto by_stem = FigureFilesByStem(files);
  std::vector<std::string> out;
  for (const auto& f : kPaperFigures)
    if (by_stem.count(f.stem)) out.push_back(f.stem);
  for (const auto& [stem, unused] : by_stem)  // std::map: name order
    if (!FindPaperFigure(stem)) out.push_back(stem);
  return out;
}

namespace {

bool IsRealEv3(const Claim& c) {
  return c.section == kRealEv3Section;
}

std::string RealEv3Intro(const ReportInput& in) {
  return std::string(
             "The robot as someone with it has it: the controller sampled every 4 ms behind a "
             "zero-order hold, the EV3 gyro (+-440 deg/s in 1 deg/s steps, a drifting bias, "
             "noise), encoders of 1 deg, a drive of 1 % duty steps of the battery (8.3 V, or a "
             "tired 6.5 V, which is also the design's limit), and an extended Kalman filter on "
             "gyro and encoders for the state; beside it the same loop on the exact state, and "
             "the paper's control at every 1 ms step. The controller computes in double, as a "
             "brick does. ") +
         (in.quick ? "This is --quick: ranges to 2 deg on a 10 deg scan, the gyro's share on a "
                     "5 deg grid; the full reproduction searches to 0.1 deg on a 2.5 deg scan "
                     "and a 1 deg grid."
                   : "Ranges to 0.1 deg on a 2.5 deg scan, the gyro's share on a 1 deg grid.");
}

}  // namespace

std::string ReportMarkdown(const ReportInput& in) {
  const auto by_stem = FigureFilesByStem(in.figures);
  std::string md = "# nfoc: the paper's claims, re-measured\n\n";
  md += Generated(in) +
        " Every value in the *ours* column was measured by this run; the details below the table "
        "say how.\n\n";
  md += MdEscape(kCriterion) + "\n\n";

  md += "## Summary\n\n**" + CountsLine(in.claims) + ".**\n\n";
  for (ClaimOutcome o : {ClaimOutcome::kDiffers, ClaimOutcome::kNotReproducible}) {
    std::string items;
    for (const auto& c : in.claims)
      if (c.outcome == o)
        items += fmt::format("- **{}** ({}, {}): {}\n", MdEscape(c.claim), MdEscape(c.section),
                             MdEscape(c.id), MdEscape(SummaryReason(c)));
    if (!items.empty())
      md += fmt::format("{}:\n\n{}\n", o == ClaimOutcome::kDiffers ? "Differ" : "Not reproducible",
                        items);
  }

  const std::string md_head =
      "| claim | paper | ours | outcome | verdict | figure |\n|---|---|---|---|---|---|\n";
  std::string md_ev3;
  md += "## Claims\n\n" + md_head;
  for (const auto& c : in.claims) {
    std::string& rows = IsRealEv3(c) ? md_ev3 : md;
    std::string figs;
    for (const auto& stem : c.figures) {
      if (!figs.empty()) figs += ", ";
      const auto it = by_stem.find(stem);
      const std::string file =
          it == by_stem.end() ? "" : (it->second.png.empty() ? it->second.svg : it->second.png);
      figs += file.empty() ? MdEscape(FigureLabel(stem)) + " (not drawn)"
                           : fmt::format("[{}]({})", MdEscape(FigureLabel(stem)), UrlPath(file));
    }
    rows +=
        fmt::format("| {} ({}, {}) | {} | {} | {} | {} | {} |\n", MdEscape(c.claim),
                    MdEscape(c.section), MdEscape(c.id), MdEscape(c.paper), MdEscape(c.ours),
                    c.outcome == ClaimOutcome::kMatches ? Label(c.outcome)
                                                        : fmt::format("**{}**", Label(c.outcome)),
                    MdEscape(FirstSentence(c.verdict).first), figs);
  }
  if (!md_ev3.empty())
    md += fmt::format("\n## {}\n\n{}\n\n{}{}", kRealEv3Section, MdEscape(RealEv3Intro(in)), md_head,
                      md_ev3);

  md += "\n## Details\n\n";
  for (const auto& c : in.claims)
    md += fmt::format("- **{}** ({}): {}\n  - settings: {}\n", MdEscape(c.id), Label(c.outcome),
                      MdEscape(c.verdict), MdEscape(c.settings));

  for (const ReportTable& t : in.tables) {
    md += fmt::format("\n## {}\n\n{}\n\n|", MdEscape(t.title), MdEscape(t.note));
    // append, not " " + string: GCC 12's -Wrestrict false positive (see plant.hpp).
    for (const auto& c : t.header) md.append(" ").append(MdEscape(c)).append(" |");
    md += "\n|";
    for (std::size_t i = 0; i < t.header.size(); ++i) md += "---|";
    md += "\n";
    for (const auto& row : t.rows) {
      md += "|";
      for (const auto& c : row) md.append(" ").append(MdEscape(c)).append(" |");
      md += "\n";
    }
    for (const auto& stem : t.figures) {
      const auto it = by_stem.find(stem);
      if (it != by_stem.end() && !it->second.png.empty())
        md += fmt::format("\n![{}]({})\n", MdEscape(stem), UrlPath(it->second.png));
    }
  }

  md += "\n## Figures\n\n";
  for (const auto& stem : FigureStems(in.figures)) {
    const FigureFiles& f = by_stem.at(stem);
    const PaperFigure* p = FindPaperFigure(stem);
    md += fmt::format("### {}\n\n", MdEscape(FigureLabel(stem)));
    if (p) md += fmt::format("The paper's caption: {}.\n\n", MdEscape(p->caption));
    if (!f.png.empty())
      md += fmt::format("![{}]({})\n\n", MdEscape(FigureLabel(stem)), UrlPath(f.png));
    else
      md += fmt::format("[{} (SVG)]({})\n\n", MdEscape(FigureLabel(stem)), UrlPath(f.svg));
  }
  if (!in.warnings.empty()) {
    md += "## Figures not drawn\n\n";
    for (const auto& w : in.warnings) md += "- " + MdEscape(w) + "\n";
  }
  return md;
}

std::string ReportHtml(const ReportInput& in) {
  const auto by_stem = FigureFilesByStem(in.figures);
  // Which claims each figure shows, for the links back from the figures.
  std::map<std::string, std::vector<const Claim*>> claims_of;
  for (const auto& c : in.claims)
    for (const auto& stem : c.figures) claims_of[stem].push_back(&c);

  std::string h =
      "<!doctype html>\n<html lang='en'><head><meta charset='utf-8'>"
      "<meta name='viewport' content='width=device-width,initial-scale=1'>"
      "<title>nfoc: the paper re-measured</title><style>";
  h += kCss;
  h += "</style></head><body>\n<h1>nfoc: the paper's claims, re-measured</h1>\n";
  h += fmt::format(
      "<p>Generated by <code>nfoc reproduce{}</code> in {:.0f} s{}. Every value in the "
      "<em>ours</em> column was measured by this run; each row's settings say how.</p>\n"
      "<p>{}</p>\n",
      in.quick ? " --quick" : "", in.seconds,
      in.section_seconds.empty() ? "" : HtmlEscape(" (" + SectionTimes(in) + ")"),
      HtmlEscape(kCriterion));

  // The summary: the counts, then each claim that did not match with its reason.
  const auto n = Counts(in.claims);
  h += "<section id='summary'><h2>Summary</h2>\n<p>";
  h += fmt::format("{} claims: ", in.claims.size());
  for (std::size_t k = 0; k < kOutcomes.size(); ++k)
    h += fmt::format("<span class='badge {}'>{}</span> ", CssClass(kOutcomes[k]),
                     HtmlEscape(Counted(kOutcomes[k], n[k])));
  h += "</p>\n";
  // What did not match first, each with its reason; then the rest, as links.
  for (ClaimOutcome o : {ClaimOutcome::kDiffers, ClaimOutcome::kNotReproducible,
                         ClaimOutcome::kMatches, ClaimOutcome::kOursOnly}) {
    const std::size_t count = n[Index(o)];
    if (count == 0) continue;
    const bool reasons = o == ClaimOutcome::kDiffers || o == ClaimOutcome::kNotReproducible;
    h +=
        fmt::format("<h3 class='{}-heading'>{}</h3>\n", CssClass(o), HtmlEscape(Counted(o, count)));
    h += reasons ? "<ul>\n" : "<p>";
    bool first = true;
    for (const auto& c : in.claims) {
      if (c.outcome != o) continue;
      const std::string link =
          fmt::format("<a href='#{}'>{}</a>", Anchor("claim-", c.id), HtmlEscape(c.claim));
      if (reasons)
        h += fmt::format("<li>{} <small>({})</small>: {}</li>\n", link, HtmlEscape(c.section),
                         HtmlEscape(SummaryReason(c)));
      else
        h += (first ? "" : "; ") + link;
      first = false;
    }
    h += reasons ? "</ul>\n" : "</p>\n";
  }
  h += "</section>\n";

  const std::string table_head =
      "<table><thead><tr><th>claim</th><th>paper</th>"
      "<th>ours</th><th>outcome</th><th>verdict</th><th>figure</th><th>settings</th></tr>"
      "</thead><tbody>\n";
  std::string h_ev3;
  h += "<section id='claims'><h2>Claims</h2>\n" + table_head;
  for (const auto& c : in.claims) {
    std::string& rows = IsRealEv3(c) ? h_ev3 : h;
    const auto [head, rest] = FirstSentence(c.verdict);
    std::string verdict = HtmlEscape(head);
    if (!rest.empty())
      verdict += "<details><summary>more</summary>" + HtmlEscape(rest) + "</details>";
    std::string figs;
    for (const auto& stem : c.figures) {
      if (!figs.empty()) figs += "<br>";
      figs += by_stem.count(stem) ? fmt::format("<a href='#{}'>{}</a>", Anchor("", stem),
                                                HtmlEscape(FigureLabel(stem)))
                                  : HtmlEscape(FigureLabel(stem)) + " <small>(not drawn)</small>";
    }
    rows += fmt::format(
        "<tr id='{}' class='{}'><td>{}<br><small>{} &middot; {}</small></td><td>{}</td><td>{}</td>"
        "<td class='outcome {}'>{}</td><td>{}</td><td class='figures'>{}</td>"
        "<td><details><summary>settings</summary>{}</details></td></tr>\n",
        Anchor("claim-", c.id), CssClass(c.outcome), HtmlEscape(c.claim), HtmlEscape(c.section),
        HtmlEscape(c.id), HtmlEscape(c.paper), HtmlEscape(c.ours), CssClass(c.outcome),
        Label(c.outcome), verdict, figs, HtmlEscape(c.settings));
  }
  h += "</tbody></table></section>\n";
  if (!h_ev3.empty())
    h += fmt::format(
        "<section id='real-ev3'><h2>{}</h2>\n<p>{}</p>\n{}{}</tbody></table></section>\n",
        kRealEv3Section, HtmlEscape(RealEv3Intro(in)), table_head, h_ev3);

  for (const ReportTable& t : in.tables) {
    h += fmt::format("<section id='{}'><h2>{}</h2>\n<p>{}</p>\n<table><thead><tr>",
                     Anchor("table-", t.id), HtmlEscape(t.title), HtmlEscape(t.note));
    for (const auto& c : t.header) h.append("<th>").append(HtmlEscape(c)).append("</th>");
    h += "</tr></thead><tbody>\n";
    for (const auto& row : t.rows) {
      h += "<tr>";
      for (const auto& c : row) h.append("<td>").append(HtmlEscape(c)).append("</td>");
      h += "</tr>\n";
    }
    h += "</tbody></table>";
    for (const auto& stem : t.figures)
      if (by_stem.count(stem))
        h += fmt::format("<p>Figure: <a href='#{}'>{}</a></p>", Anchor("", stem),
                         HtmlEscape(FigureLabel(stem)));
    h += "</section>\n";
  }

  // PNG on the page (a tenth of the SVG's weight for the dense plots), the SVG a click away.
  h += "<section id='figures'><h2>Figures</h2>\n";
  for (const auto& stem : FigureStems(in.figures)) {
    const FigureFiles& f = by_stem.at(stem);
    const PaperFigure* p = FindPaperFigure(stem);
    const std::string label = FigureLabel(stem);
    const std::string shown = f.png.empty() ? f.svg : f.png;
    h += fmt::format("<figure id='{}'><img src='{}' alt='{}'>", Anchor("", stem), UrlPath(shown),
                     HtmlEscape(p ? label + ": " + p->caption : label));
    h += fmt::format("<figcaption><strong>{}.</strong> ", HtmlEscape(label));
    if (p) h += fmt::format("The paper's caption: &ldquo;{}&rdquo;. ", HtmlEscape(p->caption));
    const auto it = claims_of.find(stem);
    if (it != claims_of.end()) {
      h += "Claims: ";
      for (std::size_t i = 0; i < it->second.size(); ++i)
        h += fmt::format("{}<a href='#{}'>{}</a>", i ? ", " : "",
                         Anchor("claim-", it->second[i]->id), HtmlEscape(it->second[i]->id));
      h += ". ";
    }
    if (!f.svg.empty() && !f.png.empty()) h += fmt::format("<a href='{}'>SVG</a>", UrlPath(f.svg));
    h += "</figcaption></figure>\n";
  }
  for (const auto& w : in.warnings) h += "<p>Not drawn: " + HtmlEscape(w) + "</p>\n";
  h += "</section>\n</body></html>\n";
  return h;
}

std::string ReportClaimsJson(const ReportInput& in) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& c : in.claims)
    j.push_back({{"id", c.id},
                 {"section", c.section},
                 {"claim", c.claim},
                 {"paper", c.paper},
                 {"ours", c.ours},
                 {"settings", c.settings},
                 {"verdict", c.verdict},
                 {"outcome", ToString(c.outcome)},
                 {"reason", c.reason},
                 {"figures", c.figures}});
  return j.dump(2) + "\n";
}

void WriteReport(const std::string& out_dir, const ReportInput& in) {
  WriteFileAtomically((fs::path(out_dir) / "README.md").string(), ReportMarkdown(in), "--out");
  WriteFileAtomically((fs::path(out_dir) / "index.html").string(), ReportHtml(in), "--out");
  WriteFileAtomically((fs::path(out_dir) / "claims.json").string(), ReportClaimsJson(in), "--out");
}

}  // namespace nfoc
