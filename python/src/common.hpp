#pragma once
// Shared by the binding files: numpy arrays in, checked, with errors that name the argument.
#include <string>
#include <string_view>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <Eigen/Core>

#include "nfoc/riccati/care.hpp"
#include "nfoc/sim/simulate.hpp"

namespace nfoc::python {

namespace py = pybind11;

/// Throws nfoc::InputError, which the module translates to nfoc.InputError (a ValueError) with
/// `field` set: one channel for the bindings' checks and the library's.
[[noreturn]] void ThrowInput(std::string_view field, std::string_view what);

/// A float64 matrix from any array-like (C or Fortran order, any strides; a scalar is 1 x 1).
/// Checks: 2-D, every entry finite. @p field names the argument in the error.
Eigen::MatrixXd ToMatrix(py::handle obj, std::string_view field);
/// A vector: 1-D (or a scalar), every entry finite.
Eigen::VectorXd ToVector(py::handle obj, std::string_view field);
/// Into a preallocated matrix of the given size (a callback's result, say).
void CopyMatrix(py::handle obj, std::string_view field, Eigen::Ref<Eigen::MatrixXd> out);
void CopyVector(py::handle obj, std::string_view field, Eigen::Ref<Eigen::VectorXd> out);

/// "(3, 4)": a shape as numpy prints it.
std::string Shape(Eigen::Index rows, Eigen::Index cols);

/// Raised in C++ (no GIL needed), translated to nfoc.RiccatiError carrying the summary's
/// status, message and residual.
struct RiccatiFailure {
  CareSummary summary;
};
[[noreturn]] void ThrowRiccati(const CareSummary& summary);

/// A run as nfoc.SimulationResult: the arrays as numpy views on it, plus what Python adds.
struct PySimulation {
  SimulationResult result;
  bool stable = false;
  double stable_tolerance = 0.0;    ///< nfoc.simulate's criterion; NaN for the robot's runs
  std::string verdict;              ///< the robot's runs: why stable or not
  py::object metrics = py::none();  ///< the robot's runs: TwrMetrics as a dict
};

/// A CareSummary as a dict: status, method, message, residual, closed_loop_eigenvalues.
py::dict SummaryDict(const CareSummary& summary);

void BindCare(py::module_& m);
void BindSimulation(py::module_& m);
void BindTwr(py::module_& m);

}  // namespace nfoc::python
