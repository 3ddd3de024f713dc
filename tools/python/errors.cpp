// pcso.Error and the translation of C++ failures into Python exceptions.
#include <stdexcept>

#include "bindings.h"
#include "exr_layers.h"
#include "mesh.h"

namespace pcso::python {

namespace {

// pcso.Error, created once by register_errors (a new reference kept for the process).
PyObject* error_type = nullptr;

void raise_module_error(const std::string& code, const char* message) {
  py::object error = py::reinterpret_borrow<py::object>(error_type)(message);
  error.attr("code") = code;
  PyErr_SetObject(error_type, error.ptr());
}

}  // namespace

std::string result_name(imp_result result) {
  const std::string s = imp_result_string(result);
  return s.substr(0, s.find(':'));
}

void register_errors(py::module_& m) {
  error_type = PyErr_NewExceptionWithDoc(
      "pcso.Error",
      "A failure of libimpostor, the baker or the EXR tools.\n\n"
      "str(e) is the library's message, naming the file and the offending values. e.code is "
      "the imp_result name for libimpostor's failures ('IMP_ERROR_TRUNCATED', "
      "'IMP_ERROR_CHECKSUM', ...), or 'INPUT_ERROR' (a mesh the baker refuses), 'EXR_ERROR' "
      "(an EXR that cannot be read back or written) and 'IO_ERROR' (a file that cannot be "
      "read or written).",
      PyExc_Exception, nullptr);
  if (error_type == nullptr) throw py::error_already_set();
  m.add_object("Error", py::reinterpret_borrow<py::object>(error_type));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ModuleError& e) {
      raise_module_error(e.code(), e.what());
    } catch (const impostor::Error& e) {
      raise_module_error(result_name(e.code()), e.what());
    }
  });
}

void rethrow_tool_error(std::exception_ptr error) {
  try {
    std::rethrow_exception(error);
  } catch (const InputError& e) {
    throw ModuleError("INPUT_ERROR", e.what());
  } catch (const ExrError& e) {
    throw ModuleError("EXR_ERROR", e.what());
  } catch (const impostor::Error&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  } catch (const py::builtin_exception&) {
    throw;
  } catch (const std::runtime_error& e) {  // write_file_atomic, read_file: I/O
    throw ModuleError("IO_ERROR", e.what());
  }
}

}  // namespace pcso::python
