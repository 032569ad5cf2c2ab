// nfoc._nfoc: the extension behind `import nfoc` (python/nfoc/__init__.py re-exports it).
#include <exception>

#include "common.hpp"
#include "nfoc/error.hpp"

namespace nfoc::python {
namespace {

// Created once in the module's init and never freed: exception classes live as long as the
// interpreter, and freeing them at exit would race its own teardown.
PyObject* g_input_error = nullptr;
PyObject* g_riccati_error = nullptr;

PyObject* NewException(py::module_& m, const char* name, PyObject* base, const char* doc) {
  const std::string qualified = std::string("nfoc.") + name;
  PyObject* cls = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, base, nullptr);
  if (cls == nullptr) throw py::error_already_set();
  m.add_object(name, py::handle(cls));
  return cls;
}

}  // namespace

void ThrowInput(std::string_view field, std::string_view what) {
  throw InputError(field, what);
}

void ThrowRiccati(const CareSummary& summary) {
  throw RiccatiFailure{summary};
}

}  // namespace nfoc::python

PYBIND11_MODULE(_nfoc, m) {
  namespace py = pybind11;
  using namespace nfoc::python;
  m.doc() = "nfoc: nonlinear freezing optimal control (SDRE) in C++, from Python";
  g_input_error = NewException(
      m, "InputError", PyExc_ValueError,
      "Bad input (a wrong shape, a non-finite entry, an unphysical parameter). `field` names "
      "the argument.");
  g_riccati_error = NewException(
      m, "RiccatiError", PyExc_ArithmeticError,
      "A Riccati solve failed. `status` is the CareStatus name ('not_stabilisable', ...), "
      "`message` the reason, `residual` the relative residual (None when not computed).");
  // C++ InputError (thrown by the library below the bindings) becomes nfoc.InputError.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const nfoc::InputError& e) {
      py::object inst = py::reinterpret_borrow<py::object>(g_input_error)(e.what());
      inst.attr("field") = e.field();
      PyErr_SetObject(g_input_error, inst.ptr());
    } catch (const RiccatiFailure& e) {
      const nfoc::CareSummary& s = e.summary;
      py::object inst = py::reinterpret_borrow<py::object>(g_riccati_error)(
          std::string(nfoc::ToString(s.status)) + ": " + s.message);
      inst.attr("status") = nfoc::ToString(s.status);
      inst.attr("message") = s.message;
      inst.attr("residual") = s.relative_residual >= 0.0
                                  ? py::object(py::float_(s.relative_residual))
                                  : py::object(py::none());
      PyErr_SetObject(g_riccati_error, inst.ptr());
    }
  });
  BindCare(m);
  BindSimulation(m);
  BindTwr(m);
}
