// Displacement maps (make, apply, OpenEXR) and the software renderer.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "io/exr.h"
#include "libblend/maps/displacement.h"
#include "libblend/maps/json.h"
#include "libblend/pipeline/json.h"
#include "python/src/bindings.h"
#include "render/json.h"
#include "render/render.h"

namespace blend::python {

namespace {

/// A channel of a map as a read-only (height, width) float32 view.
py::array channel(py::handle self, const std::vector<float>& c) {
  const auto& map = self.cast<const DisplacementMap&>();
  py::array a(py::dtype::of<float>(), {py::ssize_t(map.height), py::ssize_t(map.width)},
              {py::ssize_t(map.width * sizeof(float)), py::ssize_t(sizeof(float))}, c.data(),
              self);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::array image_array(io::Image&& image) {
  auto* heap = new io::Image(std::move(image));
  py::capsule owner(heap, [](void* p) { delete static_cast<io::Image*>(p); });
  return py::array(py::dtype::of<std::uint8_t>(),
                   {py::ssize_t(heap->height), py::ssize_t(heap->width), py::ssize_t(3)},
                   {py::ssize_t(heap->width * 3), py::ssize_t(3), py::ssize_t(1)},
                   heap->rgb.data(), owner);
}

io::Image read_image(py::handle obj) {
  if (!py::isinstance<py::array>(obj))
    throw InvalidInput("image: expected a uint8 array of shape (height, width, 3)");
  const auto a = py::reinterpret_borrow<py::array>(obj);
  if (a.ndim() != 3 || a.shape(2) != 3 || !a.dtype().is(py::dtype::of<std::uint8_t>()))
    throw InvalidInput("image: expected a uint8 array of shape (height, width, 3)");
  const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> c(a);
  io::Image im;
  im.height = int(a.shape(0));
  im.width = int(a.shape(1));
  im.rgb.assign(c.data(), c.data() + c.size());
  return im;
}

std::vector<io::Rgb> read_colors(py::handle obj, std::size_t n, const std::string& what) {
  const py::array_t<long long, py::array::c_style | py::array::forcecast> a(
      py::module_::import("numpy").attr("asarray")(obj));
  if (a.ndim() != 2 || a.shape(1) != 3 || std::size_t(a.shape(0)) != n)
    throw InvalidInput(what + ": expected colours of shape (" + std::to_string(n) + ", 3)");
  std::vector<io::Rgb> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const long long* p = a.data() + 3 * i;
    for (int k = 0; k < 3; ++k)
      if (p[k] < 0 || p[k] > 255)
        throw InvalidInput(what + ": colour " + std::to_string(i) + " is outside [0, 255]");
    out[i] = {std::uint8_t(p[0]), std::uint8_t(p[1]), std::uint8_t(p[2])};
  }
  return out;
}

/// One scene item: a mesh, or a dict {mesh, scalar, vertex_colors,
/// face_colors, color, wireframe}.
struct Item {
  std::unique_ptr<MeshArg> mesh;
  io::RenderItem item;
};

std::vector<Item> read_items(py::handle obj) {
  std::vector<Item> items;
  const auto add = [&](py::handle x, std::size_t i) {
    const std::string what = "items[" + std::to_string(i) + "]";
    Item it;
    py::handle mesh = x;
    py::dict d;
    if (py::isinstance<py::dict>(x)) {
      d = py::reinterpret_borrow<py::dict>(x);
      for (auto [k, v] : d) {
        const std::string key = py::str(k);
        if (key != "mesh" && key != "scalar" && key != "vertex_colors" && key != "face_colors" &&
            key != "color" && key != "wireframe")
          throw InvalidInput(what + ": unknown key '" + key +
                             "' (known: mesh, scalar, vertex_colors, face_colors, color, wireframe)");
      }
      if (!d.contains("mesh")) throw InvalidInput(what + ": a dict item needs 'mesh'");
      mesh = d["mesh"];
    }
    it.mesh = std::make_unique<MeshArg>(mesh, what);
    const Mesh& msh = it.mesh->get();
    it.item.mesh = &msh;
    if (d.contains("scalar"))
      it.item.scalar = read_vector(d["scalar"], Eigen::Index(msh.n_vertices()), what + " scalar");
    if (d.contains("vertex_colors"))
      it.item.vertex_colors = read_colors(d["vertex_colors"], msh.n_vertices(), what + " vertex_colors");
    if (d.contains("face_colors"))
      it.item.face_colors = read_colors(d["face_colors"], msh.n_faces(), what + " face_colors");
    if (d.contains("color")) {
      io::Rgb c;
      io::from_json(to_json_value(d["color"], "color"), c);
      it.item.color = c;
    }
    if (d.contains("wireframe")) it.item.wireframe = d["wireframe"].cast<bool>();
    // As `blend render` draws a scene: the second and later meshes in label
    // colours, and a mesh with vertex colours (read from its file) in them,
    // unless the item says otherwise.
    if (i > 0 && !d.contains("color")) it.item.color = io::label_colors({int(i) - 1})[0];
    if (msh.has_vertex_colors() && it.item.scalar.empty() && it.item.vertex_colors.empty() &&
        it.item.face_colors.empty()) {
      it.item.vertex_colors.reserve(msh.n_vertices());
      for (const auto& v : msh.vertices()) {
        const auto& c = msh.color(v);
        it.item.vertex_colors.push_back({c[0], c[1], c[2]});
      }
    }
    items.push_back(std::move(it));
  };
  const bool one_pair = py::isinstance<py::tuple>(obj) && py::len(obj) == 2 &&
                        py::isinstance<py::array>(py::reinterpret_borrow<py::tuple>(obj)[0]);
  if (py::isinstance<Mesh>(obj) || py::isinstance<py::dict>(obj) || one_pair) {
    add(obj, 0);
  } else {
    std::size_t i = 0;
    for (auto x : obj) add(x, i++);
  }
  if (items.empty()) throw InvalidInput("render: no mesh to draw");
  return items;
}

}  // namespace

void bind_maps_render(py::module_& m) {
  py::class_<DisplacementMap>(m, "DisplacementMap",
                              "A tangent-space displacement map (libblend/maps/displacement.h): "
                              "channels dx, dy, dz, height_channel, mask as (height, width) "
                              "float32 views; row 0 is v max.")
      .def_readonly("width", &DisplacementMap::width)
      .def_readonly("height", &DisplacementMap::height)
      .def_property_readonly("dx", [](py::object s) { return channel(s, s.cast<const DisplacementMap&>().dx); })
      .def_property_readonly("dy", [](py::object s) { return channel(s, s.cast<const DisplacementMap&>().dy); })
      .def_property_readonly("dz", [](py::object s) { return channel(s, s.cast<const DisplacementMap&>().dz); })
      .def_property_readonly("height_channel", [](py::object s) {
        return channel(s, s.cast<const DisplacementMap&>().height_channel);
      })
      .def_property_readonly("mask", [](py::object s) { return channel(s, s.cast<const DisplacementMap&>().mask); })
      .def_property_readonly("metadata", [](const DisplacementMap& map) { return to_python(json(map)); },
                             "size, UV box, origin, scale, frame convention, source, software");

  bind_options<MakeMapOptions>(m, "MakeMapOptions", "Options of make_displacement_map().");
  bind_options<ApplyMapOptions>(m, "ApplyMapOptions", "Options of apply_displacement_map().");

  py::class_<MakeMapResult>(m, "MakeMapResult", "A map made from a patch (make_displacement_map()).")
      .def_property_readonly(
          "map", [](const MakeMapResult& r) -> const DisplacementMap& { return r.map; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "frame_displacement",
          member_view(&MakeMapResult::frame_displacement),
          "d_i = F_i^T (P_i - thin-plate_i) per vertex (n, 3)")
      .def_readonly("anchor", &MakeMapResult::anchor)
      .def_readonly("resolution", &MakeMapResult::resolution)
      .def_property_readonly("diagnostics", [](const MakeMapResult& r) { return to_python(json(r)); });

  py::class_<ApplyMapResult>(m, "ApplyMapResult", "A base displaced by a map (apply_displacement_map()).")
      .def_property_readonly(
          "mesh", [](const ApplyMapResult& r) -> const Mesh& { return r.mesh; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "displaced", member_view(&ApplyMapResult::displaced),
          "vertices moved, ascending")
      .def_readonly("warnings", &ApplyMapResult::warnings)
      .def_property_readonly("diagnostics",
                             [](const ApplyMapResult& r) { return to_python(json(r.diagnostics)); });

  const auto make_map = [](py::object patch, py::object thin_plate, py::object mask, py::object uv,
                           py::object parameterization, py::object options, py::kwargs kw) {
    const auto o = options_from<MakeMapOptions>(options, kw);
    const auto po = options_from<ParameterizeOptions>(parameterization, py::kwargs());
    const MeshArg p(patch, "patch"), t(thin_plate, "thin_plate");
    const auto n = Eigen::Index(p.get().n_vertices());
    std::vector<std::uint8_t> msk;
    if (!mask.is_none()) msk = read_mask(mask, n, "mask");
    if (uv.is_none()) return nogil([&] { return make_displacement_map(p, t, msk, o, po); });
    const py::array_t<double, py::array::c_style | py::array::forcecast> a(uv);
    if (a.ndim() != 2 || a.shape(1) != 2 || a.shape(0) != n)
      throw InvalidInput("uv: expected float64 of shape (n, 2)");
    const solvers::MatX2 U = Eigen::Map<const solvers::MatX2>(a.data(), n, 2);
    return nogil([&] { return make_displacement_map(p, t, U, msk, o); });
  };
  const char* make_doc =
      "make_displacement_map(patch, thin_plate, mask=None, uv=None, parameterization=None, "
      "options=None, **MakeMapOptions) -> MakeMapResult\n\nSamples the detail P - thin-plate "
      "in the thin-plate's tangent frames over its UV map (uv, or its ARAP parameterization "
      "with the ParameterizeOptions dict parameterization) into a map; mask: 1 on the feature "
      "vertices (None: all).";
  m.def("make_displacement_map", make_map, py::arg("patch"), py::arg("thin_plate"),
        py::arg("mask") = py::none(), py::arg("uv") = py::none(),
        py::arg("parameterization") = py::none(), py::arg("options") = py::none(), make_doc);
  m.def("export_map", make_map, py::arg("patch"), py::arg("thin_plate"),
        py::arg("mask") = py::none(), py::arg("uv") = py::none(),
        py::arg("parameterization") = py::none(), py::arg("options") = py::none(), make_doc);

  const auto apply_map = [](py::object base, const DisplacementMap& map, bool refine,
                            py::object options, py::kwargs kw) {
    auto o = options_from<ApplyMapOptions>(options, kw);
    if (refine) {
      if (o.refine_edge > 0.0)
        throw InvalidInput("apply_displacement_map: give refine=True or refine_edge, not both");
      o.refine_edge = refine_edge_for(map, o.scale);
    }
    const MeshArg b(base, "base");
    return nogil([&] { return apply_displacement_map(b, map, o); });
  };
  const char* apply_doc =
      "apply_displacement_map(base, map, refine=False, options=None, **ApplyMapOptions) -> "
      "ApplyMapResult\n\nDisplaces a region of the base, centred on at_vertex, by the map "
      "along the base's tangent frame. refine=True first refines the base under the map to "
      "refine_edge_for(map, scale) (as `blend apply-map --refine`).";
  m.def("apply_displacement_map", apply_map, py::arg("base"), py::arg("map"),
        py::arg("refine") = false, py::arg("options") = py::none(), apply_doc);
  m.def("apply_map", apply_map, py::arg("base"), py::arg("map"), py::arg("refine") = false,
        py::arg("options") = py::none(), apply_doc);
  m.def("refine_edge_for", &refine_edge_for, py::arg("map"), py::arg("scale") = 1.0,
        py::arg("texels") = 2.0, "Edge length that resolves the map: texels texel sizes × scale.");
  m.def(
      "read_displacement_exr",
      [](const std::filesystem::path& path) {
        return nogil([&] { return io::read_displacement_exr(path); });
      },
      py::arg("path"), "Reads a displacement map written by write_displacement_exr (OpenEXR).");
  m.def(
      "write_displacement_exr",
      [](py::object map, py::object path) {
        // The C++ order (map, path); (path, map) as write() takes it works too.
        if (!py::isinstance<DisplacementMap>(map)) std::swap(map, path);
        if (!py::isinstance<DisplacementMap>(map))
          throw InvalidInput("write_displacement_exr: expected a DisplacementMap and a path");
        const auto& m = map.cast<const DisplacementMap&>();
        const auto p = path.cast<std::filesystem::path>();
        nogil([&] {
          io::write_displacement_exr(m, p);
          return 0;
        });
      },
      py::arg("map"), py::arg("path"),
      "Writes a displacement map as OpenEXR (X Y Z height mask); (path, map) works too.");

  bind_options<io::RenderOptions>(m, "RenderOptions", "Options of render() (render/render.h).");
  m.def(
      "render",
      [](py::object items, py::object path, py::object options, py::kwargs kw) {
        const auto o = options_from<io::RenderOptions>(options, kw);
        const std::vector<Item> scene = read_items(items);
        std::vector<io::RenderItem> ri;
        for (const auto& it : scene) ri.push_back(it.item);
        io::Image image = nogil([&] {
          io::Image im = io::render(ri, o);
          return im;
        });
        if (!path.is_none()) {
          const auto p = path.cast<std::filesystem::path>();
          nogil([&] {
            io::write_png(image, p);
            return 0;
          });
        }
        return image_array(std::move(image));
      },
      py::arg("items"), py::arg("path") = py::none(), py::arg("options") = py::none(),
      "render(items, path=None, options=None, **RenderOptions) -> uint8 array (height, width, 3)"
      "\n\nDraws meshes with the headless software rasterizer. items: a Mesh, a (V, F) pair, a "
      "dict {mesh, scalar, vertex_colors, face_colors, color, wireframe}, or a list of these "
      "(as `blend render`: later meshes in label colours, a mesh read with vertex colours in "
      "them, unless the item sets its own). "
      "path: also write the image as PNG.");
  m.def(
      "write_png",
      [](const std::filesystem::path& path, py::object image) {
        const io::Image im = read_image(image);
        nogil([&] {
          io::write_png(im, path);
          return 0;
        });
      },
      py::arg("path"), py::arg("image"), "Writes a uint8 (height, width, 3) image as PNG.");
  m.def(
      "read_png",
      [](const std::filesystem::path& path) {
        return image_array(nogil([&] { return io::read_png(path); }));
      },
      py::arg("path"), "Reads a PNG as a uint8 (height, width, 3) array.");
}

}  // namespace blend::python
