#include "python/src/convert.h"

#include <cmath>

#include "libblend/core/mesh.h"

namespace blend::python {

// ---- JSON -----------------------------------------------------------------------

py::object to_python(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return py::none();
    case json::value_t::boolean: return py::bool_(j.get<bool>());
    case json::value_t::number_integer: return py::int_(j.get<long long>());
    case json::value_t::number_unsigned: return py::int_(j.get<unsigned long long>());
    case json::value_t::number_float: return py::float_(j.get<double>());
    case json::value_t::string: return py::str(j.get_ref<const std::string&>());
    case json::value_t::array: {
      py::list l;
      for (const auto& x : j) l.append(to_python(x));
      return l;
    }
    case json::value_t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = to_python(it.value());
      return d;
    }
    default: return py::none();
  }
}

json to_json_value(py::handle obj, const std::string& path) {
  const auto where = [&] { return path.empty() ? std::string("value") : path; };
  if (obj.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(obj)) return obj.cast<bool>();
  if (py::isinstance<py::int_>(obj)) {
    try {
      return obj.cast<long long>();
    } catch (const py::cast_error&) {
      return obj.cast<unsigned long long>();
    }
  }
  if (py::isinstance<py::float_>(obj)) return obj.cast<double>();
  if (py::isinstance<py::str>(obj)) return obj.cast<std::string>();
  if (py::isinstance<py::dict>(obj)) {
    json j = json::object();
    for (auto [k, v] : obj.cast<py::dict>()) {
      if (!py::isinstance<py::str>(k))
        throw InvalidInput("option " + where() + ": keys must be strings, got " +
                           std::string(py::repr(k)));
      const std::string key = k.cast<std::string>();
      j[key] = to_json_value(v, path.empty() ? key : path + "." + key);
    }
    return j;
  }
  if (py::isinstance<py::list>(obj) || py::isinstance<py::tuple>(obj)) {
    json j = json::array();
    std::size_t i = 0;
    for (auto v : obj) j.push_back(to_json_value(v, where() + "[" + std::to_string(i++) + "]"));
    return j;
  }
  // numpy scalars and arrays, option objects.
  if (py::hasattr(obj, "to_dict")) return to_json_value(obj.attr("to_dict")(), path);
  if (py::isinstance<py::array>(obj)) return to_json_value(obj.attr("tolist")(), path);
  if (py::hasattr(obj, "item") && py::hasattr(obj, "dtype"))
    return to_json_value(obj.attr("item")(), path);
  throw InvalidInput("option " + where() + ": cannot be given as " +
                     std::string(py::str(py::type::of(obj).attr("__name__"))) +
                     " (expected a number, bool, str, list, dict or None)");
}

// ---- arrays ---------------------------------------------------------------------

namespace {

void read_only(py::array& a) {
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
}

std::string describe(py::handle obj) {
  if (py::isinstance<py::array>(obj)) {
    const auto a = py::reinterpret_borrow<py::array>(obj);
    std::string shape = "(";
    for (py::ssize_t d = 0; d < a.ndim(); ++d)
      shape += (d ? ", " : "") + std::to_string(a.shape(d));
    shape += a.ndim() == 1 ? ",)" : ")";
    return std::string(py::str(a.dtype())) + " array of shape " + shape;
  }
  return std::string(py::str(py::type::of(obj).attr("__name__")));
}

py::array as_array(py::handle obj, const std::string& what, const char* expected) {
  if (!py::isinstance<py::array>(obj))
    throw InvalidInput(what + ": expected " + std::string(expected) + " (a numpy array), got " +
                       describe(obj));
  return py::reinterpret_borrow<py::array>(obj);
}

}  // namespace

py::array view(const ConstPointsMap& m, py::handle owner) {
  py::array a(py::dtype::of<double>(), {py::ssize_t(m.rows()), py::ssize_t(3)},
              {py::ssize_t(3 * sizeof(double)), py::ssize_t(sizeof(double))}, m.data(), owner);
  read_only(a);
  return a;
}

py::array view(const MatX3& m, py::handle owner) {
  py::array a(py::dtype::of<double>(), {py::ssize_t(m.rows()), py::ssize_t(3)},
              {py::ssize_t(3 * sizeof(double)), py::ssize_t(sizeof(double))}, m.data(), owner);
  read_only(a);
  return a;
}

py::array view(const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>& m,
               py::handle owner) {
  py::array a(py::dtype::of<double>(), {py::ssize_t(m.rows()), py::ssize_t(2)},
              {py::ssize_t(2 * sizeof(double)), py::ssize_t(sizeof(double))}, m.data(), owner);
  read_only(a);
  return a;
}

py::array take(MatX3&& m) {
  auto* heap = new MatX3(std::move(m));
  py::capsule owner(heap, [](void* p) { delete static_cast<MatX3*>(p); });
  return py::array(py::dtype::of<double>(), {py::ssize_t(heap->rows()), py::ssize_t(3)},
                   {py::ssize_t(3 * sizeof(double)), py::ssize_t(sizeof(double))}, heap->data(),
                   owner);
}

py::array faces_array(const Mesh& mesh) {
  py::array_t<int> a({py::ssize_t(mesh.n_faces()), py::ssize_t(3)});
  auto r = a.mutable_unchecked<2>();
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      if (k < 3) r(f.idx(), k) = v.idx();
      ++k;
    }
    if (k != 3) throw InvalidInput("mesh: face " + std::to_string(f.idx()) + " is not a triangle");
  }
  return a;
}

MatX3 read_points(py::handle obj, const std::string& what) {
  const py::array a = as_array(obj, what, "float64 positions of shape (n, 3)");
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InvalidInput(what + ": expected float64 positions of shape (n, 3), got " + describe(a));
  if (!a.dtype().is(py::dtype::of<double>()))
    throw InvalidInput(what + ": expected float64 positions, got " + describe(a) +
                       " (convert with V.astype(numpy.float64))");
  const auto r = py::reinterpret_borrow<py::array_t<double>>(a).unchecked<2>();
  MatX3 V(a.shape(0), 3);
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (py::ssize_t k = 0; k < 3; ++k) {
      const double x = r(i, k);
      if (!std::isfinite(x))
        throw InvalidInput(what + ": vertex " + std::to_string(i) + " has a non-finite coordinate (" +
                           std::to_string(x) + ")");
      V(i, k) = x;
    }
  return V;
}

namespace {

template <typename I>
void copy_faces(const py::array& a, MatX3i& F, Eigen::Index n, const std::string& what) {
  const auto r = py::reinterpret_borrow<py::array_t<I, 0>>(a).template unchecked<2>();
  for (py::ssize_t f = 0; f < a.shape(0); ++f)
    for (py::ssize_t k = 0; k < 3; ++k) {
      const I v = r(f, k);
      if (v < 0 || static_cast<long long>(v) >= static_cast<long long>(n))
        throw InvalidInput(what + ": triangle " + std::to_string(f) + " has vertex index " +
                           std::to_string(static_cast<long long>(v)) + ", outside [0, " +
                           std::to_string(n) + ")");
      F(f, k) = static_cast<int>(v);
    }
}

}  // namespace

MatX3i read_faces(py::handle obj, Eigen::Index n, const std::string& what) {
  const py::array a = as_array(obj, what, "int32 or int64 triangles of shape (m, 3)");
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InvalidInput(what + ": expected int32 or int64 triangles of shape (m, 3), got " +
                       describe(a));
  MatX3i F(a.shape(0), 3);
  if (a.dtype().is(py::dtype::of<std::int32_t>()))
    copy_faces<std::int32_t>(a, F, n, what);
  else if (a.dtype().is(py::dtype::of<std::int64_t>()))
    copy_faces<std::int64_t>(a, F, n, what);
  else
    throw InvalidInput(what + ": expected int32 or int64 triangles, got " + describe(a));
  return F;
}

std::vector<double> read_vector(py::handle obj, Eigen::Index n, const std::string& what) {
  const py::array a = as_array(obj, what, "a 1-D float64 array");
  if (a.ndim() != 1 || (n >= 0 && a.shape(0) != n) || !a.dtype().is(py::dtype::of<double>()))
    throw InvalidInput(what + ": expected a float64 array of shape (" + std::to_string(n) +
                       ",), got " + describe(a));
  const auto r = py::reinterpret_borrow<py::array_t<double>>(a).unchecked<1>();
  std::vector<double> v(std::size_t(a.shape(0)));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    if (!std::isfinite(r(i)))
      throw InvalidInput(what + ": entry " + std::to_string(i) + " is not finite");
    v[std::size_t(i)] = r(i);
  }
  return v;
}

std::vector<std::uint8_t> read_mask(py::handle obj, Eigen::Index n, const std::string& what) {
  const py::array a = as_array(obj, what, "a 1-D boolean or 0/1 mask");
  if (a.ndim() != 1 || a.shape(0) != n)
    throw InvalidInput(what + ": expected a mask of shape (" + std::to_string(n) + ",), got " +
                       describe(a));
  const py::array_t<std::uint8_t, py::array::forcecast> b(
      py::module_::import("numpy").attr("asarray")(a).attr("astype")("uint8"));
  std::vector<std::uint8_t> v(b.data(), b.data() + b.size());
  for (auto& x : v) x = x != 0;
  return v;
}

std::vector<int> read_indices(py::handle obj, Eigen::Index n, const std::string& what) {
  const py::array a = as_array(obj, what, "a 1-D integer array of vertex indices");
  if (a.ndim() != 1 || a.dtype().kind() != 'i')
    throw InvalidInput(what + ": expected a 1-D integer array of vertex indices, got " +
                       describe(a));
  const py::array_t<long long, py::array::forcecast> b(a);
  std::vector<int> v;
  v.reserve(std::size_t(b.size()));
  for (py::ssize_t i = 0; i < b.size(); ++i) {
    const long long x = b.data()[i];
    if (x < 0 || x >= n)
      throw InvalidInput(what + ": index " + std::to_string(x) + " at " + std::to_string(i) +
                         " is outside [0, " + std::to_string(n) + ")");
    v.push_back(int(x));
  }
  return v;
}

// ---- meshes ---------------------------------------------------------------------

MeshArg::MeshArg(py::handle obj, const std::string& what) {
  if (py::isinstance<Mesh>(obj)) {
    mesh_ = &obj.cast<const Mesh&>();
    return;
  }
  // A result that holds one mesh (ThinPlateResult, Patch, MergeResult, ...).
  if (!py::isinstance<py::tuple>(obj) && !py::isinstance<py::list>(obj) && py::hasattr(obj, "mesh")) {
    const py::object inner = obj.attr("mesh");
    if (py::isinstance<Mesh>(inner)) {
      keep_ = inner;
      mesh_ = &inner.cast<const Mesh&>();
      return;
    }
  }
  if ((py::isinstance<py::tuple>(obj) || py::isinstance<py::list>(obj)) && py::len(obj) == 2) {
    const auto seq = py::reinterpret_borrow<py::sequence>(obj);
    const MatX3 V = read_points(seq[0], what + " V");
    const MatX3i F = read_faces(seq[1], V.rows(), what + " F");
    try {
      owned_ = std::make_unique<Mesh>(make_mesh(V, F));
    } catch (const InvalidInput& e) {
      throw InvalidInput(what + ": " + e.what());
    }
    mesh_ = owned_.get();
    return;
  }
  throw InvalidInput(what + ": expected a libblend.Mesh, a (V, F) pair of arrays or a result "
                     "with a .mesh, got " +
                     describe(obj));
}

std::optional<MeshArg> optional_mesh(py::handle obj, const std::string& what) {
  if (!obj || obj.is_none()) return std::nullopt;
  return std::optional<MeshArg>(std::in_place, obj, what);
}

// ---- progress -------------------------------------------------------------------

Progress::Progress(py::object fn) : fn_(std::move(fn)) {
  if (!fn_.is_none() && !PyCallable_Check(fn_.ptr()))
    throw InvalidInput("progress: expected a callable taking one str, got " + describe(fn_));
}

Progress::~Progress() {
  // Destroying a Python error needs the GIL, which the destructor has.
  error_.reset();
}

std::function<void(const std::string&)> Progress::function() {
  if (fn_.is_none()) return nullptr;
  return [this](const std::string& line) {
    py::gil_scoped_acquire gil;
    if (error_) throw Error("progress callback failed");
    try {
      fn_(line);
    } catch (py::error_already_set& e) {
      error_ = std::make_unique<py::error_already_set>(std::move(e));
      throw Error("progress callback raised");
    }
  };
}

void Progress::rethrow() {
  if (!error_) return;
  py::error_already_set e = std::move(*error_);
  error_.reset();
  throw e;
}

}  // namespace blend::python
