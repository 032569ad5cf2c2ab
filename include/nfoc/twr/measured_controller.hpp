#pragma once
// What the controller sees is not the state: a measurement with Gaussian noise on the pitch and
// the pitch rate, and a control delay. MeasuredController wraps any controller u = -K(x) x and
// hands it the measurement taken `delay_steps` control updates earlier.
//
// Meant for the fixed-step loop (Integrator::kRk4), which calls Compute() once per step: there a
// delay of k steps is exactly k dt seconds. The adaptive integrator calls Compute() at every
// stage, so a step count would not be a time; use kRk4 with this wrapper.
//
// Reproducible: the noise comes from a SplitMix64 stream seeded by the caller and Box-Muller,
// both written out here (not <random>'s distributions, whose output the standard leaves to each
// library), so a seed gives the same numbers with any standard library.
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"

namespace nfoc {

/// SplitMix64 (Steele, Lea, Flood 2014): a 64-bit generator whose every seed is a good start.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed = 0) : state_(seed) {}
  std::uint64_t Next();
  /// Uniform in [0, 1): the top 53 bits.
  double Uniform01();
  /// Standard normal, Box-Muller (both values used, the second cached).
  double Normal();

 private:
  std::uint64_t state_;
  double cached_ = 0.0;
  bool have_cached_ = false;
};

/// A seed for stream @p stream of run @p run of an experiment seeded @p seed: hashes the three,
/// so nearby runs get unrelated streams and no run's numbers depend on any other run.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t run, std::uint64_t stream);

struct MeasurementOptions {
  double pitch_noise_deg = 0.0;         ///< std of the noise added to psi (state 3) [deg]
  double pitch_rate_noise_deg_s = 0.0;  ///< std of the noise added to psi_dot (state 4) [deg/s]
  int delay_steps = 0;                  ///< control updates between measurement and use

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field for negative or non-finite values.
  void Validate() const;
  bool is_identity() const {
    return pitch_noise_deg == 0.0 && pitch_rate_noise_deg_s == 0.0 && delay_steps == 0;
  }
};

/// u_k = inner(y_{k-d}) with y_j = x_j + noise on psi, psi_dot (radians inside), d the delay in
/// steps. The whole vector is delayed, the controller's own states too (x5, the tracking
/// integral; x6 of the saturation-augmented plant), as if all were read at the same instant.
/// Before d measurements exist, the first measurement y_0 stands for the earlier ones
/// (the robot held still at its initial state before t = 0). The history is a ring buffer of
/// d + 1 states allocated at construction: Compute() allocates nothing beyond what the inner
/// controller does.
class MeasuredController final : public ControllerWrapper {
 public:
  /// @p inner must outlive this wrapper and have at least the four TWR states.
  /// @throws InputError for invalid options.
  MeasuredController(Controller& inner, const MeasurementOptions& options,
                     std::uint64_t noise_seed);

  /// Starts a new run: forgets the history, restarts the noise from @p noise_seed and resets
  /// the inner controller.
  void Reset(std::uint64_t noise_seed);
  /// The same with the last seed given: a run's noise depends on its seed only (Simulate calls
  /// this at the start of every run).
  void Reset() override;

  bool Compute(const ConstVecRef& x, VecRef u) override;

  const MeasurementOptions& options() const { return options_; }
  /// The measurement handed to the inner controller by the last Compute().
  Eigen::Ref<const Eigen::VectorXd> last_measurement() const { return history_.col(last_read_); }

 private:
  MeasurementOptions options_;
  double pitch_sigma_rad_ = 0.0, rate_sigma_rad_s_ = 0.0;
  std::uint64_t seed_;
  SplitMix64 rng_;
  Eigen::MatrixXd history_;  // state_dim x (delay_steps + 1), column j % (d + 1) holds y_j
  long count_ = 0;           // measurements taken since Reset()
  Eigen::Index last_read_ = 0;
};

}  // namespace nfoc
