// numpy arrays to Eigen, checked: the one place the bindings read arrays.
#include <cmath>

#include <fmt/format.h>

#include "common.hpp"

namespace nfoc::python {
namespace {

using Array = py::array_t<double, py::array::forcecast>;

Array AsArray(py::handle obj, std::string_view field) {
  if (obj.is_none()) ThrowInput(field, "is None");
  Array a = Array::ensure(obj);  // float64 (ints and bools cast), any memory order kept
  if (!a) {
    PyErr_Clear();
    ThrowInput(field, fmt::format("is not a real numeric array ({})",
                                  std::string(py::str(py::type::of(obj).attr("__name__")))));
  }
  return a;
}

// Strided copy: C order, Fortran order and views with any strides read alike.
void Fill(const Array& a, std::string_view field, Eigen::Ref<Eigen::MatrixXd> out) {
  const auto rows = out.rows(), cols = out.cols();
  const double* base = a.data();
  const py::ssize_t s0 = a.ndim() >= 1 ? a.strides(0) / py::ssize_t(sizeof(double)) : 0;
  const py::ssize_t s1 = a.ndim() == 2 ? a.strides(1) / py::ssize_t(sizeof(double)) : 0;
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) {
      const double v = a.ndim() == 2 ? base[i * s0 + j * s1] : base[(rows == 1 ? j : i) * s0];
      if (!std::isfinite(v))
        ThrowInput(field, a.ndim() == 2 ? fmt::format("entry ({}, {}) is {}", i, j, v)
                                        : fmt::format("entry {} is {}", rows == 1 ? j : i, v));
      out(i, j) = v;
    }
}

}  // namespace

std::string Shape(Eigen::Index rows, Eigen::Index cols) {
  return fmt::format("({}, {})", rows, cols);
}

Eigen::MatrixXd ToMatrix(py::handle obj, std::string_view field) {
  const Array a = AsArray(obj, field);
  if (a.ndim() > 2 || a.ndim() == 1)
    ThrowInput(field, fmt::format("must be a 2-D array, got {} dimension(s)", a.ndim()));
  Eigen::MatrixXd out(a.ndim() == 2 ? a.shape(0) : 1, a.ndim() == 2 ? a.shape(1) : 1);
  Fill(a, field, out);
  return out;
}

Eigen::VectorXd ToVector(py::handle obj, std::string_view field) {
  const Array a = AsArray(obj, field);
  if (a.ndim() > 1)
    ThrowInput(field, fmt::format("must be a 1-D array, got {} dimensions", a.ndim()));
  Eigen::VectorXd out(a.ndim() == 1 ? a.shape(0) : 1);
  Fill(a, field, out);
  return out;
}

void CopyMatrix(py::handle obj, std::string_view field, Eigen::Ref<Eigen::MatrixXd> out) {
  const Array a = AsArray(obj, field);
  const bool scalar_ok = a.ndim() == 0 && out.size() == 1;
  if (!scalar_ok && (a.ndim() != 2 || a.shape(0) != out.rows() || a.shape(1) != out.cols()))
    ThrowInput(field, fmt::format("has shape {}, expected {}",
                                  std::string(py::str(py::tuple(a.attr("shape")))),
                                  Shape(out.rows(), out.cols())));
  Fill(a, field, out);
}

void CopyVector(py::handle obj, std::string_view field, Eigen::Ref<Eigen::VectorXd> out) {
  const Array a = AsArray(obj, field);
  const bool scalar_ok = a.ndim() == 0 && out.size() == 1;
  if (!scalar_ok && (a.ndim() != 1 || a.shape(0) != out.size()))
    ThrowInput(field, fmt::format("has shape {}, expected ({},)",
                                  std::string(py::str(py::tuple(a.attr("shape")))), out.size()));
  Fill(a, field, out);
}

}  // namespace nfoc::python
