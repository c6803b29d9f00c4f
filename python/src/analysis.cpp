// Merging into the base, mesh quality, distortion metrics, surface distances.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <pybind11/stl.h>

#include "libblend/analysis/json.h"
#include "libblend/analysis/metrics.h"
#include "libblend/analysis/quality.h"
#include "libblend/analysis/sweep.h"
#include "libblend/core/geometry.h"
#include "libblend/merge/json.h"
#include "libblend/merge/merge.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/transfer.h"
#include "python/src/bindings.h"

namespace blend::python {

void bind_analysis(py::module_& m) {
  bind_options<MergeOptions>(m, "MergeOptions", "Options of merge() (libblend/merge/merge.h).");
  py::class_<MergeResult>(m, "MergeResult", "The base and P' as one mesh (merge()).")
      .def_property_readonly(
          "mesh", [](const MergeResult& r) -> const Mesh& { return r.mesh; },
          py::return_value_policy::reference_internal)
      .def_readonly("warnings", &MergeResult::warnings)
      .def_property_readonly(
          "diagnostics",
          [](const MergeResult& r) { return to_python(finite_json(without_timings(json(r)))); })
      .def("to_dict", [](const MergeResult& r) { return to_python(json(r)); });
  m.def(
      "merge",
      [](py::object base, const TransferResult& transfer, py::object options, py::kwargs kw) {
        const auto o = options_from<MergeOptions>(options, kw);
        const MeshArg b(base, "base");
        return nogil([&] { return merge(b, transfer, o); });
      },
      py::arg("base"), py::arg("transfer"), py::arg("options") = py::none(),
      "merge(base, transfer, options=None, **MergeOptions) -> MergeResult\n\nStage 9: makes one "
      "mesh of the base and a transfer's P' (method 'stitch': cut the footprint out and fill "
      "the gap; 'morph': move the base onto P', refine_to_patch=True to refine it first). "
      "transfer must come from a transfer onto this base.");

  bind_options<QualityOptions>(m, "QualityOptions", "Options of mesh_quality().");
  const auto quality = [](py::object mesh, py::object options, py::kwargs kw) {
    const auto o = options_from<QualityOptions>(options, kw);
    const MeshArg a(mesh, "mesh");
    const QualityReport r = nogil([&] { return mesh_quality(a, o); });
    return to_python(json(r));
  };
  const char* quality_doc =
      "mesh_quality(mesh, options=None, **QualityOptions) -> dict\n\nAngles, aspect ratios, "
      "degenerate and flipped faces, non-manifold elements, boundary loops, genus, components "
      "and CGAL self-intersections (docs/quality.md), as `blend quality --json` reports them.";
  m.def("mesh_quality", quality, py::arg("mesh"), py::arg("options") = py::none(), quality_doc);
  m.def("quality", quality, py::arg("mesh"), py::arg("options") = py::none(), quality_doc);

  m.def(
      "surface_distance",
      [](py::object a, py::object b) {
        const MeshArg x(a, "a"), y(b, "b");
        const SurfaceDistance d = nogil([&] { return surface_distance(x, y); });
        return to_python(json(d));
      },
      py::arg("a"), py::arg("b"),
      "surface_distance(a, b) -> dict: symmetric point-to-surface distance (hausdorff, rms, "
      "mean, samples).");

  bind_options<DistortionOptions>(m, "DistortionOptions", "Options of measure_distortion().");
  m.def(
      "measure_distortion",
      [](py::object patch, const TransferResult& r, py::object base, py::object options,
         py::kwargs kw) {
        const auto o = options_from<DistortionOptions>(options, kw);
        const MeshArg p(patch, "patch");
        const auto b = optional_mesh(base, "base");
        const Mesh* bp = b ? &b->get() : nullptr;
        const DistortionMetrics d = nogil([&] {
          return measure_distortion(p, r.thin_plate.mesh, r.blended, r.fit.fitted,
                                    r.segmentation, bp, o);
        });
        return to_python(json(d));
      },
      py::arg("patch"), py::arg("transfer"), py::arg("base") = py::none(),
      py::arg("options") = py::none(),
      "measure_distortion(patch, transfer, base=None, options=None, **DistortionOptions) -> dict"
      "\n\nFeature-distortion metrics of a transfer (docs/metrics.md): per feature component the "
      "local-frame shape error, the tilt of its axis and the rigid residual; their aggregates "
      "(shape_rms, shape_max, tilt_change_max_deg, ...; None where no component has an axis); the "
      "support stretch; with base, the fitted thin-plate's distance to it.\n\n"
      "measure_distortion(patch, thin_plate, blended, fitted, segmentation, base=None, ...) "
      "takes the four meshes and the SegmentResult instead.");
  m.def(
      "measure_distortion",
      [](py::object patch, py::object thin_plate, py::object blended, py::object fitted,
         const SegmentResult& segmentation, py::object base, py::object options, py::kwargs kw) {
        const auto o = options_from<DistortionOptions>(options, kw);
        const MeshArg p(patch, "patch"), t(thin_plate, "thin_plate"), bl(blended, "blended"),
            f(fitted, "fitted");
        const auto b = optional_mesh(base, "base");
        const Mesh* bp = b ? &b->get() : nullptr;
        const DistortionMetrics d = nogil(
            [&] { return measure_distortion(p, t, bl, f, segmentation, bp, o); });
        return to_python(json(d));
      },
      py::arg("patch"), py::arg("thin_plate"), py::arg("blended"), py::arg("fitted"),
      py::arg("segmentation"), py::arg("base") = py::none(), py::arg("options") = py::none());

  // Geometry and the placement helpers of the sweeps (libblend/analysis/sweep.h).
  m.def(
      "vertex_normals",
      [](py::object mesh) {
        const MeshArg a(mesh, "mesh");
        return take(nogil([&] { return vertex_normals(a); }));
      },
      py::arg("mesh"), "Unit angle-weighted vertex normals (n, 3).");
  m.def(
      "bounding_box_diagonal", [](py::object mesh) { return bounding_box_diagonal(MeshArg(mesh, "mesh")); },
      py::arg("mesh"));
  m.def(
      "mean_edge_length", [](py::object mesh) { return mean_edge_length(MeshArg(mesh, "mesh")); },
      py::arg("mesh"));
  m.def(
      "cut_disk",
      [](py::object source, int center, double radius) {
        const MeshArg a(source, "source");
        return nogil([&] { return cut_disk(a, center, radius); });
      },
      py::arg("source"), py::arg("center"), py::arg("radius"),
      "The topological disk of source within geodesic radius (edge-path length) of vertex "
      "center (TopologyError when that ball is no disk).");
  m.def(
      "relief_center",
      [](py::object source, double radius, int candidates, unsigned seed) {
        const MeshArg a(source, "source");
        return nogil([&] { return relief_center(a, radius, candidates, seed); });
      },
      py::arg("source"), py::arg("radius"), py::arg("candidates") = 32, py::arg("seed") = 1,
      "A vertex whose disk of radius is a piece of relief (a height field) rather than a limb.");
  m.def(
      "place_patch",
      [](py::object patch, std::array<double, 3> point, std::array<double, 3> normal, double size,
         double lift, double spin) {
        const MeshArg a(patch, "patch");
        return place_patch(a, Eigen::Vector3d(point[0], point[1], point[2]),
                           Eigen::Vector3d(normal[0], normal[1], normal[2]), size, lift, spin);
      },
      py::arg("patch"), py::arg("point"), py::arg("normal"), py::arg("size"),
      py::arg("lift") = 0.02, py::arg("spin") = 0.0,
      "The patch scaled to bounding-box diagonal size, its mean normal turned to normal, spun "
      "by spin radians, its centroid at point + lift * size * normal: a patch placed over a "
      "base for transfer().");
  m.def("sample_vertices",
        [](py::object base, int count, unsigned seed) {
          return sample_vertices(MeshArg(base, "base"), count, seed);
        },
        py::arg("base"), py::arg("count"), py::arg("seed") = 1,
        "count base vertices drawn by area, reproducibly from seed.");
  m.def("interior_vertex", [](py::object mesh) { return interior_vertex(MeshArg(mesh, "mesh")); },
        py::arg("mesh"), "The vertex of an open mesh farthest from its boundary.");
}

}  // namespace blend::python
