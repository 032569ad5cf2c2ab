// The report of `nfoc reproduce` (src/twr/report.cpp) on made-up claims: the summary's
// counts and reasons, an outcome's colour class and words, the folded settings and verdicts, the
// links from claims to figures, the figures' order, escaping, and claims.json's outcome field.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "nfoc/twr/paper_reproduction.hpp"
#include "nfoc/twr/report.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;

std::size_t Count(const std::string& haystack, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t at = haystack.find(needle); at != std::string::npos;
       at = haystack.find(needle, at + needle.size()))
    ++n;
  return n;
}

Claim Make(const std::string& id, ClaimOutcome outcome, const std::string& verdict,
           const std::string& reason, std::vector<std::string> figures) {
  Claim c;
  c.id = id;
  c.section = "Sec. 4." + id;
  c.claim = "claim " + id;
  c.paper = "paper " + id;
  c.ours = "ours " + id;
  c.settings = "settings of " + id;
  c.verdict = verdict;
  c.outcome = outcome;
  c.reason = reason;
  c.figures = std::move(figures);
  return c;
}

// One claim of each outcome, one with text to escape, and three figures drawn (one PNG only,
// one SVG only, one both) beside a data file that is not a figure.
ReportInput Fake() {
  ReportInput in;
  in.claims = {
      Make("m", ClaimOutcome::kMatches, "matches to every printed digit", "", {"fig06"}),
      Make("d", ClaimOutcome::kDiffers,
           "differs by +1.70 deg. First failure at 58.10 deg: unstable. Second reason",
           "1.7 deg off", {"fig20", "fig99"}),
      Make("n", ClaimOutcome::kNotReproducible, "not reproduced: no edge", "no edge on the grid",
           {}),
      Make("o", ClaimOutcome::kOursOnly, "ours: a population statistic", "", {}),
  };
  Claim& m = in.claims[0];
  m.claim = "peak |psi| <b>bold</b> & \"quoted\" 'x' [k](l) *e*";
  m.settings = "dt = 1e-4 <script>alert(1)</script> | Q_c";
  in.figures = {"fig20.png", "fig20.svg", "fig06.png", "fig06.svg", "fig06_0.csv", "table41.svg"};
  in.seconds = 12.4;
  in.quick = true;
  return in;
}

TEST(Report, GivesTheTimeOfEachSectionWhereItWasMeasured) {
  ReportInput in = Fake();
  EXPECT_NE(ReportMarkdown(in).find("--quick` in 12 s."), std::string::npos) << "none measured";
  in.section_seconds = {{"gains", 0.4}, {"range searches", 11.6}};
  const std::string expected = "in 12 s (gains 0 s, range searches 12 s).";
  EXPECT_NE(ReportMarkdown(in).find(expected), std::string::npos) << ReportMarkdown(in);
  EXPECT_NE(ReportHtml(in).find("</code> in 12 s (gains 0 s, range searches 12 s)."),
            std::string::npos);
}

TEST(ReportOutcome, StableLowerCaseNames) {
  EXPECT_STREQ(ToString(ClaimOutcome::kMatches), "matches");
  EXPECT_STREQ(ToString(ClaimOutcome::kDiffers), "differs");
  EXPECT_STREQ(ToString(ClaimOutcome::kNotReproducible), "not_reproducible");
  EXPECT_STREQ(ToString(ClaimOutcome::kOursOnly), "ours_only");
}

TEST(ReportHtml, SummaryCountsEachOutcome) {
  const std::string h = ReportHtml(Fake());
  EXPECT_NE(h.find("4 claims: "), std::string::npos);
  EXPECT_NE(h.find("<span class='badge outcome-matches'>1 matches</span>"), std::string::npos);
  EXPECT_NE(h.find("<span class='badge outcome-differs'>1 differs</span>"), std::string::npos);
  EXPECT_NE(h.find("<span class='badge outcome-not_reproducible'>1 not reproducible</span>"),
            std::string::npos);
  EXPECT_NE(h.find("<span class='badge outcome-ours_only'>1 ours only"), std::string::npos);
  // The summary comes before the table.
  EXPECT_LT(h.find("id='summary'"), h.find("<table>"));

  ReportInput two = Fake();
  two.claims.push_back(two.claims[0]);
  two.claims.back().id = "m2";
  const std::string h2 = ReportHtml(two);
  EXPECT_NE(h2.find("5 claims: "), std::string::npos);
  EXPECT_NE(h2.find("<span class='badge outcome-matches'>2 match</span>"), std::string::npos);
}

TEST(ReportHtml, SummaryGivesEachNonMatchItsReason) {
  const std::string h = ReportHtml(Fake());
  const std::string summary = h.substr(0, h.find("<table>"));
  EXPECT_NE(summary.find("<a href='#claim-d'>claim d</a> <small>(Sec. 4.d)</small>: 1.7 deg off"),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("<a href='#claim-n'>claim n</a> <small>(Sec. 4.n)</small>: no edge on "
                         "the grid"),
            std::string::npos);
  // Differs before not reproducible before the rest.
  EXPECT_LT(summary.find("#claim-d"), summary.find("#claim-n"));
  EXPECT_LT(summary.find("#claim-n"), summary.find("#claim-m"));
}

TEST(ReportHtml, OutcomeColouredAndInWords) {
  const std::string h = ReportHtml(Fake());
  for (const char* id : {"m", "d", "n", "o"}) {
    SCOPED_TRACE(id);
    const Claim* c = nullptr;
    const ReportInput in = Fake();
    for (const auto& x : in.claims)
      if (x.id == id) c = &x;
    ASSERT_NE(c, nullptr);
    const std::string cls = std::string("outcome-") + ToString(c->outcome);
    EXPECT_NE(h.find("<tr id='claim-" + std::string(id) + "' class='" + cls + "'>"),
              std::string::npos);
    EXPECT_NE(h.find("." + cls + "{background:"), std::string::npos);  // a colour of its own
  }
  EXPECT_NE(h.find("<td class='outcome outcome-matches'>matches</td>"), std::string::npos);
  EXPECT_NE(h.find("<td class='outcome outcome-differs'>differs</td>"), std::string::npos);
  EXPECT_NE(h.find("<td class='outcome outcome-not_reproducible'>not reproducible</td>"),
            std::string::npos);
  EXPECT_NE(h.find("<td class='outcome outcome-ours_only'>ours only</td>"), std::string::npos);
}

TEST(ReportHtml, SettingsAndLongVerdictsFold) {
  const std::string h = ReportHtml(Fake());
  EXPECT_EQ(Count(h, "<details><summary>settings</summary>"), 4u);
  EXPECT_NE(h.find("<details><summary>settings</summary>settings of d</details>"),
            std::string::npos);
  // The first sentence stays visible, the rest folds.
  EXPECT_NE(h.find("<td>differs by +1.70 deg<details><summary>more</summary>First failure at "
                   "58.10 deg: unstable. Second reason</details></td>"),
            std::string::npos);
  EXPECT_NE(h.find("<td>matches to every printed digit</td>"), std::string::npos);
  EXPECT_EQ(Count(h, "<summary>more</summary>"), 1u);
}

TEST(ReportHtml, ClaimsLinkToTheirFiguresAnchors) {
  const std::string h = ReportHtml(Fake());
  EXPECT_NE(h.find("<a href='#fig06'>Figure 6</a>"), std::string::npos);
  EXPECT_NE(h.find("<figure id='fig06'><img src='fig06.png'"), std::string::npos);
  EXPECT_NE(h.find("<a href='#fig20'>Figure 20</a>"), std::string::npos);
  EXPECT_NE(h.find("<figure id='fig20'><img src='fig20.png'"), std::string::npos);
  // A figure that was not drawn is said so, not linked.
  EXPECT_EQ(h.find("href='#fig99'"), std::string::npos);
  EXPECT_NE(h.find("fig99 <small>(not drawn)</small>"), std::string::npos);
  // The figure links back to its claim; an SVG-only figure shows the SVG.
  EXPECT_NE(h.find("Claims: <a href='#claim-d'>d</a>"), std::string::npos);
  EXPECT_NE(h.find("<figure id='table41'><img src='table41.svg'"), std::string::npos);
  EXPECT_EQ(Count(h, "<img "), 3u);
}

TEST(ReportHtml, EverythingEscapedAndSelfContained) {
  const std::string h = ReportHtml(Fake());
  EXPECT_EQ(h.find("<b>bold</b>"), std::string::npos);
  EXPECT_EQ(h.find("<script"), std::string::npos);
  EXPECT_NE(h.find("peak |psi| &lt;b&gt;bold&lt;/b&gt; &amp; &quot;quoted&quot; &#39;x&#39;"),
            std::string::npos);
  EXPECT_NE(h.find("dt = 1e-4 &lt;script&gt;alert(1)&lt;/script&gt; | Q_c"), std::string::npos);
  EXPECT_NE(h.find("<style>"), std::string::npos);
  for (const char* external : {"http:", "https:", "<link", "<script", "@import", "url("})
    EXPECT_EQ(h.find(external), std::string::npos) << external;
  EXPECT_NE(h.find("<code>nfoc reproduce --quick</code> in 12 s"), std::string::npos);
}

TEST(ReportFigures, PaperOrderTableBetweenElevenAndTwelve) {
  const std::vector<std::string> stems =
      FigureStems({"zz.png", "table41.svg", "fig12.png", "fig12.svg", "fig02.png", "fig11.svg",
                   "aa.svg", "fig06_0.csv", "fig05_map.dat"});
  EXPECT_EQ(stems, (std::vector<std::string>{"fig02", "fig11", "table41", "fig12", "aa", "zz"}));
  // The page follows the same order.
  ReportInput in = Fake();
  in.figures = {"fig12.png", "table41.png", "fig11.png"};
  const std::string h = ReportHtml(in);
  EXPECT_LT(h.find("<figure id='fig11'>"), h.find("<figure id='table41'>"));
  EXPECT_LT(h.find("<figure id='table41'>"), h.find("<figure id='fig12'>"));
}

// Our own sections (the recovery bound's table): every cell in both pages, escaped, with the
// figure linked where it was drawn.
TEST(ReportTables, RenderedEscapedInBothPages) {
  ReportInput in = Fake();
  in.figures.push_back("bound_comparison.png");
  ReportTable t;
  t.id = "bound";
  t.title = "Against the bound";
  t.note = "how <computed>";
  t.header = {"lambda", "bound"};
  t.rows = {{"8.3 V", "21.23 deg"}, {"unlimited", ">= 135.00 deg"}};
  t.figures = {"bound_comparison"};
  in.tables.push_back(t);
  const std::string h = ReportHtml(in), md = ReportMarkdown(in);
  EXPECT_NE(h.find("<h2>Against the bound</h2>"), std::string::npos);
  EXPECT_NE(h.find("how &lt;computed&gt;"), std::string::npos);
  EXPECT_NE(h.find("<td>&gt;= 135.00 deg</td>"), std::string::npos);
  EXPECT_NE(h.find("href='#bound_comparison'"), std::string::npos);
  EXPECT_NE(md.find("## Against the bound"), std::string::npos);
  EXPECT_NE(md.find("| 8.3 V | 21.23 deg |"), std::string::npos);
  EXPECT_NE(md.find("(bound_comparison.png)"), std::string::npos);
}

TEST(ReportJson, OutcomeReasonAndFiguresPerClaim) {
  const nlohmann::json j = nlohmann::json::parse(ReportClaimsJson(Fake()));
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 4u);
  EXPECT_EQ(j[0]["outcome"], "matches");
  EXPECT_EQ(j[1]["outcome"], "differs");
  EXPECT_EQ(j[2]["outcome"], "not_reproducible");
  EXPECT_EQ(j[3]["outcome"], "ours_only");
  EXPECT_EQ(j[1]["reason"], "1.7 deg off");
  EXPECT_EQ(j[1]["figures"], (nlohmann::json{"fig20", "fig99"}));
  EXPECT_EQ(j[0]["settings"], "dt = 1e-4 <script>alert(1)</script> | Q_c");  // JSON, not HTML
  for (const char* field : {"id", "section", "claim", "paper", "ours", "settings", "verdict"})
    EXPECT_TRUE(j[0].contains(field)) << field;
}

TEST(ReportMarkdown, SummaryThenAValidTable) {
  const std::string md = ReportMarkdown(Fake());
  EXPECT_NE(md.find("**4 claims: 1 matches, 1 differs, 1 not reproducible, 1 ours only"),
            std::string::npos);
  EXPECT_NE(md.find("- **claim d** (Sec. 4.d, d): 1.7 deg off"), std::string::npos);
  EXPECT_LT(md.find("## Summary"), md.find("| claim | paper |"));
  // Every table row has the header's seven cell borders: the pipe in the claim is escaped.
  std::istringstream lines(md);
  std::string line;
  int rows = 0;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] != '|') continue;
    std::size_t bars = 0;
    for (std::size_t i = 0; i < line.size(); ++i)
      if (line[i] == '|' && (i == 0 || line[i - 1] != '\\')) ++bars;
    EXPECT_EQ(bars, 7u) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 2 + 4);  // header, rule, one per claim
  EXPECT_NE(md.find("peak \\|psi\\| &lt;b>bold&lt;/b> &amp;"), std::string::npos);
  EXPECT_NE(md.find("[Figure 6](fig06.png)"), std::string::npos);
  EXPECT_NE(md.find("![Figure 6](fig06.png)"), std::string::npos);
  EXPECT_NE(md.find("  - settings: dt = 1e-4 &lt;script>alert(1)&lt;/script> \\| Q_c"),
            std::string::npos);
}

// The claims measured on the robot as it really is get a heading and a table of their own,
// after the paper's, in both pages; the summary still counts them.
TEST(ReportRealEv3, ItsClaimsHaveTheirOwnSection) {
  ReportInput in = Fake();
  Claim ev3 = Make("ev3", ClaimOutcome::kOursOnly, "ours: on the brick", "", {});
  ev3.section = kRealEv3Section;
  in.claims.insert(in.claims.begin() + 1, ev3);
  const std::string md = ReportMarkdown(in);
  const std::size_t heading = md.find(std::string("\n## ") + kRealEv3Section + "\n");
  ASSERT_NE(heading, std::string::npos);
  EXPECT_LT(md.find("| claim d (Sec. 4.d, d)"), heading);  // the paper's rows before it
  EXPECT_GT(md.find("| claim ev3 ("), heading);
  EXPECT_LT(md.find("| claim ev3 ("), md.find("## Details"));
  EXPECT_NE(md.find("This is --quick"), std::string::npos);
  EXPECT_NE(md.find("**5 claims:"), std::string::npos);
  const std::string html = ReportHtml(in);
  const std::size_t section = html.find("<section id='real-ev3'>");
  ASSERT_NE(section, std::string::npos);
  EXPECT_GT(html.find("id='claim-ev3'"), section);
  EXPECT_LT(html.find("id='claim-d'"), section);
  // Without such claims there is no such section.
  EXPECT_EQ(ReportMarkdown(Fake()).find(kRealEv3Section), std::string::npos);
  EXPECT_EQ(ReportHtml(Fake()).find("real-ev3"), std::string::npos);
}

TEST(ReportWrite, WritesTheThreeFiles) {
  const fs::path dir = fs::temp_directory_path() / ("nfoc_test_report_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const ReportInput in = Fake();
  WriteReport(dir.string(), in);
  for (const auto& [name, want] :
       {std::pair<std::string, std::string>{"README.md", ReportMarkdown(in)},
        {"index.html", ReportHtml(in)},
        {"claims.json", ReportClaimsJson(in)}}) {
    std::ifstream f(dir / name);
    std::stringstream got;
    got << f.rdbuf();
    EXPECT_EQ(got.str(), want) << name;
  }
  fs::remove_all(dir);
}

TEST(ReportInputFrom, CopiesTheMeasuredReport) {
  ReproduceReport rep;
  rep.claims = Fake().claims;
  rep.figures = {"fig06.png"};
  rep.warnings = {"fig07: gnuplot failed"};
  rep.seconds = 3.0;
  const ReportInput in = MakeReportInput(rep, false);
  EXPECT_EQ(in.claims.size(), 4u);
  EXPECT_EQ(in.figures, rep.figures);
  EXPECT_EQ(in.warnings, rep.warnings);
  EXPECT_FALSE(in.quick);
  const std::string h = ReportHtml(in);
  EXPECT_NE(h.find("<code>nfoc reproduce</code> in 3 s"), std::string::npos);
  EXPECT_NE(h.find("Not drawn: fig07: gnuplot failed"), std::string::npos);
}

}  // namespace
}  // namespace nfoc
