#pragma once
// The parts of the Python module, one per room of the library; module.cpp
// calls them in this order.
#include "python/src/convert.h"

namespace blend::python {

/// Exceptions, registries, __version__.
void bind_core(py::module_& m);
/// Mesh, read/write, info/validate, generate.
void bind_mesh(py::module_& m);
/// Options classes, segment, thin_plate, auto_references, fit, transfer,
/// prepare_transfer, reconstruct.
void bind_pipeline(py::module_& m);
/// merge, quality, distortion metrics, surface distances.
void bind_analysis(py::module_& m);
/// Displacement maps (EXR) and the renderer.
void bind_maps_render(py::module_& m);
/// Linear solvers on scipy sparse matrices.
void bind_solvers(py::module_& m);

/// Binds an options struct T as a Python class `name`: keyword
/// construction, attribute access by field name, to_json / from_json /
/// to_dict through the library's serializers, and a docstring that lists
/// every field with its default.
template <typename T>
py::class_<T> bind_options(py::module_& m, const char* name, const std::string& what) {
  const json defaults = T{};
  const std::string doc = what +
                          "\n\nConstruct with keyword arguments named as the C++ fields "
                          "(nested structs as dicts), e.g. " +
                          std::string(name) +
                          "(**{...}); read and set fields as attributes; to_json() / "
                          "from_json() use the library's JSON form.\n\nFields and defaults:\n" +
                          defaults.dump(2);
  py::class_<T> c(m, name, doc.c_str());
  c.def(py::init([](py::kwargs kw) { return options_from<T>(py::none(), kw); }));
  c.def_static(
      "from_json", [](py::object src) { return options_from<T>(src, py::kwargs()); },
      py::arg("source"), "From a JSON string or a dict (strict: unknown keys are errors).");
  c.def(
      "to_json",
      [](const T& t, py::object indent) {
        const json j = t;
        return j.dump(indent.is_none() ? -1 : indent.cast<int>());
      },
      py::arg("indent") = py::none(), "The options as JSON text (NaN as null).");
  c.def(
      "to_dict", [](const T& t) { return to_python(json(t)); }, "The options as a dict.");
  c.def("__getattr__", [name](const T& t, const std::string& key) -> py::object {
    const json j = t;
    const auto it = j.find(key);
    if (it == j.end())
      throw py::attribute_error(std::string(name) + " has no option '" + key + "'");
    return to_python(*it);
  });
  c.def("__setattr__", [](T& t, const std::string& key, py::object value) {
    json j = json::object();
    j[key] = to_json_value(value, key);
    from_json(j, t);
  });
  c.def("__dir__", [](const T& t) {
    py::list l;
    const json j = t;
    for (auto it = j.begin(); it != j.end(); ++it) l.append(py::str(it.key()));
    for (const char* f : {"from_json", "to_json", "to_dict", "copy"}) l.append(py::str(f));
    return l;
  });
  c.def("__eq__", [](const T& a, py::object b) {
    if (!py::isinstance<T>(b)) return false;
    return json(a).dump() == json(b.cast<const T&>()).dump();
  });
  c.def("copy", [](const T& t) { return T(t); });
  c.def("__repr__", [name](const T& t) { return std::string(name) + "(" + json(t).dump() + ")"; });
  return c;
}

}  // namespace blend::python
