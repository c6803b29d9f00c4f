// Meshes, mesh files, validation and the generators.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "io/mesh_io.h"
#include "libblend/analysis/json.h"
#include "libblend/core/geometry.h"
#include "libblend/core/validate.h"
#include "libblend/repair/json.h"
#include "libblend/repair/repair.h"
#include "libblend/synth/json.h"
#include "libblend/synth/synth.h"
#include "python/src/bindings.h"

namespace blend::python {

namespace {

/// A face soup for validate(): an (m, k) integer array or a list of index lists.
std::vector<std::vector<int>> face_soup(py::handle obj) {
  std::vector<std::vector<int>> faces;
  if (py::isinstance<py::array>(obj)) {
    const auto a = py::reinterpret_borrow<py::array>(obj);
    if (a.ndim() != 2 || a.dtype().kind() != 'i')
      throw InvalidInput("F: expected an integer array of shape (m, k) or a list of index lists");
    const py::array_t<long long, py::array::forcecast> b(a);
    const auto r = b.unchecked<2>();
    faces.resize(std::size_t(a.shape(0)));
    for (py::ssize_t f = 0; f < a.shape(0); ++f)
      for (py::ssize_t k = 0; k < a.shape(1); ++k) faces[std::size_t(f)].push_back(int(r(f, k)));
    return faces;
  }
  for (auto face : obj) {
    std::vector<int> idx;
    for (auto v : face) idx.push_back(v.cast<int>());
    faces.push_back(std::move(idx));
  }
  return faces;
}

py::dict geometry_info(const Mesh& mesh) {
  py::dict d;
  d["bounding_box_diagonal"] = bounding_box_diagonal(mesh);
  d["mean_edge_length"] = mesh.n_edges() > 0 ? mean_edge_length(mesh) : 0.0;
  d["surface_area"] = surface_area(mesh);
  return d;
}

py::dict info_of(const Mesh& mesh, const ValidationOptions& options) {
  const ValidationReport r = nogil([&] { return validate(mesh, options); });
  py::dict d = to_python(json(r));
  for (auto [k, v] : geometry_info(mesh)) d[k] = v;
  return d;
}

void bind_generated(py::module_& m) {
  py::class_<synth::Patch>(m, "Patch",
                           "A generated patch and its analytic ground truth (libblend/synth/"
                           "synth.h). Every array has one row per mesh vertex.")
      .def_property_readonly(
          "mesh", [](const synth::Patch& p) -> const Mesh& { return p.mesh; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "V", [](py::object self) { return view(points(self.cast<const synth::Patch&>().mesh), self); })
      .def_property_readonly("F", [](const synth::Patch& p) { return faces_array(p.mesh); })
      .def_property_readonly(
          "feature_mask",
          member_view(&synth::Patch::feature_mask),
          "1 on a feature vertex, else 0 (uint8)")
      .def_property_readonly(
          "feature_id",
          member_view(&synth::Patch::feature_id),
          "index into features where the mask is 1, else -1")
      .def_property_readonly(
          "features",
          [](const synth::Patch& p) {
            py::list l;
            for (const auto& f : p.features) l.append(to_python(json(f)));
            return l;
          },
          "analytic description of each feature (dicts)")
      .def_property_readonly(
          "support", member_view(&synth::Patch::support),
          "smooth support S(u, v): the ideal thin plate (n, 3)")
      .def_property_readonly(
          "normal", member_view(&synth::Patch::normal),
          "unit support normal (n, 3)")
      .def_property_readonly(
          "height", member_view(&synth::Patch::height),
          "signed detail height above the support (n,)")
      .def_property_readonly(
          "uv", member_view(&synth::Patch::uv),
          "parameter coordinates (n, 2)")
      .def("__iter__", [](py::object self) {
        const auto& p = self.cast<const synth::Patch&>();
        return py::iter(py::make_tuple(view(points(p.mesh), self), faces_array(p.mesh)));
      });

  bind_options<synth::BladeOptions>(m, "BladeOptions", "Options of generate('blade').");
  bind_options<synth::CylinderOptions>(m, "CylinderOptions", "Options of generate('cylinder').");
  bind_options<synth::SphereOptions>(m, "SphereOptions", "Options of generate('sphere').");
  bind_options<synth::PlaneOptions>(m, "PlaneOptions", "Options of generate('plane').");
  bind_options<synth::PatchOptions>(m, "PatchOptions",
                                    "Options shared by every patch generator (the 'patch' field).");
  bind_options<synth::BumpOptions>(m, "BumpOptions", "Options of generate('bump').");
  bind_options<synth::ScratchOptions>(m, "ScratchOptions", "Options of generate('scratch').");
  bind_options<synth::CageOptions>(m, "CageOptions", "Options of generate('cage').");
  bind_options<synth::NoiseOptions>(m, "NoiseOptions", "Options of generate('noise').");

  m.def(
      "generate",
      [](const std::string& kind, py::object options, py::kwargs kw) -> py::object {
        using namespace synth;
        const auto base = [&](auto make, auto tag) -> py::object {
          using T = decltype(tag);
          const T o = options_from<T>(options, kw);
          return py::cast(nogil([&] { return make(o); }));
        };
        const auto patch = [&](auto make, auto tag) -> py::object {
          using T = decltype(tag);
          const T o = options_from<T>(options, kw);
          return py::cast(nogil([&] { return make(o); }));
        };
        if (kind == "blade") return base(&blade, BladeOptions{});
        if (kind == "cylinder") return base(&cylinder, CylinderOptions{});
        if (kind == "sphere") return base(&sphere, SphereOptions{});
        if (kind == "plane") return base(&plane, PlaneOptions{});
        if (kind == "bump") return patch(&bump_patch, BumpOptions{});
        if (kind == "scratch") return patch(&scratch_patch, ScratchOptions{});
        if (kind == "cage") return patch(&cage_patch, CageOptions{});
        if (kind == "noise") return patch(&noise_patch, NoiseOptions{});
        throw InvalidInput("generate: unknown kind '" + kind +
                           "' (bases: blade, cylinder, sphere, plane; patches: bump, scratch, "
                           "cage, noise)");
      },
      py::arg("kind"), py::arg("options") = py::none(),
      "generate(kind, options=None, **kwargs)\n\n"
      "A synthetic base (kind 'blade', 'cylinder', 'sphere', 'plane': returns a Mesh) or patch "
      "('bump', 'scratch', 'cage', 'noise': returns a Patch with its ground truth), from "
      "libblend/synth/synth.h. Keyword arguments are the fields of BladeOptions, "
      "CylinderOptions, SphereOptions, PlaneOptions, BumpOptions, ScratchOptions, CageOptions "
      "or NoiseOptions; a patch's shared options go in patch={...}, e.g.\n"
      "  generate('bump', count=3, sigma=0.05, patch={'resolution': 65, 'support': 'cylinder'})\n"
      "Deterministic: the same options give bit-identical meshes.");
  m.def(
      "list_generators",
      [] {
        return std::vector<std::string>{"blade", "cylinder", "sphere", "plane",
                                        "bump",  "scratch",  "cage",   "noise"};
      },
      "Kinds accepted by generate(): four bases, then four patches.");
}

}  // namespace

void bind_mesh(py::module_& m) {
  py::class_<Mesh>(m, "Mesh",
                   "A triangle mesh (OpenMesh, double precision).\n\n"
                   "Mesh(V, F): V float64 (n, 3), F int32 or int64 (m, 3), checked (shape, dtype, "
                   "finite, indices in range, faces OpenMesh can add). .V is a read-only view "
                   "of the mesh's own points (no copy); .F a new int32 array. A Mesh unpacks "
                   "as V, F = mesh.")
      .def(py::init([](py::object V, py::object F) {
             MeshArg arg(py::make_tuple(V, F), "mesh");
             return Mesh(arg.get());
           }),
           py::arg("V"), py::arg("F"))
      .def_property_readonly(
          "V", [](py::object self) { return view(points(self.cast<const Mesh&>()), self); },
          "positions, read-only float64 (n, 3) view of the mesh's memory")
      .def_property_readonly("F", &faces_array, "triangles, int32 (m, 3)")
      .def_property_readonly("n_vertices", [](const Mesh& mesh) { return mesh.n_vertices(); })
      .def_property_readonly("n_faces", [](const Mesh& mesh) { return mesh.n_faces(); })
      .def("copy", [](const Mesh& mesh) { return Mesh(mesh); })
      .def("with_points",
           [](const Mesh& mesh, py::object V) {
             const MatX3 P = read_points(V, "V");
             if (P.rows() != Eigen::Index(mesh.n_vertices()))
               throw InvalidInput("with_points: V has " + std::to_string(P.rows()) +
                                  " rows, the mesh " + std::to_string(mesh.n_vertices()) +
                                  " vertices");
             return with_points(mesh, P);
           },
           py::arg("V"), "The same connectivity with new positions.")
      .def("__iter__",
           [](py::object self) {
             const auto& mesh = self.cast<const Mesh&>();
             return py::iter(py::make_tuple(view(points(mesh), self), faces_array(mesh)));
           })
      .def("__len__", [](const Mesh&) { return 2; })
      .def("__repr__", [](const Mesh& mesh) {
        return "libblend.Mesh(" + std::to_string(mesh.n_vertices()) + " vertices, " +
               std::to_string(mesh.n_faces()) + " faces)";
      });

  m.def(
      "read_mesh",
      [](const std::filesystem::path& path, bool allow_polygons, bool allow_skipped_faces) {
        io::ReadOptions ro;
        ro.allow_polygons = allow_polygons;
        ro.allow_skipped_faces = allow_skipped_faces;
        io::ReadInfo info;
        Mesh mesh = nogil([&] { return io::read_mesh(path, ro, &info); });
        if (info.skipped_faces > 0) {
          const std::string msg = path.string() + ": " + std::to_string(info.skipped_faces) +
                                  " faces could not be added and were skipped (first: " +
                                  info.first_skip_reason + ")";
          PyErr_WarnEx(PyExc_UserWarning, msg.c_str(), 1);
        }
        return mesh;
      },
      py::arg("path"), py::arg("allow_polygons") = true, py::arg("allow_skipped_faces") = true,
      "Reads an OBJ, OFF, PLY or STL file into a Mesh (io/mesh_io.h): positions exact for OBJ, "
      "OFF and PLY; polygons fan-triangulated; faces that cannot be added are skipped with a "
      "warning (allow_skipped_faces=False raises FileError instead).");
  m.def(
      "read",
      [](const std::filesystem::path& path) {
        py::object mesh = py::module_::import("libblend").attr("read_mesh")(path);
        return py::tuple(mesh.attr("__iter__")());
      },
      py::arg("path"),
      "read(path) -> (V, F): a mesh file as arrays (V a read-only view of the mesh read, F "
      "int32). See read_mesh.");
  m.def(
      "write",
      [](const std::filesystem::path& path, py::object V, py::object F, py::object scalar,
         const std::string& scalar_name, bool binary) {
        MeshArg arg(F.is_none() ? V : py::object(py::make_tuple(V, F)), "write");
        io::WriteOptions wo;
        wo.binary = binary;
        wo.scalar_name = scalar_name;
        std::vector<double> s;
        if (!scalar.is_none()) {
          s = read_vector(scalar, Eigen::Index(arg.get().n_vertices()), "scalar");
          wo.scalar = &s;
        }
        nogil([&] {
          io::write_mesh(arg.get(), path, wo);
          return 0;
        });
      },
      py::arg("path"), py::arg("V"), py::arg("F") = py::none(), py::arg("scalar") = py::none(),
      py::arg("scalar_name") = "scalar", py::arg("binary") = true,
      "write(path, V, F) or write(path, mesh): writes a mesh file (format from the extension), "
      "atomically: a failed write leaves no partial file. scalar: one float64 per vertex, PLY "
      "only, stored as scalar_name.");

  m.def(
      "read_vertex_scalar",
      [](const std::filesystem::path& path, const std::string& name) -> py::object {
        auto s = nogil([&] { return io::read_vertex_scalar(path, name); });
        if (!s) return py::none();
        return take(std::move(*s));
      },
      py::arg("path"), py::arg("name"),
      "The per-vertex scalar property `name` of a PLY file (float64 array), or None.");

  bind_options<ValidationOptions>(m, "ValidationOptions", "Options of validate() and info().");
  m.def(
      "validate",
      [](py::object V, py::object F, py::object options, py::kwargs kw) {
        const auto o = options_from<ValidationOptions>(options, kw);
        const py::array a = py::module_::import("numpy").attr("asarray")(V);
        if (a.ndim() != 2 || a.shape(1) != 3 || !a.dtype().is(py::dtype::of<double>()))
          throw InvalidInput("validate: V must be float64 of shape (n, 3)");
        const auto r = py::array_t<double>(a).unchecked<2>();
        MatX3 P(a.shape(0), 3);
        for (py::ssize_t i = 0; i < a.shape(0); ++i)
          for (int k = 0; k < 3; ++k) P(i, k) = r(i, k);
        const auto faces = face_soup(F);
        const ValidationReport rep = nogil([&] { return validate(P, faces, o); });
        return to_python(json(rep));
      },
      py::arg("V"), py::arg("F"), py::arg("options") = py::none(),
      "validate(V, F, **ValidationOptions) -> dict\n\nValidates a face soup (F an integer "
      "array or a list of index lists of any length): non-triangles, out-of-range indices, "
      "non-manifold edges and vertices, inconsistent orientation, degenerate faces, NaN/Inf, "
      "isolated vertices, boundary loops, components, Euler characteristic, genus; 'valid' "
      "and one message per problem in 'problems'. Raises nothing for a bad mesh: that is what "
      "it reports.");
  m.def(
      "info",
      [](py::object mesh, py::object options, py::kwargs kw) {
        const auto o = options_from<ValidationOptions>(options, kw);
        if (py::isinstance<py::str>(mesh) || py::hasattr(mesh, "__fspath__")) {
          const std::filesystem::path path = mesh.cast<std::filesystem::path>();
          io::ReadInfo ri;
          const Mesh m2 = nogil([&] { return io::read_mesh(path, {}, &ri); });
          py::dict d = info_of(m2, o);
          d["file"] = path.string();
          d["format"] = io::format_name(ri.format);
          d["faces_in_file"] = ri.faces_in_file;
          d["polygons"] = ri.polygons;
          d["skipped_faces"] = ri.skipped_faces;
          return d;
        }
        const MeshArg arg(mesh, "mesh");
        return info_of(arg.get(), o);
      },
      py::arg("mesh"), py::arg("options") = py::none(),
      "info(mesh_or_path, **ValidationOptions) -> dict\n\nThe validation report of a Mesh, a "
      "(V, F) pair or a mesh file (as `blend info --json`), with its bounding-box diagonal, "
      "mean edge length and surface area.");

  bind_options<RepairOptions>(m, "RepairOptions", "Options of repair().");
  m.def(
      "repair",
      [](py::object mesh, py::object options, py::kwargs kw) {
        const auto o = options_from<RepairOptions>(options, kw);
        RepairResult r;
        if (py::isinstance<Mesh>(mesh)) {
          const Mesh& in = mesh.cast<const Mesh&>();
          r = nogil([&] { return blend::repair(in, o); });
        } else {
          if (!(py::isinstance<py::tuple>(mesh) || py::isinstance<py::list>(mesh)) ||
              py::len(mesh) != 2)
            throw InvalidInput("repair: expected a Mesh or a (V, F) pair");
          const auto seq = py::reinterpret_borrow<py::sequence>(mesh);
          const MatX3 V = read_points(seq[0], "repair V");
          const auto faces = face_soup(seq[1]);
          r = nogil([&] { return blend::repair(V, faces, o); });
        }
        return py::make_tuple(py::cast(std::move(r.mesh)), to_python(json(r.report)));
      },
      py::arg("mesh"), py::arg("options") = py::none(),
      "repair(mesh, **RepairOptions) -> (Mesh, report dict)\n\nmesh: a Mesh, or a (V, F) face "
      "soup (F an integer array or index lists; it may be non-manifold). Merges duplicate points, "
      "removes isolated vertices and degenerate faces, splits non-manifold vertices, orients "
      "and drops debris components (CGAL), counting every change.");

  bind_generated(m);
}

}  // namespace blend::python
