// The transfer's stages: segment, thin_plate, auto_references, fit,
// prepare_transfer / reconstruct, transfer; their options and results.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "io/references.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/transfer.h"
#include "python/src/bindings.h"

namespace blend::python {

namespace {

/// A preparation with its own copy of the patch (PreparedTransfer points to
/// the patch it was made from, which must outlive it).
struct Prepared {
  std::unique_ptr<Mesh> patch;
  PreparedTransfer prepared;
};

py::object diagnostics(const json& j) { return to_python(finite_json(without_timings(j))); }

template <typename T>
const T& self_as(py::handle self) {
  return self.cast<const T&>();
}

std::vector<Reference> read_references_arg(py::handle refs, const Mesh& patch, const Mesh& base) {
  std::vector<Reference> out;
  if (!refs || refs.is_none()) return out;
  if (py::isinstance<py::str>(refs) || py::hasattr(refs, "__fspath__"))
    return io::read_references(refs.cast<std::filesystem::path>());
  for (auto r : refs) {
    if (!py::isinstance<Reference>(r))
      throw InvalidInput("references: expected a list of libblend.Reference (or a JSON file), got " +
                         std::string(py::str(py::type::of(r).attr("__name__"))));
    out.push_back(r.cast<Reference>());
  }
  check_references(out, patch, base);
  return out;
}

py::list components_list(py::handle self, const std::vector<FeatureComponent>& cs) {
  py::list l;
  for (const auto& c : cs) {
    py::dict d;
    d["vertices"] = view(c.vertices, self);
    d["touches_boundary"] = c.touches_boundary;
    d["max_score"] = c.max_score;
    l.append(d);
  }
  return l;
}

void bind_results(py::module_& m) {
  py::class_<Reference>(m, "Reference",
                        "A placement reference: patch_vertex on base_vertex, or on the point "
                        "with barycentric coordinates bary of base_face.")
      .def(py::init([](int patch_vertex, int base_vertex, int base_face, py::object bary) {
             Reference r;
             r.patch_vertex = patch_vertex;
             r.base_vertex = base_vertex;
             r.base_face = base_face;
             if (!bary.is_none()) {
               const auto b = bary.cast<std::vector<double>>();
               if (b.size() != 3) throw InvalidInput("Reference: bary must have 3 entries");
               r.bary = Eigen::Vector3d(b[0], b[1], b[2]);
             }
             return r;
           }),
           py::arg("patch_vertex"), py::arg("base_vertex") = -1, py::arg("base_face") = -1,
           py::arg("bary") = py::none())
      .def_readwrite("patch_vertex", &Reference::patch_vertex)
      .def_readwrite("base_vertex", &Reference::base_vertex)
      .def_readwrite("base_face", &Reference::base_face)
      .def_property_readonly("bary",
                             [](const Reference& r) {
                               return std::vector<double>{r.bary[0], r.bary[1], r.bary[2]};
                             })
      .def("__eq__",
           [](const Reference& a, const Reference& b) {
             return a.patch_vertex == b.patch_vertex && a.base_vertex == b.base_vertex &&
                    a.base_face == b.base_face && a.bary == b.bary;
           })
      .def("__repr__", [](const Reference& r) {
        return "libblend.Reference(patch_vertex=" + std::to_string(r.patch_vertex) +
               ", base_vertex=" + std::to_string(r.base_vertex) +
               ", base_face=" + std::to_string(r.base_face) + ")";
      });

  py::class_<SegmentResult>(m, "SegmentResult", "The split of a patch (segment()).")
      .def_property_readonly(
          "score", member_view(&SegmentResult::score),
          "R per vertex, in [0, 1]")
      .def_property_readonly(
          "displacement",
          member_view(&SegmentResult::displacement),
          "F_d per vertex (before normalisation)")
      .def_property_readonly(
          "rotation", member_view(&SegmentResult::rotation),
          "F_r per vertex, radians")
      .def_property_readonly(
          "height", member_view(&SegmentResult::height),
          "height above the refinement's thin-plate per vertex")
      .def_property_readonly(
          "smoothed", member_view(&SegmentResult::smoothed),
          "S, the smoothed patch (n, 3)")
      .def_property_readonly(
          "is_feature", member_view(&SegmentResult::is_feature),
          "1 for I_feature, per vertex (uint8)")
      .def_property_readonly(
          "feature", member_view(&SegmentResult::feature),
          "I_feature, sorted vertex indices")
      .def_property_readonly(
          "smooth", member_view(&SegmentResult::smooth),
          "I_smooth, sorted vertex indices")
      .def_property_readonly(
          "components",
          [](py::object s) { return components_list(s, self_as<SegmentResult>(s).components); },
          "feature components: dicts of vertices, touches_boundary, max_score")
      .def_readonly("warnings", &SegmentResult::warnings, "e.g. a component touching the boundary")
      .def_property_readonly(
          "diagnostics", [](const SegmentResult& r) { return to_python(json(r.diagnostics)); })
      .def("to_dict", [](const SegmentResult& r) { return to_python(json(r)); });

  py::class_<ThinPlateResult>(m, "ThinPlateResult", "The thin-plate of a patch (thin_plate()).")
      .def_property_readonly(
          "positions", member_view(&ThinPlateResult::positions))
      .def_property_readonly(
          "mesh", [](const ThinPlateResult& r) -> const Mesh& { return r.mesh; },
          py::return_value_policy::reference_internal)
      .def_readonly("warnings", &ThinPlateResult::warnings, "e.g. a residual above max_residual")
      .def_property_readonly(
          "diagnostics", [](const ThinPlateResult& r) { return to_python(json(r.diagnostics)); })
      .def("to_dict", [](const ThinPlateResult& r) { return to_python(json(r)); });

  py::class_<FitResult>(m, "FitResult", "The thin-plate fitted onto the base (fit()).")
      .def_property_readonly(
          "fitted", [](const FitResult& r) -> const Mesh& { return r.fitted; },
          py::return_value_policy::reference_internal, "the fitted thin-plate on the base")
      .def_readonly("references", &FitResult::references, "the placement references used (list of Reference)")
      .def_readonly("auto_references", &FitResult::auto_references, "the references were found automatically")
      .def_readonly("patch_flipped", &FitResult::patch_flipped, "the thin-plate faces away from the base and was reversed")
      .def_readonly("warnings", &FitResult::warnings, "growths, dropped references, projected vertices, ...")
      .def_property_readonly(
          "patch_uv", [](py::object s) { return view(self_as<FitResult>(s).patch_uv.uv, s); },
          "the thin-plate's UV map (n, 2)")
      .def_property_readonly(
          "region_uv", [](py::object s) { return view(self_as<FitResult>(s).region_uv.uv, s); },
          "the base region's UV map (one row per region vertex)")
      .def_property_readonly(
          "aligned_uv", member_view(&FitResult::aligned_uv),
          "the thin-plate's UV after alignment")
      .def_property_readonly(
          "region", [](const FitResult& r) -> const Mesh& { return r.region.mesh; },
          py::return_value_policy::reference_internal, "the base region (a disk)")
      .def_property_readonly(
          "region_base_vertex",
          [](py::object s) { return view(self_as<FitResult>(s).region.base_vertex, s); },
          "region vertex -> base vertex")
      .def_property_readonly("diagnostics",
                             [](const FitResult& r) { return diagnostics(json(r)); })
      .def_property_readonly("seconds", [](const FitResult& r) { return to_python(json(r.seconds)); })
      .def("to_dict", [](const FitResult& r) { return to_python(json(r)); });

  py::class_<ReconstructResult>(m, "ReconstructResult", "P' from a reconstruction method.")
      .def_property_readonly(
          "positions", member_view(&ReconstructResult::positions))
      .def_property_readonly(
          "mesh", [](const ReconstructResult& r) -> const Mesh& { return r.mesh; },
          py::return_value_policy::reference_internal)
      .def_readonly("method", &ReconstructResult::method, "the registered method that ran")
      .def_readonly("iterations", &ReconstructResult::iterations, "iterations of its nonlinear solver (0: direct)")
      .def_readonly("converged", &ReconstructResult::converged, "the method reached its tolerance")
      .def_readonly("energy", &ReconstructResult::energy, "energy per iteration, if the method has one")
      .def_readonly("flipped_faces", &ReconstructResult::flipped_faces, "faces of P' whose normal opposes the fitted thin-plate's")
      .def_readonly("warnings", &ReconstructResult::warnings, "the method's warnings")
      .def_property_readonly("diagnostics",
                             [](const ReconstructResult& r) { return diagnostics(json(r)); })
      .def("to_dict", [](const ReconstructResult& r) { return to_python(json(r)); });

  py::class_<TransferResult>(m, "TransferResult",
                             "The whole transfer: the blended patch P' and every stage's result.")
      .def_property_readonly(
          "blended", [](const TransferResult& r) -> const Mesh& { return r.blended; },
          py::return_value_policy::reference_internal, "P', the patch's connectivity on the base")
      .def_property_readonly(
          "segmentation", [](const TransferResult& r) -> const SegmentResult& { return r.segmentation; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "thin_plate", [](const TransferResult& r) -> const ThinPlateResult& { return r.thin_plate; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "fit", [](const TransferResult& r) -> const FitResult& { return r.fit; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "reconstruction",
          [](const TransferResult& r) -> const ReconstructResult& { return r.reconstruction; },
          py::return_value_policy::reference_internal)
      .def_readonly("warnings", &TransferResult::warnings, "every stage's warnings, prefixed with its name")
      .def_property_readonly("gates",
                             [](const TransferResult& r) {
                               py::list l;
                               for (const auto& g : r.gates) l.append(to_python(json(g)));
                               return l;
                             },
                             "every quality gate (dicts: name, stage, value, threshold, passed, "
                             "message; docs/quality-gates.md)")
      .def_property_readonly("gates_failed", &TransferResult::gates_failed,
                             "some quality gate failed (its message is among the warnings)")
      .def_property_readonly("seconds",
                             [](const TransferResult& r) { return to_python(json(r.seconds)); },
                             "wall time of every stage")
      .def_property_readonly("diagnostics",
                             [](const TransferResult& r) { return diagnostics(json(r)); },
                             "every scalar of every stage (no timings), as a dict")
      .def("to_dict", [](const TransferResult& r) { return to_python(json(r)); });

  py::class_<Prepared>(m, "PreparedTransfer",
                       "Stages 1-7 of a transfer (prepare_transfer()), for any number of "
                       "reconstruct(prepared, method) calls.")
      .def_property_readonly(
          "segmentation",
          [](const Prepared& p) -> const SegmentResult& { return p.prepared.segmentation; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "thin_plate",
          [](const Prepared& p) -> const ThinPlateResult& { return p.prepared.thin_plate; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "fit", [](const Prepared& p) -> const FitResult& { return p.prepared.fit; },
          py::return_value_policy::reference_internal)
      .def_property_readonly(
          "patch", [](const Prepared& p) -> const Mesh& { return *p.patch; },
          py::return_value_policy::reference_internal)
      .def_property_readonly("options", [](const Prepared& p) { return p.prepared.options; })
      .def_property_readonly("warnings", [](const Prepared& p) { return p.prepared.warnings; })
      .def_property_readonly("gates",
                             [](const Prepared& p) {
                               py::list l;
                               for (const auto& g : p.prepared.gates) l.append(to_python(json(g)));
                               return l;
                             })
      .def_property_readonly("seconds", [](const Prepared& p) {
        return to_python(json(p.prepared.seconds));
      });
}

constexpr const char* kMeshArgs =
    "Meshes are libblend.Mesh objects or (V, F) pairs (V float64 (n, 3), F int32/int64 (m, 3)); "
    "arrays are checked before any work.";

}  // namespace

void bind_pipeline(py::module_& m) {
  bind_options<SegmentOptions>(m, "SegmentOptions", "Options of segment() (libblend/pipeline/segment.h).");
  bind_options<ThinPlateOptions>(m, "ThinPlateOptions",
                                 "Options of thin_plate() (libblend/pipeline/thinplate.h).");
  bind_options<AutoReferenceOptions>(m, "AutoReferenceOptions",
                                     "Options of auto_references() (libblend/pipeline/placement.h).");
  bind_options<FitOptions>(m, "FitOptions", "Options of fit() (libblend/pipeline/fit.h).");
  bind_options<ReconstructOptions>(m, "ReconstructOptions",
                                   "Options of reconstruct() (libblend/pipeline/reconstruct.h).");
  bind_options<TransferOptions>(
      m, "TransferOptions",
      "Options of transfer() and prepare_transfer() (libblend/pipeline/transfer.h): one "
      "struct per stage (segment, thin_plate, fit, reconstruct, quality), the one solver "
      "choice and the thread count.")
      .def("validate", [](const TransferOptions& o) { validate(o); },
           "Checks every option; raises InvalidOption naming the first bad one.")
      .def("resolved", [](const TransferOptions& o) { return resolve(o); },
           "The options each stage runs with (solver and threads written into every stage).");
  bind_results(m);

  m.def(
      "segment",
      [](py::object patch, py::object options, py::kwargs kw) {
        const auto o = options_from<SegmentOptions>(options, kw);
        const MeshArg p(patch, "patch");
        return nogil([&] { return segment(p, o); });
      },
      py::arg("patch"), py::arg("options") = py::none(),
      (std::string("segment(patch, options=None, **SegmentOptions) -> SegmentResult\n\n"
                   "Stage 1: splits the patch's vertices into features and the smooth part "
                   "(paper 3.1). ") + kMeshArgs)
          .c_str());

  m.def(
      "thin_plate",
      [](py::object patch, py::object feature, py::object options, py::kwargs kw) {
        const auto o = options_from<ThinPlateOptions>(options, kw);
        const MeshArg p(patch, "patch");
        if (py::isinstance<SegmentResult>(feature)) {
          const auto& seg = feature.cast<const SegmentResult&>();
          return nogil([&] { return thin_plate(p, seg, o); });
        }
        const std::vector<int> f =
            read_indices(feature, Eigen::Index(p.get().n_vertices()), "feature");
        return nogil([&] { return thin_plate(p, f, o); });
      },
      py::arg("patch"), py::arg("feature"), py::arg("options") = py::none(),
      (std::string("thin_plate(patch, feature, options=None, **ThinPlateOptions) -> "
                   "ThinPlateResult\n\nStage 2: the biharmonic fill of the feature vertices "
                   "(feature: a SegmentResult or an integer array of vertex indices). ") +
       kMeshArgs)
          .c_str());

  m.def(
      "auto_references",
      [](py::object patch, py::object base, py::object options, py::kwargs kw) {
        const auto o = options_from<AutoReferenceOptions>(options, kw);
        const MeshArg p(patch, "patch"), b(base, "base");
        return nogil([&] { return auto_references(p, b, o); });
      },
      py::arg("patch"), py::arg("base"), py::arg("options") = py::none(),
      "auto_references(patch, base, options=None, **AutoReferenceOptions) -> [Reference]\n\n"
      "Placement references found automatically: patch vertices near the base, each on its "
      "nearest base surface point.");

  m.def("read_references", &io::read_references, py::arg("path"),
        "References from a JSON file (io/references.h).");
  m.def(
      "write_references",
      [](const std::filesystem::path& path, const std::vector<Reference>& refs) {
        io::write_references(path, refs);
      },
      py::arg("path"), py::arg("references"), "Writes references as JSON, atomically.");

  const auto fit = [](py::object thin_plate, py::object base, py::object references,
                      py::object options, py::kwargs kw) {
    const auto o = options_from<FitOptions>(options, kw);
    const MeshArg t(thin_plate, "thin_plate"), b(base, "base");
    auto refs = read_references_arg(references, t, b);
    return nogil([&] { return fit_thin_plate(t, b, std::move(refs), o); });
  };
  const std::string fit_doc =
      std::string(
          "fit(thin_plate, base, references=None, options=None, **FitOptions) -> FitResult\n\n"
          "Stages 3-7: placement, base region, ARAP unfolding, alignment, mapping. references: "
          "a list of Reference, a JSON file, or None (automatic). ") +
      kMeshArgs;
  m.def("fit_thin_plate", fit, py::arg("thin_plate"), py::arg("base"),
        py::arg("references") = py::none(), py::arg("options") = py::none(), fit_doc.c_str());
  m.def("fit", fit, py::arg("thin_plate"), py::arg("base"), py::arg("references") = py::none(),
        py::arg("options") = py::none(), fit_doc.c_str());

  m.def(
      "transfer",
      [](py::object patch, py::object base, py::object references, py::object options,
         py::object progress, py::kwargs kw) {
        auto o = options_from<TransferOptions>(options, kw);
        const MeshArg p(patch, "patch"), b(base, "base");
        auto refs = read_references_arg(references, p, b);
        return with_progress(progress, o.progress,
                             [&] { return transfer(p, b, std::move(refs), o); });
      },
      py::arg("patch"), py::arg("base"), py::arg("references") = py::none(),
      py::arg("options") = py::none(), py::arg("progress") = py::none(),
      (std::string("transfer(patch, base, references=None, options=None, progress=None, "
                   "**TransferOptions) -> TransferResult\n\n"
                   "The whole transfer (segment, thin-plate, fit, reconstruct): the detail of "
                   "the patch on the base. Options: a TransferOptions (or dict), then keyword "
                   "arguments, e.g. transfer(p, b, reconstruct={'method': 'biharmonic'}, "
                   "solver='cholmod'). progress: a callable receiving each stage's line. The "
                   "GIL is released while it runs. Equals the blend program's transfer bit for "
                   "bit. ") +
       kMeshArgs)
          .c_str());

  m.def(
      "prepare_transfer",
      [](py::object patch, py::object base, py::object references, py::object options,
         py::object progress, py::kwargs kw) {
        auto o = options_from<TransferOptions>(options, kw);
        const MeshArg p(patch, "patch"), b(base, "base");
        auto refs = read_references_arg(references, p, b);
        auto w = std::make_unique<Prepared>();
        w->patch = std::make_unique<Mesh>(p.get());
        const Mesh& own = *w->patch;
        w->prepared = with_progress(progress, o.progress, [&] {
          return prepare_transfer(own, b, std::move(refs), o);
        });
        w->prepared.options.progress = nullptr;
        return w;
      },
      py::arg("patch"), py::arg("base"), py::arg("references") = py::none(),
      py::arg("options") = py::none(), py::arg("progress") = py::none(),
      "prepare_transfer(patch, base, references=None, options=None, progress=None, "
      "**TransferOptions) -> PreparedTransfer\n\nStages 1-7 once; reconstruct(prepared, method) "
      "then runs stage 8 with any method, reusing them.");

  m.def(
      "reconstruct",
      [](const Prepared& w, py::object method, py::object options, py::object progress,
         py::kwargs kw) {
        ReconstructOptions base = w.prepared.options.reconstruct;
        if (!options.is_none()) base = options_from<ReconstructOptions>(options, py::kwargs());
        ReconstructOptions o = options_from<ReconstructOptions>(py::cast(base), kw);
        if (!method.is_none()) o.method = method.cast<std::string>();
        std::function<void(const std::string&)> report;
        return with_progress(progress, report, [&] { return reconstruct(w.prepared, o, report); });
      },
      py::arg("prepared"), py::arg("method") = py::none(), py::arg("options") = py::none(),
      py::arg("progress") = py::none(),
      "reconstruct(prepared, method=None, options=None, progress=None, **ReconstructOptions) "
      "-> TransferResult\n\nStage 8 on a preparation, starting from the preparation's "
      "reconstruction options; method: any name of list_methods().\n\n"
      "reconstruct(patch, thin_plate, fitted, smooth, options=None, segmentation=None, "
      "thin_plate_uv=None, **ReconstructOptions) -> ReconstructResult\n\nThe stage on its own "
      "inputs: P, its thin-plate, the fitted thin-plate (a Mesh or positions (n, 3)) and "
      "I_smooth; segmentation (a SegmentResult) gives the components the boundary blend fades, "
      "thin_plate_uv the thin-plate's UV map (FitResult.patch_uv).");
  m.def(
      "reconstruct",
      [](py::object patch, py::object thin_plate, py::object fitted, py::object smooth,
         py::object options, py::object segmentation, py::object thin_plate_uv, py::kwargs kw) {
        const auto o = options_from<ReconstructOptions>(options, kw);
        const MeshArg p(patch, "patch"), t(thin_plate, "thin_plate");
        const MatX3 F = py::isinstance<Mesh>(fitted) ? MatX3(points(fitted.cast<const Mesh&>()))
                                                     : read_points(fitted, "fitted");
        const auto n = Eigen::Index(p.get().n_vertices());
        const std::vector<int> s = read_indices(smooth, n, "smooth");
        const std::vector<FeatureComponent>* comps = nullptr;
        if (!segmentation.is_none()) comps = &segmentation.cast<const SegmentResult&>().components;
        MatX2 uv;
        if (!thin_plate_uv.is_none()) {
          const py::array_t<double, py::array::c_style | py::array::forcecast> a(thin_plate_uv);
          if (a.ndim() != 2 || a.shape(1) != 2 || a.shape(0) != n)
            throw InvalidInput("thin_plate_uv: expected float64 of shape (n, 2)");
          uv = Eigen::Map<const MatX2>(a.data(), a.shape(0), 2);
        }
        return nogil([&] { return reconstruct(p, t, F, s, o, comps, uv); });
      },
      py::arg("patch"), py::arg("thin_plate"), py::arg("fitted"), py::arg("smooth"),
      py::arg("options") = py::none(), py::arg("segmentation") = py::none(),
      py::arg("thin_plate_uv") = py::none());
}

}  // namespace blend::python
