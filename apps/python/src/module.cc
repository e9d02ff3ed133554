// The Python module bumpless (issue 13): pybind11 bindings of the library. The library's
// conventions hold in Python: invalid input raises bumpless.FieldError, a ValueError whose text is
// the library's (and so the CLI's) message, naming the field; every outcome of a valid input is a
// status in the result; long calls release the GIL and check for Ctrl-C between chunks of work.
#include <pybind11/pybind11.h>

#include <string>

#include "bindings.h"
#include "bumpless/core/validation.h"
#include "bumpless/version.h"

namespace bumpless::python {

void SetKeywords(py::handle self, const py::kwargs& kwargs, const char* type_name) {
  for (const auto& [key, value] : kwargs) {
    const std::string name = py::str(key);
    if (name.starts_with("_") || !py::hasattr(py::type::handle_of(self), name.c_str())) {
      throw py::type_error(std::string(type_name) + "() got an unexpected keyword argument '" +
                           name + "'");
    }
    py::setattr(self, name.c_str(), value);
  }
}

}  // namespace bumpless::python

PYBIND11_MODULE(bumpless, m) {
  namespace py = pybind11;
  m.doc() =
      "bumpless: hybrid position/force control of electrohydraulic servo-actuators with bumpless "
      "switching.\n\n"
      "SI units everywhere (m, s, kg, N, Pa, V); every field's docstring gives its unit. Invalid "
      "input raises bumpless.FieldError (a ValueError naming the field, with the CLI's text); "
      "every outcome of a valid input is a status in the result.";
  m.attr("__version__") = BUMPLESS_VERSION_STRING;

  // FieldError: a ValueError that carries the field's path, what was expected, the value got and,
  // for a value read from a file, the file and line.
  static py::exception<bumpless::FieldError> field_error(m, "FieldError", PyExc_ValueError);
  field_error.doc() =
      "Invalid input naming the field (a ValueError). str(e) is the library's message, the text "
      "the CLI prints: '<path>: <expected> (got <got>)', or '<file>:<line>: <key>: ...' for a "
      "value read from a file. Attributes: field (the path, e.g. 'plant.M'), expected, got, file, "
      "line (0: none).";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const bumpless::FieldError& e) {
      py::object error = py::reinterpret_borrow<py::object>(field_error.ptr())(e.what());
      error.attr("field") = e.path();
      error.attr("expected") = e.expected();
      error.attr("got") = e.got();
      error.attr("file") = e.where().file;
      error.attr("line") = e.where().line;
      PyErr_SetObject(field_error.ptr(), error.ptr());
    }
  });

  bumpless::python::BindScenario(m);
  bumpless::python::BindSimulate(m);
  bumpless::python::BindAnalysis(m);
  bumpless::python::BindIdentify(m);
  bumpless::python::BindTune(m);
  bumpless::python::BindCommission(m);
}
