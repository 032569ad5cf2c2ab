// The library-wide contract (issue 16 item 2): every Options struct answers IsValid(&why) without
// throwing and Validate() throws the same text as InputError(field, what); every enum's ToString
// has an inverse; a CareSummary's origin says how P was produced, whatever the method asked for.
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>

#include "nfoc/analysis/controllability.hpp"
#include "nfoc/analysis/recovery_bound.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/ev3/gain_table.hpp"
#include "nfoc/ev3/runtime.hpp"
#include "nfoc/experiments/grid_axis.hpp"
#include "nfoc/experiments/range_search.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_fixed.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"
#include "nfoc/riccati/dare.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/basin.hpp"
#include "nfoc/twr/bound.hpp"
#include "nfoc/twr/bound_comparison.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/ev3_sensors.hpp"
#include "nfoc/twr/fall_certificate.hpp"
#include "nfoc/twr/measured_controller.hpp"
#include "nfoc/twr/monte_carlo.hpp"
#include "nfoc/twr/paper_reproduction.hpp"
#include "nfoc/twr/range.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sensed_controller.hpp"

namespace nfoc {
namespace {

// --- Options: IsValid and Validate agree ------------------------------------------------------

// A default-constructed O passes both forms; `bad` fails IsValid with "field: what" and Validate
// throws InputError(field, what) with exactly that text. For the solver options, whose field is the
// struct's name and whose IsValid message names the member, the thrown text is "Struct: why".
template <class O>
void ExpectContract(const O& bad, const std::string& field, const std::string& expected_what,
                    bool struct_named = false) {
  SCOPED_TRACE(field);
  const O good;
  std::string why;
  EXPECT_TRUE(good.IsValid(&why)) << why;
  EXPECT_TRUE(good.IsValid(nullptr));
  EXPECT_NO_THROW(good.Validate());
  why.clear();
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_FALSE(bad.IsValid(nullptr));
  try {
    bad.Validate();
    ADD_FAILURE() << "Validate() did not throw";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field);
    EXPECT_EQ(std::string(e.what()), struct_named ? field + ": " + why : why);
    EXPECT_EQ(std::string(e.what()), expected_what);
  }
}

TEST(OptionsContract, CoreOptions) {
  SimulationOptions sim;
  sim.dt = 0.0;
  ExpectContract(sim, "dt", "dt: must be > 0, got 0");
  SimulationOptions delay;
  delay.compute_delay = true;
  ExpectContract(delay, "compute_delay", "compute_delay: needs a control_period > 0");

  RangeSearchOptions range;
  range.hi_deg = -1.0;
  ExpectContract(range, "hi", "hi: must exceed lo (-1 <= 0)");

  ControllabilityOptions ctrb;
  ctrb.relative_tolerance = 1.0;
  ExpectContract(ctrb, "relative_tolerance", "relative_tolerance: must be in (0, 1), got 1");

  GnuplotOptions gnuplot;
  gnuplot.png = gnuplot.svg = false;
  ExpectContract(gnuplot, "figure", "figure: no output format asked for");

  RecoveryOptions recovery;
  recovery.box = Eigen::VectorXd::Ones(3);
  RecoveryOptions recovery_bad = recovery;
  recovery_bad.min_time = 5.0;
  std::string recovery_why;
  EXPECT_TRUE(recovery.IsValid(3, &recovery_why)) << recovery_why;
  EXPECT_FALSE(recovery.IsValid(2, nullptr)) << "a box of the wrong dimension";
  EXPECT_FALSE(recovery_bad.IsValid(3, &recovery_why));
  EXPECT_EQ(recovery_why, "min_time: must lie in (0, horizon)");
  RecoveryBoundOptions bound_options;
  bound_options.recovery = recovery_bad;
  EXPECT_FALSE(bound_options.IsValid(3, &recovery_why));
  try {
    bound_options.Validate(3);
    ADD_FAILURE() << "no throw";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "min_time");
    EXPECT_EQ(std::string(e.what()), recovery_why);
  }

  CareOptions care;
  care.refinement_steps = 21;
  ExpectContract(care, "CareOptions", "CareOptions: refinement_steps must be in [0, 20], got 21",
                 true);
  DareOptions dare;
  dare.residual_tolerance = 0.0;
  std::string dare_why;
  ASSERT_FALSE(dare.IsValid(&dare_why));
  ExpectContract(dare, "DareOptions", "DareOptions: " + dare_why, true);
  MultiprecisionCareOptions mp;
  mp.bits = 63;
  std::string mp_why;
  ASSERT_FALSE(mp.IsValid(&mp_why));
  EXPECT_NE(mp_why.find("bits"), std::string::npos) << mp_why;
  ExpectContract(mp, "MultiprecisionCareOptions", "MultiprecisionCareOptions: " + mp_why, true);
  PrecisionOptions precision;
  precision.start_bits = 1024;
  precision.max_bits = 512;
  std::string precision_why;
  ASSERT_FALSE(precision.IsValid(&precision_why));
  ExpectContract(precision, "precision", "precision: " + precision_why, true);
  FixedCareOptions fixed;
  fixed.min_steps = fixed.max_steps + 1;
  ExpectContract(fixed, "FixedCareOptions",
                 "FixedCareOptions: min_steps must be in [0, max_steps = 6], got 7", true);

  WarmStartOptions warm;
  warm.max_iterations = 0;
  ExpectContract(warm, "WarmStartOptions",
                 "WarmStartOptions: max_iterations must be in [1, 20], got 0", true);
}

TEST(OptionsContract, RobotOptions) {
  StabilityCriterion criterion;
  criterion.max_pitch_deg = -1.0;
  ExpectContract(criterion, "criterion.max_pitch_deg",
                 "criterion.max_pitch_deg: must be > 0, got -1");

  TwrWeights weights;
  weights.R(1) = 0.0;
  ExpectContract(weights, "weights.R[1]", "weights.R[1]: must be > 0, got 0");

  TwrRunOptions run;
  run.reference_deg = std::nan("");
  ExpectContract(run, "reference", "reference: must be finite, got nan");
  StepLadderOptions ladder;
  ladder.min_dt = 0.0;
  ExpectContract(ladder, "min_dt", "min_dt: must be > 0, got 0");
  PitchSearchOptions search;
  search.scan_step_deg = 0.1;
  ExpectContract(search, "scan_step", "scan_step: must be at least the resolution");
  PitchSearchOptions search_off = search;
  search_off.enabled = false;
  EXPECT_TRUE(search_off.IsValid(nullptr)) << "a disabled search is not checked";

  MeasurementOptions measurement;
  measurement.delay_steps = -1;
  ExpectContract(measurement, "delay_steps", "delay_steps: must be >= 0");

  TwrRecoveryBox box;
  box.pitch_deg = 0.0;
  ExpectContract(box, "box", "box: the pitch half-width must be positive and finite, is 0");
  TwrBoundOptions bound;
  bound.box = box;  // a nested struct's error comes out under its own field
  ExpectContract(bound, "box", "box: the pitch half-width must be positive and finite, is 0");

  BoundComparisonOptions comparison;
  comparison.limits_V.clear();
  ExpectContract(comparison, "limits_V", "limits_V: needs at least one limit");
  BoundComparisonOptions margin;
  margin.range_margin_deg = 0.0;
  std::string margin_why;
  ASSERT_FALSE(margin.IsValid(&margin_why));
  ExpectContract(margin, "range_margin_deg", margin_why);

  FallCertificateOptions fall;
  fall.max_pitch_deg = 181.0;
  ExpectContract(fall, "max_pitch", "max_pitch: must lie in (0, 180] deg, is 181");
  FallCertificateOptions fall_step;
  fall_step.step_s = 1.0;  // longer than the horizon
  ExpectContract(fall_step, "step", "step: must lie in (0, horizon], is 1");
  FallCertificateOptions fall_steps;
  fall_steps.step_s = 1e-9;
  ExpectContract(fall_steps, "step",
                 "step: must be at least horizon / 1e7 (the enclosure's step count)");

  ParameterSpread spread;
  spread.percent[0] = 100.0;
  std::string spread_why;
  ASSERT_FALSE(spread.IsValid(&spread_why));
  ExpectContract(spread, "spread", spread_why);

  MonteCarloOptions mc;
  mc.runs = 0;
  ExpectContract(mc, "runs", "runs: must be at least 1");
  MonteCarloOptions mc_pitch;
  mc_pitch.run.pitch_deg = 1e308;  // outside the criterion: bad input, not an unstable run
  ExpectContract(mc_pitch, "pitch",
                 "pitch: initial pitch must be finite and within the stability criterion's "
                 "+-135 deg, got 1e+308");
  MonteCarloOptions mc_sim;
  mc_sim.run.sim.duration = -1.0;
  ExpectContract(mc_sim, "duration", "duration: must be > 0, got -1");

  BasinOptions basin;
  basin.pitch_rate_deg_s = GridAxis::Linear(1.0, 0.0, 5);
  ExpectContract(basin, "pitch-rate-range", "pitch-rate-range: needs A < B, got 1:0");
  BasinOptions basin_scenario;  // TwrScenario validates by throwing; BasinOptions still reports
  basin_scenario.scenario.weights.Q(0) = -1.0;
  ExpectContract(basin_scenario, "weights.Q[0]", "weights.Q[0]: must be >= 0, got -1");

  SensorLoopOptions loop;
  loop.ekf.acceleration_noise = -1.0;
  ExpectContract(loop, "acceleration_noise", "acceleration_noise: must be finite and >= 0, got -1");
  GyroEstimatorOptions gyro;
  gyro.calibration_s = -1.0;
  ExpectContract(gyro, "calibration_s", "calibration_s: must be finite and >= 0, got -1");
  EkfOptions ekf;
  ekf.bias_prior_rad_s = -1.0;
  ExpectContract(ekf, "bias_prior_rad_s", "bias_prior_rad_s: must be finite and >= 0, got -1");
  Ev3SensorParams sensors;
  sensors.drive.dead_band_percent = 100.0;
  ExpectContract(sensors, "sensors.dead_band_percent",
                 "sensors.dead_band_percent: must be in [0, 100), got 100");
}

TEST(OptionsContract, Ev3Options) {
  ev3::GainTableOptions table;
  table.pitch_nodes = 1;
  ExpectContract(table, "table_nodes", "table_nodes: need 2..1000 nodes each way, got 1 x 41");
  ev3::RuntimeOptions runtime;
  runtime.gyro_sign = 0.5;
  ExpectContract(runtime, "gyro_sign", "gyro_sign: must be 1 or -1, got 0.5");
  ev3::RuntimeOptions runtime_estimator;
  runtime_estimator.estimator.bias_time_constant_s = -2.0;
  ExpectContract(runtime_estimator, "bias_time_constant_s",
                 "bias_time_constant_s: must be finite and >= 0, got -2");
}

TEST(OptionsContract, GridAxisAndInitialPitchCheckWithoutThrowing) {
  const GridAxis bad = GridAxis::Linear(0.0, 1.0, 1000000);
  const FieldError e = bad.Check("pitch-range");
  ASSERT_TRUE(e);
  EXPECT_EQ(e.field, "pitch-range");
  try {
    bad.Validate("pitch-range");
    ADD_FAILURE() << "no throw";
  } catch (const InputError& thrown) {
    EXPECT_EQ(std::string(thrown.what()), e.field + ": " + e.what);
  }
  EXPECT_FALSE(GridAxis::Linear(-1.0, 1.0, 3).Check("x"));
  const StabilityCriterion c;
  EXPECT_FALSE(c.CheckInitialPitch(135.0));
  EXPECT_EQ(c.CheckInitialPitch(-135.5, "lo").field, "lo");
  EXPECT_TRUE(c.CheckInitialPitch(std::nan("")));
}

// --- Enums: ToString has an inverse ------------------------------------------------------------

// Every enum here numbers its enumerators 0, 1, ... and its ToString is a switch without a
// default (under -Wall -Werror a missing case does not build), returning "unknown" past the last
// one. So walking the values from 0 to the first "unknown" meets every enumerator: one added
// without a name, or with a name its Parse does not know, fails here.
template <class E, class Parse>
void ExpectRoundTrip(const char* enum_name, Parse parse, const std::string& field) {
  SCOPED_TRACE(enum_name);
  std::set<std::string> names;
  int count = 0;
  for (; count < 256; ++count) {
    const E e = static_cast<E>(count);
    const std::string name = ToString(e);
    if (name == "unknown") break;
    EXPECT_TRUE(names.insert(name).second) << "two enumerators are named " << name;
    EXPECT_EQ(parse(name), e) << name;
  }
  EXPECT_GE(count, 2);
  EXPECT_LT(count, 256) << "ToString never says unknown";
  try {
    parse("no-such-name");
    ADD_FAILURE() << "an unknown name was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field);
    for (const std::string& name : names)
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos)
          << e.what() << " does not list " << name;
  }
}

TEST(EnumNames, EveryEnumeratorRoundTrips) {
  auto with_field = [](auto parse) {
    return [parse](const std::string& name) { return parse(name, "f"); };
  };
  ExpectRoundTrip<Integrator>("Integrator", with_field(ParseIntegrator), "f");
  ExpectRoundTrip<RunStatus>("RunStatus", with_field(ParseRunStatus), "f");
  ExpectRoundTrip<Record>("Record", with_field(ParseRecord), "f");
  ExpectRoundTrip<CareStatus>("CareStatus", with_field(ParseCareStatus), "f");
  ExpectRoundTrip<CareMethod>("CareMethod", with_field(ParseCareMethod), "f");
  ExpectRoundTrip<CareOrigin>("CareOrigin", with_field(ParseCareOrigin), "f");
  ExpectRoundTrip<DareStatus>("DareStatus", with_field(ParseDareStatus), "f");
  ExpectRoundTrip<FixedCareStop>("FixedCareStop", with_field(ParseFixedCareStop), "f");
  ExpectRoundTrip<ClaimOutcome>("ClaimOutcome", with_field(ParseClaimOutcome), "f");
  ExpectRoundTrip<GnuplotStatus>("GnuplotStatus", with_field(ParseGnuplotStatus), "f");
  ExpectRoundTrip<RecoveryStatus>("RecoveryStatus", with_field(ParseRecoveryStatus), "f");
  ExpectRoundTrip<RecoveryBoundStatus>("RecoveryBoundStatus", with_field(ParseRecoveryBoundStatus),
                                       "f");
  ExpectRoundTrip<ev3::RunEnd>("RunEnd", with_field(ev3::ParseRunEnd), "f");
  // The older parsers, each with its own field and message.
  ExpectRoundTrip<QcReading>("QcReading", ParseQcReading, "qc");
  ExpectRoundTrip<SensorSet>("SensorSet", ParseSensorSet, "sensors");
  ExpectRoundTrip<EstimatorKind>("EstimatorKind", ParseEstimator, "estimator");
  ExpectRoundTrip<ControllerKind>("ControllerKind", ParseControllerKind, "controller");
}

// scenario.hpp's ToStrings are two-way conditionals, not switches, so the walk above cannot
// find their end; their enumerators are listed instead.
TEST(EnumNames, ScenarioEnumsRoundTrip) {
  for (SaturationModel m : {SaturationModel::kAugmented, SaturationModel::kClip})
    EXPECT_EQ(ParseSaturationModel(ToString(m)), m);
  for (LocDesign d : {LocDesign::kContinuous, LocDesign::kDiscrete})
    EXPECT_EQ(ParseLocDesign(ToString(d)), d);
  for (NfocDesign d : {NfocDesign::kContinuous, NfocDesign::kDiscrete})
    EXPECT_EQ(ParseNfocDesign(ToString(d)), d);
}

TEST(EnumNames, DefaultFieldsAndMessage) {
  try {
    ParseCareMethod("warm-newton");  // an origin, not a method one can ask for
    ADD_FAILURE() << "no throw";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "method");
    EXPECT_EQ(std::string(e.what()),
              "method: unknown name 'warm-newton', expected hamiltonian-schur or slicot-sb02od");
  }
  EXPECT_EQ(OriginOf(CareMethod::kHamiltonianSchur), CareOrigin::kHamiltonianSchur);
  EXPECT_EQ(OriginOf(CareMethod::kSlicotSb02od), CareOrigin::kSlicotSb02od);
}

// --- How P was produced --------------------------------------------------------------------

// A chain of n double integrators coupled through A(x) = A0 + 0.01 x1 E (E all ones): the
// frozen A moves with the state, so each update solves a new CARE from the previous P.
class CoupledChain final : public SdcPlant {
 public:
  explicit CoupledChain(Eigen::Index n) : n_(n) {}
  Eigen::Index state_dim() const override { return n_; }
  Eigen::Index input_dim() const override { return 1; }
  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override {
    A.setZero();
    for (Eigen::Index i = 0; i + 1 < n_; ++i) A(i, i + 1) = 1.0;
    A.array() += 0.01 * x(0);
    B.setZero();
    B(n_ - 1, 0) = 1.0;
  }
  void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const override {
    Eigen::MatrixXd A(n_, n_), B(n_, 1);
    Factorise(x, A, B);
    xdot = A * x + B * u;
  }

 private:
  Eigen::Index n_;
};

// The n > 8 warm path (Newton-Kleinman on the reference workspace) used to report the method of
// the reference solve it replaced.
TEST(CareOrigin, WarmUpdatesReportWarmNewtonOnBothPaths) {
  for (Eigen::Index n : {4, 10}) {
    SCOPED_TRACE(n);
    const CoupledChain plant(n);
    for (CareMethod method : {CareMethod::kHamiltonianSchur, CareMethod::kSlicotSb02od}) {
      CareOptions options;
      options.method = method;
      NfocController c(plant, Eigen::MatrixXd::Identity(n, n), Eigen::MatrixXd::Identity(1, 1),
                       options);
      Eigen::VectorXd x = Eigen::VectorXd::Constant(n, 0.1);
      const CareSummary& first = c.UpdateGain(x);
      ASSERT_TRUE(first.IsUsable()) << first.BriefReport();
      EXPECT_EQ(first.origin, OriginOf(method)) << "the first update has no previous P";
      x(0) = 0.11;
      const CareSummary& second = c.UpdateGain(x);
      ASSERT_TRUE(second.IsUsable()) << second.BriefReport();
      const NfocStats stats = c.stats();
      EXPECT_EQ(stats.warm_solves + stats.warm_fallbacks, 1);
      if (stats.warm_solves == 1) {
        EXPECT_EQ(second.origin, CareOrigin::kWarmNewton) << second.BriefReport();
        EXPECT_NE(second.BriefReport().find("warm-newton"), std::string::npos);
      } else {
        EXPECT_EQ(second.origin, OriginOf(method));
      }
      EXPECT_EQ(stats.precision.double_updates, 2);
    }
  }
}

// A 1% change of one coupling is well inside the warm path's reach for both sizes: the
// origin test above must not pass only through fallbacks.
TEST(CareOrigin, TheNearbyUpdateIsWarm) {
  for (Eigen::Index n : {4, 10}) {
    const CoupledChain plant(n);
    NfocController c(plant, Eigen::MatrixXd::Identity(n, n), Eigen::MatrixXd::Identity(1, 1));
    Eigen::VectorXd x = Eigen::VectorXd::Constant(n, 0.1);
    c.UpdateGain(x);
    x(0) = 0.11;
    EXPECT_EQ(c.UpdateGain(x).origin, CareOrigin::kWarmNewton) << n;
    EXPECT_EQ(c.stats().warm_solves, 1) << n;
  }
}

}  // namespace
}  // namespace nfoc
