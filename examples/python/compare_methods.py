#!/usr/bin/python3
"""Compares the reconstruction methods on generated and real patches and bases.

For each case the patch is placed over the base, the transfer is prepared
once (segmentation, thin-plate, fit) and reconstructed with every registered
method; the distortion metrics of docs/metrics.md are measured on each
result. Prints one table and saves a figure of the shape error and the tilt
change per method.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/compare_methods.py \
        --data ../shared/data --out compare-methods.png
"""
import argparse
import math
import os
import pathlib
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import libblend  # noqa: E402


def placed_over(patch, base, vertex, size):
    """The patch placed a little above `vertex` of the base, facing along its normal."""
    normals = libblend.vertex_normals(base)
    return libblend.place_patch(patch, base.V[vertex], normals[vertex], size=size, lift=0.02)


def generated_cases():
    bumps = libblend.generate("bump", count=3, sigma=0.06, patch={"resolution": 65})
    cages = libblend.generate("cage", count=2, side=0.2, height=0.06, patch={"resolution": 65})
    cylinder = libblend.generate("cylinder", radius=1.5, height=4.0, n_around=192, n_along=96)
    blade = libblend.generate("blade", n_around=192, n_span=96)
    top = int(np.argmax(cylinder.V[:, 0] - np.abs(cylinder.V[:, 2] - 2.0)))  # (1.5, 0, 2)
    yield "bumps on a cylinder (R 1.5)", placed_over(bumps.mesh, cylinder, top, 1.4), cylinder
    # A point on the blade's suction side, halfway along the span.
    mid = 48 * 192 + 60
    yield "cages on a blade", placed_over(cages.mesh, blade, mid, 0.5), blade


def real_cases(data):
    beast_file, homer_file = data / "beast.obj", data / "homer.obj"
    if not beast_file.is_file() or not homer_file.is_file():
        print(f"note: {data} has no beast.obj / homer.obj: real cases skipped", file=sys.stderr)
        return
    beast = libblend.read_mesh(beast_file)
    radius = 0.05 * libblend.bounding_box_diagonal(beast)
    relief = libblend.cut_disk(beast, libblend.relief_center(beast, radius), radius)
    cylinder = libblend.generate("cylinder", radius=1.5, height=4.0, n_around=192, n_along=96)
    top = int(np.argmax(cylinder.V[:, 0] - np.abs(cylinder.V[:, 2] - 2.0)))
    yield "beast relief on a cylinder", placed_over(relief, cylinder, top, 1.0), cylinder
    homer = libblend.read_mesh(homer_file)
    bump = libblend.generate("bump", count=1, sigma=0.1, patch={"resolution": 65})
    size = 0.15 * libblend.bounding_box_diagonal(homer)
    vertex = libblend.sample_vertices(homer, 1, seed=4)[0]
    yield "a bump on homer", placed_over(bump.mesh, homer, vertex, size), homer


def compare(cases, methods):
    rows = []
    for name, patch, base in cases:
        try:
            prepared = libblend.prepare_transfer(patch, base)
        except libblend.Error as e:
            print(f"{name}: not transferred ({type(e).__name__}: {e})", file=sys.stderr)
            continue
        for method in methods:
            t0 = time.perf_counter()
            result = libblend.reconstruct(prepared, method)
            seconds = time.perf_counter() - t0
            m = libblend.measure_distortion(patch, result, base)
            rows.append({
                "case": name,
                "method": method,
                "shape_rms": m["shape_rms"],
                "tilt_change_max": m["tilt_change_max_deg"],  # None where no feature has an axis
                "rigid_residual_max": m["rigid_residual_max"],
                "seconds": seconds,
            })
    return rows


def print_table(rows):
    header = (f"{'case':30} {'method':17} {'shape rms':>10} {'tilt max':>9} {'rigid max':>10} "
              f"{'seconds':>8}")
    print(header)
    print("-" * len(header))
    for r in rows:
        tilt = "-" if r["tilt_change_max"] is None else f"{r['tilt_change_max']:.2f}°"
        print(f"{r['case']:30} {r['method']:17} {r['shape_rms']:10.4f} {tilt:>9} "
              f"{r['rigid_residual_max']:10.4f} {r['seconds']:8.3f}")


def plot(rows, methods, out):
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    width = 0.8 / len(methods)
    x = np.arange(len(cases))
    for k, method in enumerate(methods):
        by_case = {r["case"]: r for r in rows if r["method"] == method}
        shape = [by_case[c]["shape_rms"] if c in by_case else math.nan for c in cases]
        tilt = [by_case[c]["tilt_change_max"] if c in by_case and by_case[c]["tilt_change_max"]
                is not None else math.nan for c in cases]
        axes[0].bar(x + (k - (len(methods) - 1) / 2) * width, shape, width, label=method)
        axes[1].bar(x + (k - (len(methods) - 1) / 2) * width, tilt, width, label=method)
    for ax in axes:
        ax.set_yscale("log")
    axes[0].set_ylabel("shape error, RMS (fraction of feature height)")
    axes[1].set_ylabel("tilt change, max over features (degrees)")
    for i, c in enumerate(cases):  # relief without an upright feature has no tilt
        if all(r["tilt_change_max"] is None for r in rows if r["case"] == c):
            axes[1].text(i, 1.0, "no feature\nwith an axis", ha="center", va="center",
                         fontsize=9, color="0.4")
    for ax, title in zip(axes, ["Shape error per method", "Feature tilt per method"]):
        ax.set_xticks(x, cases, rotation=15, ha="right")
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[1].legend(title="method")
    fig.suptitle("libblend reconstruction methods (lower is better)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main():
    root = pathlib.Path(__file__).resolve().parents[2]
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=pathlib.Path,
                        default=pathlib.Path(os.environ.get("BLEND_DATA", root.parent / "shared" / "data")),
                        help="folder of the real meshes (beast.obj, homer.obj)")
    parser.add_argument("--out", default="compare-methods.png", help="figure (PNG)")
    parser.add_argument("--methods", nargs="+", default=libblend.list_methods(),
                        help="methods to compare (default: every registered one)")
    args = parser.parse_args()
    rows = compare([*generated_cases(), *real_cases(args.data)], args.methods)
    print_table(rows)
    plot(rows, args.methods, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
