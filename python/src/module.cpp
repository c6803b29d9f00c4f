// The libblend Python module: numpy arrays in, numpy arrays out, over the
// library's API (docs/python.md). It only translates: every behaviour,
// default and check is the library's.
#include <cstdlib>

#include "examples/counting_solver.h"
#include "examples/laplacian_coords_method.h"
#include "libblend/pipeline/reconstruct.h"
#include "python/src/bindings.h"
#include "solvers/linear/linear_solver.h"

// OpenBLAS (CHOLMOD's BLAS) starts one thread per core; the blend program
// uses one unless OPENBLAS_NUM_THREADS says otherwise, and so does the
// module, so that both give the same bits. Weak: absent with another BLAS.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace blend::python {

namespace {

PyObject* new_exception(py::module_& m, const char* name, const char* doc, py::tuple bases) {
  const std::string qualified = std::string("libblend.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases.ptr(), nullptr);
  if (type == nullptr) throw py::error_already_set();
  m.add_object(name, py::handle(type));
  return type;
}

struct Exceptions {
  PyObject *error, *invalid_input, *invalid_option, *topology, *cannot_fit, *file, *solver;
};
Exceptions exc;

void raise(PyObject* type, const std::exception& e,
           const std::vector<std::pair<const char*, py::object>>& attrs = {}) {
  py::object instance = py::reinterpret_borrow<py::object>(type)(py::str(e.what()));
  for (const auto& [k, v] : attrs) instance.attr(k) = v;
  PyErr_SetObject(type, instance.ptr());
}

}  // namespace

void bind_core(py::module_& m) {
  const py::handle builtins = py::module_::import("builtins");
  exc.error = new_exception(m, "Error", "Any libblend failure.",
                            py::make_tuple(builtins.attr("RuntimeError")));
  const py::handle error(exc.error);
  exc.invalid_input = new_exception(
      m, "InvalidInput",
      "Bad arguments or options: wrong array shape or dtype, NaN, out-of-range indices, an "
      "unknown option, degenerate faces, ...",
      py::make_tuple(error, builtins.attr("ValueError")));
  exc.invalid_option = new_exception(
      m, "InvalidOption",
      "A bad option value; .option is its path in the options' JSON form "
      "(e.g. 'reconstruct.arap.tolerance'), .reason what is wrong.",
      py::make_tuple(py::handle(exc.invalid_input)));
  exc.topology = new_exception(m, "TopologyError",
                               "Non-manifold input, a patch that is no disk, handles, ...",
                               py::make_tuple(error));
  exc.cannot_fit = new_exception(
      m, "CannotFit",
      "The patch is larger than the disk the base offers where it is placed; .largest_size "
      "estimates the largest patch (bounding-box diagonal) that would fit there.",
      py::make_tuple(py::handle(exc.topology)));
  exc.file = new_exception(m, "FileError", "A file could not be read or written.",
                           py::make_tuple(error, builtins.attr("OSError")));
  exc.solver = new_exception(m, "SolverError", "A factorization or a linear solve failed.",
                             py::make_tuple(error));

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidOption& e) {
      raise(exc.invalid_option, e,
            {{"option", py::str(e.option())}, {"reason", py::str(e.reason())}});
    } catch (const CannotFit& e) {
      raise(exc.cannot_fit, e, {{"largest_size", py::float_(e.largest_size())}});
    } catch (const InvalidInput& e) {
      raise(exc.invalid_input, e);
    } catch (const TopologyError& e) {
      raise(exc.topology, e);
    } catch (const IoError& e) {
      raise(exc.file, e);
    } catch (const SolverError& e) {
      raise(exc.solver, e);
    } catch (const Error& e) {
      raise(exc.error, e);
    }
  });

  m.attr("__version__") = BLEND_VERSION;
  m.def("list_solvers", &solvers::linear_solver_names,
        "Names of the registered linear solver backends (built-ins first): what every "
        "'solver' option accepts.");
  m.def("list_methods", &reconstruction_method_names,
        "Names of the registered reconstruction methods (built-ins first): what "
        "ReconstructOptions.method and reconstruct(prepared, method) accept.");
  m.def("method_description", &reconstruction_method_description, py::arg("name"),
        "One-line description of a registered reconstruction method.");
  m.def(
      "solver_description",
      [](const std::string& name) { return solvers::linear_solver_info(name).description; },
      py::arg("name"), "One-line description of a registered linear solver backend.");
}

}  // namespace blend::python

PYBIND11_MODULE(libblend, m) {
  using namespace blend::python;
  m.doc() =
      "libblend: transfer localized surface detail from a triangle-mesh patch onto a base "
      "body.\n\nMeshes are libblend.Mesh objects or (V, F) pairs: V float64 (n, 3), F int32 or "
      "int64 (m, 3). Options are keyword arguments named as the C++ fields; results are objects "
      "whose arrays are numpy and whose diagnostics are dicts. See docs/python.md.";
  // Fail at import, not at the first array, on an interpreter without numpy.
  try {
    py::module_::import("numpy");
  } catch (py::error_already_set&) {
    throw py::import_error(
        "libblend needs numpy for this interpreter (" +
        py::module_::import("sys").attr("executable").cast<std::string>() +
        "); the module is built for Debian's /usr/bin/python3 with python3-numpy "
        "(docs/python.md)");
  }
  if (openblas_set_num_threads != nullptr && std::getenv("OPENBLAS_NUM_THREADS") == nullptr)
    openblas_set_num_threads(1);
  // The example plug-ins, registered as the blend program registers them.
  blend::examples::register_laplacian_coords_method();
  blend::examples::register_counting_solver("counting-cholmod", "cholmod");
  bind_core(m);
  bind_mesh(m);
  bind_pipeline(m);
  bind_analysis(m);
  bind_maps_render(m);
  bind_solvers(m);
}
