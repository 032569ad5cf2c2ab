// The emulated EV3 brick around a real nfoc-ev3 process (README, "On the EV3"; CTest's ev3_*
// tests and scripts/build-ev3.sh's run under qemu). Lays out an ev3dev tree in a temporary
// directory, runs the robot in it (EmulatedBrick), starts the command after `--` with
// `--sysfs-root DIR` appended, and checks what the brick saw:
//   ev3_brick [--pitch DEG] [--fault none|gyro-removed|gyro-nan|stall|sigint|sigterm]
//             [--fault-at S] [--expect-exit N] [--expect balanced|stopped|untouched]
//             [--layout ok|no-value0|wrong-gyro] [--timeout S] -- COMMAND...
// balanced: over the last second before the motors were stopped |pitch| stayed below 8 deg, the
// peak pitch below 45 deg, and the two wheels within 30 deg of each other when stopped (the
// heading hold against a 5 % weaker right motor). The robot balances in a limit cycle: 1.1-1.3
// deg in the last second of `nfoc simulate --sensors ev3 --estimator gyro --period 0.004`,
// 2.7-5.3 deg here on a shared, loaded machine (wake-ups about 1 ms late on average, a few
// percent of overruns; which part of the difference that explains is not separated). A fall
// ends at 90 deg.
// stopped: both motors' command is `stop` at the end (every expectation but untouched checks it).
// untouched: bad input; both commands still empty and duty_cycle_sp still 0; one stderr line
// naming a path under the tree.
// The harness asks for SCHED_FIFO (inherited by the runtime and the brick's thread) where it may:
// on a loaded machine the 4 ms loop would otherwise overrun for want of a CPU.
// The tree lives in /dev/shm where it can. A failed run whose brick thread itself went a quarter
// second without a tick is void and run again, up to three times, each void run said so.
// Exit 0 when every check passes, 1 otherwise, 2 for bad usage.
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "nfoc/ev3/emulated_brick.hpp"
#include "nfoc/ev3/sysfs.hpp"

namespace {

using nfoc::ev3::BrickFault;

struct Config {
  double pitch_deg = 10.0, fault_at = 1.0, timeout = 60.0;
  int expect_exit = 0;
  std::string fault = "none", expect = "balanced", layout = "ok";
  std::vector<std::string> cmd;
};

std::string Slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int Usage(const std::string& why) {
  std::cerr << "ev3_brick: " << why << "\n";
  return 2;
}

// One run of the command against a fresh tree: 0 when every check passed, 1 when one failed, 2
// for bad usage; *longest_gap_s is the brick's longest tick gap.
int RunOnce(const Config& c, double* longest_gap_s) {
  std::vector<std::string> cmd = c.cmd;
  // Memory, as sysfs is: on a disk the brick's create-and-rename can wait on the journal.
  std::string dir = "/tmp";
  if (access("/dev/shm", W_OK) == 0) dir = "/dev/shm";
  std::string tmpl = dir + "/ev3_brick.XXXXXX";
  if (!mkdtemp(tmpl.data())) return Usage("mkdtemp failed in " + dir);
  const std::string root = tmpl;
  nfoc::ev3::EmulatedBrickOptions opt;
  opt.pitch0_rad = c.pitch_deg * 0.017453292519943295;
  nfoc::ev3::EmulatedBrick brick(root, opt);
  if (c.layout == "no-value0") {
    brick.Inject(BrickFault::kGyroRemoved);  // removed at the first tick, never written
  } else if (c.layout == "wrong-gyro") {     // a touch sensor where the gyro was
    std::ofstream(brick.gyro_dir() + "/driver_name") << "lego-ev3-touch\n";
  } else if (c.layout != "ok") {
    return Usage("unknown layout " + c.layout);
  }
  brick.Start();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the tree as the layout says

  cmd.push_back("--sysfs-root");
  cmd.push_back(root);
  const std::string err_path = root + "/stderr.txt";
  const pid_t pid = fork();
  if (pid == 0) {
    std::freopen(err_path.c_str(), "w", stderr);
    std::vector<char*> args;
    for (std::string& s : cmd) args.push_back(s.data());
    args.push_back(nullptr);
    execvp(args[0], args.data());
    std::perror("exec");
    _exit(127);
  }

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  bool injected = c.fault == "none", timed_out = false;
  int status = 0;
  std::vector<std::pair<double, double>> pitch;  // (time since release, pitch), every 5 ms
  for (;;) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    const double t = std::chrono::duration<double>(Clock::now() - start).count();
    if (const nfoc::ev3::BrickState now = brick.state(); now.released && !now.stopped)
      pitch.emplace_back(now.t_s, now.x(2));
    if (!injected && brick.state().released && brick.state().t_s >= c.fault_at) {
      injected = true;
      if (c.fault == "gyro-removed")
        brick.Inject(BrickFault::kGyroRemoved);
      else if (c.fault == "gyro-nan")
        brick.Inject(BrickFault::kGyroNotANumber);
      else if (c.fault == "stall")
        brick.Inject(BrickFault::kStall);
      else if (c.fault == "sigint")
        kill(pid, SIGINT);
      else if (c.fault == "sigterm")
        kill(pid, SIGTERM);
      else {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        return Usage("unknown fault " + c.fault);
      }
    }
    if (t > c.timeout) {
      timed_out = true;
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the brick sees the last writes
  brick.Join();

  const nfoc::ev3::BrickState s = brick.state_at_stop();
  *longest_gap_s = s.longest_tick_gap_s;
  const std::string err = Slurp(err_path);
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::string cmd0 = Slurp(brick.motor_dir(0) + "/command"),
              cmd1 = Slurp(brick.motor_dir(1) + "/command");
  std::vector<std::string> failures;
  if (timed_out) failures.push_back("timed out");
  if (code != c.expect_exit)
    failures.push_back("exit " + std::to_string(code) + ", expected " +
                       std::to_string(c.expect_exit));
  const double deg = 57.29577951308232;
  double last_second = 0.0;  // max |pitch| [deg] in the last second before the stop
  for (const auto& [t, psi] : pitch)
    if (t >= s.t_s - 1.0 && t <= s.t_s) last_second = std::max(last_second, std::abs(psi) * deg);
  if (c.expect == "untouched") {
    if (!cmd0.empty() || !cmd1.empty()) failures.push_back("a motor was commanded");
    for (int i = 0; i < 2; ++i)
      if (Slurp(brick.motor_dir(i) + "/duty_cycle_sp") != "0\n")
        failures.push_back("a duty cycle was written");
    if (std::count(err.begin(), err.end(), '\n') != 1 || err.find(root) == std::string::npos)
      failures.push_back("stderr is not one line naming a path in the tree");
  } else {
    if (cmd0 != "stop" || cmd1 != "stop")
      failures.push_back("motor commands at the end: '" + cmd0 + "', '" + cmd1 + "', not stop");
    if (c.expect == "balanced") {
      if (!(s.t_s > 1.0 && last_second < 8.0))
        failures.push_back("not balanced: |pitch| up to " + std::to_string(last_second) +
                           " deg in the last second");
      if (!(s.peak_abs_pitch_rad * deg < 45.0)) failures.push_back("peak pitch beyond 45 deg");
      if (!(std::abs(2 * s.delta_rad) * deg < 30.0))
        failures.push_back("wheels apart by more than 30 deg (heading)");
    } else if (c.expect != "stopped") {
      return Usage("unknown expectation " + c.expect);
    }
  }
  std::printf(
      "ev3_brick: exit %d after %.2f s balancing; at stop: pitch %.3f deg, pitch rate %.2f deg/s, "
      "wheel angle %.1f deg, wheel difference %.1f deg; peak pitch %.2f deg, %.2f deg in the last "
      "second; motors '%s' '%s'; the brick's longest tick gap %.1f ms\n",
      code, s.t_s, s.x(2) * deg, s.x(3) * deg, s.x(0) * deg, 2 * s.delta_rad * deg,
      s.peak_abs_pitch_rad * deg, last_second, cmd0.c_str(), cmd1.c_str(),
      1e3 * s.longest_tick_gap_s);
  std::printf("ev3_brick: runtime's stderr: %s", err.c_str());
  std::error_code ec;
  std::filesystem::remove_all(root, ec);
  for (const std::string& f : failures) std::printf("ev3_brick: FAIL: %s\n", f.c_str());
  return failures.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Config c;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") {
      for (++i; i < argc; ++i) c.cmd.emplace_back(argv[i]);
      break;
    }
    if (i + 1 >= argc) return Usage("missing value for " + a);
    const std::string v = argv[++i];
    if (a == "--pitch")
      c.pitch_deg = std::atof(v.c_str());
    else if (a == "--fault")
      c.fault = v;
    else if (a == "--fault-at")
      c.fault_at = std::atof(v.c_str());
    else if (a == "--expect-exit")
      c.expect_exit = std::atoi(v.c_str());
    else if (a == "--expect")
      c.expect = v;
    else if (a == "--layout")
      c.layout = v;
    else if (a == "--timeout")
      c.timeout = std::atof(v.c_str());
    else
      return Usage("unknown option " + a);
  }
  if (c.cmd.empty()) return Usage("no command after --");

  sched_param prio{};
  prio.sched_priority = 10;
  sched_setscheduler(0, SCHED_FIFO, &prio);  // best effort: the checks do not depend on it

  // A failed run is repeated only when the brick's own thread missed ticks for half the runtime's
  // stale-sensor time: the runtime then saw frozen files through no fault of its own (the brick
  // integrates the gap in one go, so the robot falls too).
  constexpr int kAttempts = 3;
  constexpr double kBrickStall_s = 0.25;
  for (int attempt = 1;; ++attempt) {
    double gap_s = 0.0;
    const int rc = RunOnce(c, &gap_s);
    if (rc != 1 || gap_s < kBrickStall_s) return rc;
    if (attempt == kAttempts) {
      std::printf("ev3_brick: FAIL: the brick's thread stalled (up to %.2f s) on all %d attempts\n",
                  gap_s, kAttempts);
      return 1;
    }
    std::printf(
        "ev3_brick: attempt %d void: the emulated brick went %.2f s without a tick (this "
        "machine's scheduling, not the runtime under test); running it again\n",
        attempt, gap_s);
  }
}
