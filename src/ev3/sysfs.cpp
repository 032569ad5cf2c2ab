#include "nfoc/ev3/sysfs.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

namespace nfoc::ev3 {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kDegToRad = 0.017453292519943295;

bool Fail(std::string* why, const std::string& path, std::string_view what) {
  if (why) *why = path + ": " + std::string(what);
  return false;
}

std::string Trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  std::size_t i = 0;
  while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  return s.substr(i);
}

// The subdirectories of @p dir in name order (sensor0, sensor1, ...); empty when none or absent.
std::vector<std::string> Entries(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    out.push_back(it->path().string());
  std::sort(out.begin(), out.end());
  return out;
}

bool EndsWith(std::string_view s, std::string_view tail) {
  return s.size() >= tail.size() && s.substr(s.size() - tail.size()) == tail;
}

std::string Join(const std::string& root, std::string_view rest) {
  std::string r = root.empty() ? std::string("/") : root;
  if (r.back() != '/') r += '/';
  return r + std::string(rest);
}

}  // namespace

std::optional<std::string> ReadAttribute(const std::string& path, std::string* why) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    Fail(why, path, std::strerror(errno));
    return std::nullopt;
  }
  char buf[256];
  std::string text;
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      Fail(why, path, std::strerror(e));
      return std::nullopt;
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > 4096) break;  // no ev3dev attribute is this long
  }
  ::close(fd);
  return Trim(std::move(text));
}

std::optional<long> ReadIntAttribute(const std::string& path, std::string* why) {
  const std::optional<std::string> text = ReadAttribute(path, why);
  if (!text) return std::nullopt;
  long value = 0;
  const char* first = text->data();
  const char* last = first + text->size();
  const auto [end, ec] = std::from_chars(first, last, value);
  if (text->empty() || ec != std::errc() || end != last) {
    Fail(why, path, "expected an integer, got '" + text->substr(0, 40) + "'");
    return std::nullopt;
  }
  return value;
}

bool WriteAttribute(const std::string& path, std::string_view text, std::string* why) {
  // O_TRUNC: an emulated tree is a regular file; sysfs ignores it.
  const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
  if (fd < 0) return Fail(why, path, std::strerror(errno));
  ssize_t n;
  do {
    n = ::write(fd, text.data(), text.size());
  } while (n < 0 && errno == EINTR);
  const int e = errno;
  ::close(fd);
  if (n < 0) return Fail(why, path, std::strerror(e));
  if (static_cast<std::size_t>(n) != text.size()) return Fail(why, path, "short write");
  return true;
}

int DutyCycleSp(double percent) {
  if (std::isnan(percent)) return 0;
  return static_cast<int>(std::lround(std::clamp(percent, -100.0, 100.0)));
}

std::optional<Ev3Brick> Ev3Brick::Open(const std::string& root, const Ev3Ports& ports,
                                       std::string* why) {
  Ev3Brick b;
  // The gyro: the sensor whose driver_name is the gyro's (on the named port, if one is named).
  const std::string sensors = Join(root, "sys/class/lego-sensor");
  std::string wrong;  // a sensor on the named port that is not the gyro
  for (const std::string& dir : Entries(sensors)) {
    const auto driver = ReadAttribute(dir + "/driver_name", why);
    if (!driver) return std::nullopt;
    if (!ports.gyro.empty()) {
      const auto address = ReadAttribute(dir + "/address", why);
      if (!address) return std::nullopt;
      if (!EndsWith(*address, ports.gyro)) continue;
    }
    if (*driver != kGyroDriver) {
      if (wrong.empty())
        wrong = dir + "/driver_name: '" + *driver + "', not the gyro (" + std::string(kGyroDriver) +
                ")";
      continue;
    }
    b.gyro_dir_ = dir;
    break;
  }
  if (b.gyro_dir_.empty()) {
    if (why)
      *why = !wrong.empty() ? wrong
                            : sensors + ": no sensor with driver_name " + std::string(kGyroDriver) +
                                  (ports.gyro.empty() ? "" : " on port " + ports.gyro);
    return std::nullopt;
  }
  if (!ReadAttribute(b.gyro_dir_ + "/mode", why)) return std::nullopt;
  if (!ReadIntAttribute(b.gyro_dir_ + "/value0", why)) return std::nullopt;

  // The motors, by the end of their address.
  const std::string motors = Join(root, "sys/class/tacho-motor");
  const std::vector<std::string> dirs = Entries(motors);
  for (MotorFiles* m : {&b.left_, &b.right_}) {
    const std::string& port = m == &b.left_ ? ports.left_motor : ports.right_motor;
    for (const std::string& dir : dirs) {
      const auto address = ReadAttribute(dir + "/address", why);
      if (!address) return std::nullopt;
      if (EndsWith(*address, port)) {
        m->dir = dir;
        break;
      }
    }
    if (m->dir.empty()) {
      Fail(why, motors, "no tacho-motor on port " + port);
      return std::nullopt;
    }
    const auto counts = ReadIntAttribute(m->dir + "/count_per_rot", why);
    if (!counts) return std::nullopt;
    if (*counts <= 0) {
      Fail(why, m->dir + "/count_per_rot", "must be positive, got " + std::to_string(*counts));
      return std::nullopt;
    }
    m->rad_per_count = kTwoPi / static_cast<double>(*counts);
    if (!ReadIntAttribute(m->dir + "/position", why)) return std::nullopt;
    // Written, not read, by the runtime; they must exist (sysfs attributes cannot be created).
    for (const char* attr : {"/duty_cycle_sp", "/command"}) {
      const std::string path = m->dir + attr;
      if (::access(path.c_str(), W_OK) != 0) {
        Fail(why, path, std::strerror(errno));
        return std::nullopt;
      }
    }
  }
  if (b.left_.dir == b.right_.dir) {
    Fail(why, b.left_.dir, "is both the left and the right motor");
    return std::nullopt;
  }

  // The battery: the first power supply with a voltage.
  const std::string supplies = Join(root, "sys/class/power_supply");
  for (const std::string& dir : Entries(supplies)) {
    if (::access((dir + "/voltage_now").c_str(), F_OK) == 0) {
      b.battery_ = dir + "/voltage_now";
      break;
    }
  }
  if (b.battery_.empty()) {
    Fail(why, supplies, "no power supply with voltage_now");
    return std::nullopt;
  }
  double volts = 0.0;
  if (!b.ReadBattery(&volts, why)) return std::nullopt;
  if (!(volts > 0.0 && volts <= 20.0)) {
    Fail(why, b.battery_, "battery voltage outside (0, 20] V: " + std::to_string(volts) + " V");
    return std::nullopt;
  }

  if (!WriteAttribute(b.gyro_dir_ + "/mode", "GYRO-RATE", why)) return std::nullopt;
  return b;
}

bool Ev3Brick::ReadGyro(double* rate_rad_s, std::string* why) const {
  const auto v = ReadIntAttribute(gyro_dir_ + "/value0", why);
  if (!v) return false;
  *rate_rad_s = static_cast<double>(*v) * kDegToRad;
  return true;
}

bool Ev3Brick::ReadWheels(double* left_rad, double* right_rad, std::string* why) const {
  const auto l = ReadIntAttribute(left_.dir + "/position", why);
  if (!l) return false;
  const auto r = ReadIntAttribute(right_.dir + "/position", why);
  if (!r) return false;
  *left_rad = static_cast<double>(*l) * left_.rad_per_count;
  *right_rad = static_cast<double>(*r) * right_.rad_per_count;
  return true;
}

bool Ev3Brick::ReadBattery(double* volts, std::string* why) const {
  const auto uv = ReadIntAttribute(battery_, why);
  if (!uv) return false;
  *volts = static_cast<double>(*uv) * 1e-6;
  return true;
}

bool Ev3Brick::SetDuty(double left_percent, double right_percent, std::string* why) const {
  return WriteAttribute(left_.dir + "/duty_cycle_sp", std::to_string(DutyCycleSp(left_percent)),
                        why) &&
         WriteAttribute(right_.dir + "/duty_cycle_sp", std::to_string(DutyCycleSp(right_percent)),
                        why);
}

bool Ev3Brick::RunDirect(std::string* why) const {
  return WriteAttribute(left_.dir + "/command", "run-direct", why) &&
         WriteAttribute(right_.dir + "/command", "run-direct", why);
}

bool Ev3Brick::Stop(std::string* why) const {
  bool ok = true;
  std::string first;
  for (const MotorFiles* m : {&left_, &right_}) {
    std::string w;
    // The command first: it is what stops the motor; the duty is only tidied.
    if (!WriteAttribute(m->dir + "/command", "stop", &w) && ok) ok = false, first = w;
    if (!WriteAttribute(m->dir + "/duty_cycle_sp", "0", &w) && ok) ok = false, first = w;
  }
  if (!ok && why) *why = first;
  return ok;
}

}  // namespace nfoc::ev3
