// Plants, controllers and closed-loop simulation for any plant, including plants written in
// Python: nfoc.SdcPlant subclassed (factorise(x) -> (A, B), dynamics(x, u) -> xdot) or built from
// two callables.
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <pybind11/stl.h>

#include "cart_pendulum.hpp"
#include "common.hpp"
#include "nfoc/control/lqr.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/sim/simulate.hpp"

namespace nfoc::python {
namespace {

// A plant whose A(x), B(x) and f(x, u) come from Python. The simulator may run with the GIL
// released (simulate() releases it), so each callback takes it back for its own duration.
class PyPlant : public SdcPlant {
 public:
  PyPlant(Eigen::Index n, Eigen::Index m, py::object factorise, py::object dynamics)
      : n_(n), m_(m), factorise_(std::move(factorise)), dynamics_(std::move(dynamics)) {}
  ~PyPlant() override {
    py::gil_scoped_acquire gil;  // the callables' references are dropped under the GIL
    factorise_ = py::object();
    dynamics_ = py::object();
  }
  Eigen::Index state_dim() const override { return n_; }
  Eigen::Index input_dim() const override { return m_; }

  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override {
    py::gil_scoped_acquire gil;
    py::object f = Callback(factorise_, "factorise");
    py::object r = f(Array(x));
    py::tuple ab = py::reinterpret_borrow<py::tuple>(r);
    if (!py::isinstance<py::tuple>(r) || ab.size() != 2)
      ThrowInput("factorise", "must return a tuple (A, B)");
    CopyMatrix(ab[0], "factorise: A", A);
    CopyMatrix(ab[1], "factorise: B", B);
  }
  void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const override {
    py::gil_scoped_acquire gil;
    py::object f = Callback(dynamics_, "dynamics");
    CopyVector(f(Array(x), Array(u)), "dynamics: xdot", xdot);
  }

 private:
  Eigen::Index n_, m_;
  py::object factorise_, dynamics_;

  // The constructor's callable, else the Python subclass's method.
  py::object Callback(const py::object& given, const char* name) const {
    if (given) return given;
    py::function override = py::get_override(static_cast<const SdcPlant*>(this), name);
    if (!override)
      throw py::type_error(
          fmt::format("SdcPlant.{}: neither overridden by the subclass nor "
                      "given to the constructor",
                      name));
    return override;
  }
  static py::array_t<double> Array(const ConstVecRef& v) {
    py::array_t<double> a(v.size());
    std::copy(v.data(), v.data() + v.size(), a.mutable_data());
    return a;
  }
};

Integrator ParseIntegrator(const std::string& name) {
  if (name == "rk4") return Integrator::kRk4;
  if (name == "adaptive") return Integrator::kAdaptive;
  ThrowInput("integrator", fmt::format("'{}' is not one of 'rk4', 'adaptive'", name));
}

}  // namespace

py::dict SummaryDict(const CareSummary& s) {
  py::dict d;
  d["status"] = ToString(s.status);
  d["method"] = ToString(s.origin);
  d["message"] = s.message;
  d["residual"] = s.relative_residual >= 0.0 ? py::object(py::float_(s.relative_residual))
                                             : py::object(py::none());
  d["closed_loop_eigenvalues"] = py::cast(s.closed_loop_eigenvalues);
  d["precision_bits"] = s.precision_bits;
  return d;
}

namespace {

void CheckSquare(const Eigen::MatrixXd& M, Eigen::Index n, const char* field) {
  if (M.rows() != n || M.cols() != n)
    ThrowInput(field, fmt::format("must be {}, got {}", Shape(n, n), Shape(M.rows(), M.cols())));
}

}  // namespace

void BindSimulation(py::module_& m) {
  py::class_<SdcPlant, PyPlant>(m, "SdcPlant", R"doc(A plant x' = A(x) x + B(x) u in SDC form.

Subclass it (call super().__init__(n, m), define factorise(x) -> (A, B) and
dynamics(x, u) -> xdot) or pass the two callables: SdcPlant(n, m, factorise=f, dynamics=g).
x and u arrive as 1-D float64 arrays; A must be n x n, B n x m, xdot of length n.)doc")
      .def(py::init([](Eigen::Index n, Eigen::Index m, py::object factorise, py::object dynamics) {
             if (n < 1) ThrowInput("n", fmt::format("must be >= 1, got {}", n));
             if (m < 1) ThrowInput("m", fmt::format("must be >= 1, got {}", m));
             return new PyPlant(n, m, factorise.is_none() ? py::object() : factorise,
                                dynamics.is_none() ? py::object() : dynamics);
           }),
           py::arg("n"), py::arg("m"), py::arg("factorise") = py::none(),
           py::arg("dynamics") = py::none())
      .def_property_readonly("n", &SdcPlant::state_dim, "number of states")
      .def_property_readonly("m", &SdcPlant::input_dim, "number of inputs")
      .def(
          "factorise",
          [](const SdcPlant& p, py::handle x_in) {
            Eigen::VectorXd x(p.state_dim());
            CopyVector(x_in, "x", x);
            Eigen::MatrixXd A(p.state_dim(), p.state_dim()), B(p.state_dim(), p.input_dim());
            p.Factorise(x, A, B);
            return py::make_tuple(py::cast(std::move(A)), py::cast(std::move(B)));
          },
          py::arg("x"), "(A, B) = A(x), B(x)")
      .def(
          "dynamics",
          [](const SdcPlant& p, py::handle x_in, py::handle u_in) {
            Eigen::VectorXd x(p.state_dim()), u(p.input_dim()), xdot(p.state_dim());
            CopyVector(x_in, "x", x);
            CopyVector(u_in, "u", u);
            p.Dynamics(x, u, xdot);
            return xdot;
          },
          py::arg("x"), py::arg("u"), "x' = f(x, u)")
      .def("state_name", &SdcPlant::StateName, py::arg("i"));

  py::class_<Controller>(m, "Controller", "A state-feedback law u = -K(x) x.")
      .def_property_readonly("n", &Controller::state_dim)
      .def_property_readonly("m", &Controller::input_dim)
      .def_property_readonly("name", &Controller::name)
      .def(
          "compute",
          [](Controller& c, py::handle x_in) {
            Eigen::VectorXd x(c.state_dim()), u(c.input_dim());
            CopyVector(x_in, "x", x);
            if (!c.Compute(x, u)) ThrowRiccati(c.last_summary());
            return u;
          },
          py::arg("x"), "u for state x; nfoc.RiccatiError when no control can be formed")
      .def("reset", &Controller::Reset, "forget the warm start (simulate() does it first)")
      .def_property_readonly(
          "gain", [](const Controller& c) { return Eigen::MatrixXd(c.gain()); },
          "the gain of the last compute()")
      .def_property_readonly(
          "last_summary", [](const Controller& c) { return SummaryDict(c.last_summary()); },
          "the Riccati summary behind gain (a dict: status, method, message, residual, ...)");

  py::class_<WeightSchedule>(m, "WeightSchedule",
                             "State-dependent weights Q(x), R(x) for NfocController (made by "
                             "nfoc.twr.saturation_schedule)");

  py::class_<NfocController, Controller>(m, "NfocController", R"doc(NFOC (SDRE) on any plant.

NfocController(plant, Q, R, *, method='schur', warm_start=True, precision='auto', schedule=None):
at each update A(x), B(x) are frozen and the CARE solved; u = -R^-1 B' P x. The plant is kept
alive by the controller.)doc")
      .def(py::init([](const SdcPlant& plant, py::handle Q_in, py::handle R_in,
                       const std::string& method, bool warm_start, const std::string& precision,
                       std::optional<WeightSchedule> schedule) {
             const Eigen::MatrixXd Q = ToMatrix(Q_in, "Q"), R = ToMatrix(R_in, "R");
             CheckSquare(Q, plant.state_dim(), "Q");
             CheckSquare(R, plant.input_dim(), "R");
             CareOptions options;
             if (method == "slicot")
               options.method = CareMethod::kSlicotSb02od;
             else if (method != "schur")
               ThrowInput("method", fmt::format("'{}' is not one of 'schur', 'slicot'", method));
             auto c = std::make_unique<NfocController>(plant, Q, R, options,
                                                       schedule ? *schedule : WeightSchedule{});
             WarmStartOptions warm;
             warm.enabled = warm_start;
             c->set_warm_start(warm);
             c->set_precision(ParsePrecision(precision));
             return c;
           }),
           py::arg("plant"), py::arg("Q"), py::arg("R"), py::kw_only(), py::arg("method") = "schur",
           py::arg("warm_start") = true, py::arg("precision") = "auto",
           py::arg("schedule") = py::none(), py::keep_alive<1, 2>())
      .def_property_readonly("warm_solves",
                             [](const NfocController& c) { return c.stats().warm_solves; })
      .def_property_readonly("warm_fallbacks",
                             [](const NfocController& c) { return c.stats().warm_fallbacks; })
      .def_property_readonly(
          "P", [](const NfocController& c) { return c.riccati_solution(); },
          "the Riccati solution of the last update");
  py::class_<LinearController, Controller>(m, "LinearController",
                                           "LinearController(K, name='linear'): u = -K x.")
      .def(py::init([](py::handle K_in, std::string name) {
             Eigen::MatrixXd K = ToMatrix(K_in, "K");
             CareSummary design;
             design.status = CareStatus::kSuccess;
             design.message.clear();
             return std::make_unique<LinearController>(std::move(K), design, std::move(name));
           }),
           py::arg("K"), py::arg("name") = "linear");

  py::class_<PySimulation>(m, "SimulationResult", R"doc(One closed-loop run.

t (N,), x (n, N), u (m, N), v (physical inputs) as numpy arrays (views on the result);
status ('completed', 'diverged', 'non_finite', 'control_failed'), reason, stop_time,
control_updates; stable: completed and max |x(T)| <= stable_tolerance (nfoc.simulate), or
the stability criterion of the robot (nfoc.twr.run, which also fills verdict and metrics).)doc")
      .def_property_readonly(
          "t",
          [](const PySimulation& s) -> const Eigen::VectorXd& { return s.result.trajectory.t; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "x",
          [](const PySimulation& s) -> const Eigen::MatrixXd& { return s.result.trajectory.x; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "u",
          [](const PySimulation& s) -> const Eigen::MatrixXd& { return s.result.trajectory.u; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "v",
          [](const PySimulation& s) -> const Eigen::MatrixXd& { return s.result.trajectory.v; },
          py::return_value_policy::reference_internal)
      .def_property_readonly("status",
                             [](const PySimulation& s) { return ToString(s.result.status); })
      .def_property_readonly("reason", [](const PySimulation& s) { return s.result.reason; })
      .def_property_readonly("stop_time", [](const PySimulation& s) { return s.result.stop_time; })
      .def_property_readonly("control_updates",
                             [](const PySimulation& s) { return s.result.control_updates; })
      .def_readonly("stable", &PySimulation::stable)
      .def_readonly("stable_tolerance", &PySimulation::stable_tolerance)
      .def_readonly("verdict", &PySimulation::verdict)
      .def_readonly("metrics", &PySimulation::metrics)
      .def("__repr__", [](const PySimulation& s) {
        return fmt::format("<nfoc.SimulationResult {} at t = {:g} s, {} samples, stable={}>",
                           ToString(s.result.status), s.result.stop_time,
                           s.result.trajectory.size(), s.stable ? "True" : "False");
      });

  m.def(
      "simulate",
      [](const SdcPlant& plant, Controller& controller, py::handle x0_in, double dt,
         double duration, const std::string& integrator, double control_period, bool compute_delay,
         double state_limit, std::vector<std::tuple<Eigen::Index, double, std::string>> divergence,
         double stable_tolerance) {
        if (controller.state_dim() != plant.state_dim() ||
            controller.input_dim() != plant.input_dim())
          ThrowInput("controller",
                     fmt::format("is for {} states and {} inputs, the plant has {} and {}",
                                 controller.state_dim(), controller.input_dim(), plant.state_dim(),
                                 plant.input_dim()));
        Eigen::VectorXd x0(plant.state_dim());
        CopyVector(x0_in, "x0", x0);
        SimulationOptions o;
        o.dt = dt;
        o.duration = duration;
        o.integrator = ParseIntegrator(integrator);
        o.control_period = control_period;
        o.compute_delay = compute_delay;
        o.state_limit = state_limit;
        for (auto& [i, limit, label] : divergence) o.divergence_bounds.push_back({i, limit, label});
        if (!(stable_tolerance > 0.0))
          ThrowInput("stable_tolerance", fmt::format("must be > 0, got {}", stable_tolerance));
        PySimulation s;
        s.stable_tolerance = stable_tolerance;
        {
          // C++ plants and controllers run without the GIL; a Python plant takes it per call.
          py::gil_scoped_release release;
          s.result = Simulate(plant, controller, x0, o);
        }
        const auto& x = s.result.trajectory.x;
        s.stable = s.result.status == RunStatus::kCompleted && x.cols() > 0 &&
                   x.rightCols(1).cwiseAbs().maxCoeff() <= stable_tolerance;
        return s;
      },
      py::arg("plant"), py::arg("controller"), py::arg("x0"), py::kw_only(), py::arg("dt") = 1e-3,
      py::arg("duration") = 10.0, py::arg("integrator") = "rk4", py::arg("control_period") = 0.0,
      py::arg("compute_delay") = false, py::arg("state_limit") = 1e12,
      py::arg("divergence") = std::vector<std::tuple<Eigen::Index, double, std::string>>{},
      py::arg("stable_tolerance") = 1e-2, R"doc(Closed-loop run of controller on plant from x0.

integrator 'rk4' (the paper's: the control computed at the start of each step and held) or
'adaptive' (Dormand-Prince, the control law evaluated continuously). divergence: a list of
(state index, limit, label) that stop the run when |x_i| > limit. Returns SimulationResult.)doc");

  py::module_ testing =
      m.def_submodule("_testing", "C++ twins of plants the tests define in Python");
  py::class_<CartPendulum, SdcPlant>(testing, "CartPendulum",
                                     "examples/cart_pendulum.hpp: the pendulum on a cart")
      .def(py::init<>())
      .def_readwrite("M", &CartPendulum::M)
      .def_readwrite("m_pole", &CartPendulum::m)
      .def_readwrite("l", &CartPendulum::l)
      .def_readwrite("g", &CartPendulum::g);
}

}  // namespace nfoc::python
