#pragma once
// The translation layer of the Python module: numpy arrays and meshes in and
// out, JSON values to and from Python objects, options from keyword
// arguments, the GIL and the progress callback. Every argument is checked
// here, with the GIL held, before the library runs.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "libblend/core/errors.h"
#include "libblend/core/mesh.h"

namespace blend::python {

namespace py = pybind11;
using json = nlohmann::json;

// ---- JSON ---------------------------------------------------------------------

/// JSON value → Python (None, bool, int, float, str, list, dict).
py::object to_python(const json& j);
/// Python value → JSON: None, bool, int, float, str, lists and tuples,
/// dicts with str keys, numpy scalars and arrays (as nested lists), and
/// option objects (their to_dict()). InvalidInput naming `path` otherwise.
json to_json_value(py::handle obj, const std::string& path = "");

// ---- arrays -------------------------------------------------------------------

/// Read-only n×3 array over `m`'s memory, alive as long as `owner` is.
py::array view(const MatX3& m, py::handle owner);
/// Read-only n×3 array over a mesh's points (points(mesh)).
py::array view(const ConstPointsMap& m, py::handle owner);
/// Read-only n×2 array over `m`'s memory.
py::array view(const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>& m,
               py::handle owner);
/// Read-only 1-D array over a vector's memory.
template <typename T>
py::array view(const std::vector<T>& v, py::handle owner) {
  py::array a(py::dtype::of<T>(), {py::ssize_t(v.size())}, {py::ssize_t(sizeof(T))}, v.data(),
              owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}
/// Array owning a moved matrix or vector (no copy).
py::array take(MatX3&& m);
template <typename T>
py::array take(std::vector<T>&& v) {
  auto* heap = new std::vector<T>(std::move(v));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array(py::dtype::of<T>(), {py::ssize_t(heap->size())}, {py::ssize_t(sizeof(T))},
                   heap->data(), owner);
}
/// A property getter: a read-only view of the array member `member` of the
/// bound object (no copy; the view keeps the object alive).
template <typename T, typename M>
auto member_view(M T::*member) {
  return [member](py::object self) { return view(self.cast<const T&>().*member, self); };
}
/// The mesh's triangles as a new m×3 int32 array.
py::array faces_array(const Mesh& mesh);

/// Checked n×3 float64 positions: `what` names the argument in messages.
MatX3 read_points(py::handle obj, const std::string& what);
/// Checked m×3 int32/int64 triangles with indices in [0, n).
MatX3i read_faces(py::handle obj, Eigen::Index n, const std::string& what);
/// Checked 1-D array of n numbers (`dtype` float64 or a 0/1 mask).
std::vector<double> read_vector(py::handle obj, Eigen::Index n, const std::string& what);
std::vector<std::uint8_t> read_mask(py::handle obj, Eigen::Index n, const std::string& what);
std::vector<int> read_indices(py::handle obj, Eigen::Index n, const std::string& what);

// ---- meshes -------------------------------------------------------------------

/// A mesh argument: a libblend.Mesh (used in place), a result object whose
/// .mesh is one (ThinPlateResult, Patch, MergeResult, ...), or a (V, F)
/// pair (built once, checked first).
class MeshArg {
 public:
  MeshArg(py::handle obj, const std::string& what);
  const Mesh& get() const { return *mesh_; }
  operator const Mesh&() const { return *mesh_; }

 private:
  const Mesh* mesh_ = nullptr;
  std::unique_ptr<Mesh> owned_;
  py::object keep_;  ///< the result that owns mesh_, when it came from one
};

/// A mesh argument that may be None.
std::optional<MeshArg> optional_mesh(py::handle obj, const std::string& what);

// ---- options ------------------------------------------------------------------

/// An options struct: `base` (None, an options object of this type, a dict
/// or a JSON string) with `kwargs` applied over it through the library's
/// strict JSON reader (an unknown name or a bad value is InvalidOption
/// naming it).
template <typename T>
T options_from(py::handle base, const py::kwargs& kwargs) {
  T t{};
  if (base && !base.is_none()) {
    if (py::isinstance<T>(base)) {
      t = base.cast<T>();
    } else if (py::isinstance<py::str>(base)) {
      json j;
      try {
        j = json::parse(base.cast<std::string>());
      } catch (const json::parse_error& e) {
        throw InvalidInput(std::string("options: not JSON: ") + e.what());
      }
      from_json(j, t);
    } else {
      from_json(to_json_value(base), t);
    }
  }
  if (kwargs.size() > 0) from_json(to_json_value(kwargs), t);
  return t;
}

// ---- GIL and progress ---------------------------------------------------------

/// Runs f without the GIL.
template <typename F>
auto nogil(F&& f) {
  py::gil_scoped_release release;
  return f();
}

/// A Python progress callable as the library's std::function. An exception
/// raised by the callable stops the computation and is raised again by
/// rethrow() (called with the GIL held, after the library returned).
class Progress {
 public:
  explicit Progress(py::object fn);
  ~Progress();
  std::function<void(const std::string&)> function();
  /// Raises the callable's exception, if any.
  void rethrow();

 private:
  py::object fn_;
  std::unique_ptr<py::error_already_set> error_;
};

/// Runs f without the GIL, with a progress callable (None: none) given as
/// the std::function `set(progress)`; raises the callable's own exception
/// when it raised.
template <typename F>
auto with_progress(py::object fn, std::function<void(const std::string&)>& slot, F&& f) {
  Progress progress(std::move(fn));
  slot = progress.function();
  try {
    auto r = nogil(f);
    slot = nullptr;
    return r;
  } catch (...) {
    slot = nullptr;
    progress.rethrow();
    throw;
  }
}

}  // namespace blend::python
