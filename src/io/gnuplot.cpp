#include "nfoc/io/gnuplot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"

extern char** environ;

namespace nfoc {

namespace fs = std::filesystem;

const char* ToString(GnuplotStatus status) {
  switch (status) {
    case GnuplotStatus::kOk:
      return "ok";
    case GnuplotStatus::kNotFound:
      return "not_found";
    case GnuplotStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

GnuplotStatus ParseGnuplotStatus(std::string_view name, std::string_view field) {
  return internal::ParseName(
      name, field, {GnuplotStatus::kOk, GnuplotStatus::kNotFound, GnuplotStatus::kFailed});
}

std::string GnuplotQuote(std::string_view text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

namespace {

std::string Section(const std::string& terminal, const std::string& output,
                    const std::string& body) {
  return fmt::format("reset\nset terminal {}\nset output {}\n{}\nunset output\n", terminal,
                     GnuplotQuote(output), body);
}

// The first line of gnuplot's messages that says something (it prints the offending line, a
// caret, then "file", line N: message).
std::string FirstMessage(const std::string& log_path) {
  std::ifstream in(log_path);
  std::string line, last_useful;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t^") == std::string::npos) continue;
    last_useful = line;
    if (line.find("line ") != std::string::npos && line.find(':') != std::string::npos) break;
  }
  for (char& c : last_useful)
    if (static_cast<unsigned char>(c) < 0x20) c = ' ';
  return last_useful;
}

}  // namespace

bool GnuplotOptions::IsValid(std::string* why) const {
  FieldError e;
  if (!png && !svg)
    e = {"figure", "no output format asked for"};
  else if (width <= 0 || height <= 0)
    e = {"figure", fmt::format("size {}x{} is not positive", width, height)};
  return internal::ReportValid(e, why);
}

void GnuplotOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

GnuplotResult RenderGnuplot(const std::string& body, const std::string& output_base,
                            const GnuplotOptions& options) {
  options.Validate();
  const fs::path base(output_base);
  const fs::path dir = base.has_parent_path() ? base.parent_path() : fs::path(".");
  const std::string name = base.filename().string();
  if (name.empty()) throw InputError("figure", fmt::format("'{}' names no file", output_base));

  GnuplotResult r;
  r.script = output_base + ".gp";
  const std::string font = GnuplotQuote(options.font);
  std::string script =
      fmt::format("# Written by nfoc. Re-run in this directory with: gnuplot {}.gp\n", name);
  std::vector<std::string> outputs;
  if (options.png) {
    script += Section(
        fmt::format("pngcairo size {},{} enhanced font {}", options.width, options.height, font),
        name + ".png", body);
    outputs.push_back(name + ".png");
  }
  if (options.svg) {
    script += Section(fmt::format("svg size {},{} dynamic enhanced font {} background '#ffffff'",
                                  options.width, options.height, font),
                      name + ".svg", body);
    outputs.push_back(name + ".svg");
  }
  WriteFileAtomically(r.script, script, "figure");

  // Stale figures from an earlier run must not pass for this run's.
  for (const std::string& o : outputs) std::remove((dir / o).c_str());
  const std::string log = output_base + ".log";

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  // The log path is opened before the chdir, so a relative base works for both.
  posix_spawn_file_actions_addchdir_np(&actions, dir.c_str());
  const std::string script_name = name + ".gp";
  std::vector<char*> argv = {const_cast<char*>(options.program.c_str()),
                             const_cast<char*>(script_name.c_str()), nullptr};
  pid_t pid = 0;
  const int spawn_error =
      posix_spawnp(&pid, options.program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawn_error != 0) {
    r.status = GnuplotStatus::kNotFound;
    r.message = fmt::format(
        "cannot run '{}': {} (install gnuplot, e.g. apt-get install "
        "gnuplot-nox)",
        options.program, std::strerror(spawn_error));
    std::remove(log.c_str());
    return r;
  }
  int wstatus = 0;
  while (waitpid(pid, &wstatus, 0) < 0)
    if (errno != EINTR) {
      r.status = GnuplotStatus::kFailed;
      r.message = fmt::format("waiting for '{}': {}", options.program, std::strerror(errno));
      return r;
    }
  if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 127) {
    // The shell convention for "command not found", should a wrapper script stand in for it.
    r.status = GnuplotStatus::kNotFound;
    r.message = fmt::format("cannot run '{}' (exit 127)", options.program);
    return r;
  }
  if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0) {
    r.status = GnuplotStatus::kFailed;
    const std::string how = WIFEXITED(wstatus) ? fmt::format("exit {}", WEXITSTATUS(wstatus))
                                               : fmt::format("signal {}", WTERMSIG(wstatus));
    r.message = fmt::format("{} failed on {} ({}): {} (full messages in {})", options.program,
                            r.script, how, FirstMessage(log), log);
    return r;
  }
  for (const std::string& o : outputs) {
    std::error_code ec;
    const fs::path p = dir / o;
    if (!fs::exists(p, ec) || fs::file_size(p, ec) == 0) {
      r.status = GnuplotStatus::kFailed;
      r.message =
          fmt::format("{} ran on {} but wrote no {}", options.program, r.script, p.string());
      return r;
    }
    r.outputs.push_back(base.has_parent_path() ? p.string() : o);
  }
  std::remove(log.c_str());
  return r;
}

}  // namespace nfoc
