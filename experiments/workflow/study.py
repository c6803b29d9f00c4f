"""A study file (YAML, docs/studies.md): validation and expansion into cases.

load_study(config, root) checks every key of the study (unknown keys, types,
names, references between sections, keys that would have no effect, option
and method names against the blend program's own validation) and raises
StudyError naming the key at fault
before any job runs; it returns a Study whose `cases` list is the product
bases x patches x placements (x positions) x option combinations x methods,
in that order, with a stable id per case.
"""

import hashlib
import itertools
import json
import os
import re
import subprocess
import tempfile

# The columns of `blend figures`' results table (experiments/figures_table.cpp),
# in its order: a study's results.csv starts with exactly these.
TABLE_COLUMNS = [
    "base", "patch", "method", "split", "status", "patch_vertices", "base_vertices",
    "feature_vertices", "feature_components", "tilt_change_max_deg", "tilt_change_mean_deg",
    "shape_rms", "shape_max", "rigid_residual_max", "rigid_residual_mean", "edge_ratio_p05",
    "edge_ratio_p95", "area_ratio_p05", "area_ratio_p95", "support_flipped_faces",
    "arap_energy_per_area", "base_distance_rms_rel", "base_distance_max_rel", "flipped_faces",
    "iterations", "converged", "height_error_max", "height_error_mean"]

# Numeric columns a study may name under `metrics` (Markdown and plots).
METRICS = TABLE_COLUMNS[5:]
DEFAULT_METRICS = ["tilt_change_max_deg", "shape_rms", "rigid_residual_max",
                   "base_distance_max_rel", "flipped_faces"]

# Readable names of the metrics, with their units (docs/metrics.md): the
# headers of results.md and the y axes of the plots.
METRIC_LABELS = {
    "patch_vertices": "patch vertices", "base_vertices": "base vertices",
    "feature_vertices": "feature vertices", "feature_components": "features",
    "tilt_change_max_deg": "tilt change, max (°)", "tilt_change_mean_deg": "tilt change, mean (°)",
    "shape_rms": "shape error, RMS (× feature height)",
    "shape_max": "shape error, max (× feature height)",
    "rigid_residual_max": "rigid residual, max (× feature diameter)",
    "rigid_residual_mean": "rigid residual, mean (× feature diameter)",
    "edge_ratio_p05": "edge length ratio (after / before), 5th percentile", "edge_ratio_p95":
    "edge length ratio (after / before), 95th percentile",
    "area_ratio_p05": "face area ratio (after / before), 5th percentile",
    "area_ratio_p95": "face area ratio (after / before), 95th percentile",
    "support_flipped_faces": "flipped support faces", "arap_energy_per_area": "ARAP energy / area",
    "base_distance_rms_rel": "distance to base, RMS (× result diagonal)",
    "base_distance_max_rel": "distance to base, max (× result diagonal)",
    "flipped_faces": "flipped faces", "iterations": "iterations", "converged": "converged",
    "height_error_max": "height error, max (× feature amplitude)",
    "height_error_mean": "height error, mean (× feature amplitude)"}

# `blend figures`' scenes: names of its patches and bases.
SCENE_PATCHES = ["bumps", "scratches", "cages", "noise"]
SCENE_BASES = ["plane", "cylinder", "blade", "fandisk"]
SCENE_METHODS = ["arap", "biharmonic", "lattice"]
# Scene bases that `blend figures` reads from its data directory (the
# study's data_root); without the file their rows are "skipped: ...".
SCENE_DATA = {"fandisk": "fandisk.obj"}

# The stages of a transfer whose seconds (its report's "seconds") add up to
# its total, in pipeline order.
STAGES = ["validate", "segment", "thin_plate", "fit", "reconstruct"]

PATCH_KINDS = ["bump", "scratch", "cage", "noise"]
BASE_KINDS = ["blade", "cylinder", "sphere", "plane"]
# `blend generate` flags a study may set (key: flag without the dashes).
GENERATE_KEYS = {
    "resolution": int, "seed": int, "size": float, "shape": str, "support": str,
    "support_radius": float, "count": int, "amplitude": float, "feature_size": float,
    "naca": str, "chord": float, "span": float, "twist": float, "taper": float,
    "radius": float, "height": float, "capped": bool, "subdivisions": int}

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class StudyError(ValueError):
    """A malformed study: the message starts with the key at fault."""

    def __init__(self, key, message):
        super().__init__(f"study key '{key}': {message}")
        self.key = key


def _type_name(t):
    return {int: "an integer", float: "a number", str: "a string", bool: "true or false",
            list: "a list", dict: "a mapping"}[t]


def _check_type(key, value, t):
    ok = isinstance(value, t) and not (t in (int, float) and isinstance(value, bool))
    if t is float and isinstance(value, int) and not isinstance(value, bool):
        ok = True
    if not ok:
        raise StudyError(key, f"expects {_type_name(t)}, got {value!r}")
    return value


def _check_keys(key, mapping, allowed, required=()):
    """Unknown and missing keys of a mapping; key "" is the study's top level."""
    _check_type(key or "study file", mapping, dict)
    for k in mapping:
        if k not in allowed:
            raise StudyError(f"{key}.{k}" if key else str(k),
                             "unknown key (known here: " + ", ".join(allowed) + ")")
    for k in required:
        if k not in mapping:
            raise StudyError(f"{key}.{k}" if key else k, "is required")


def _get(key, mapping, name, t, default):
    """mapping[name] checked to be of type t, or the default; key "" is the
    study's top level."""
    if name not in mapping:
        return default
    return _check_type(f"{key}.{name}" if key else name, mapping[name], t)


def _positive(key, value, allow_zero=False):
    if value < 0 or (value == 0 and not allow_zero):
        raise StudyError(key, f"must be {'non-negative' if allow_zero else 'positive'}, got {value}")
    return value


class Study:
    """A validated study: its settings, inputs and expanded cases."""

    def __init__(self):
        self.name = ""
        self.out = ""
        self.data_root = ""
        self.blend = ""
        self.scene_quick = False
        self.patches = {}     # name -> input entry (dict with "how")
        self.bases = {}
        self.placements = []  # list of dicts
        self.methods = []
        self.grid = {}        # dotted option -> list of values
        self.fixed = {}       # dotted option -> value
        self.metrics = []
        self.resources = {}
        self.cases = []       # list of dicts, in table order
        self.warnings = []    # lines to print before the jobs run


def _input_entry(key, e, role, data_root):
    """One patch or base: generate, file, disk or scene."""
    kinds = PATCH_KINDS if role == "patches" else BASE_KINDS
    _check_keys(key, e, ["name", "generate", "file", "disk", "scene", "repair"], ["name"])
    name = _check_type(f"{key}.name", e["name"], str)
    if not NAME.match(name):
        raise StudyError(f"{key}.name", f"'{name}' may hold letters, digits, '_', '.' and '-' "
                                        "only (it names files)")
    hows = [h for h in ("generate", "file", "disk", "scene") if h in e]
    if len(hows) != 1:
        raise StudyError(key, "needs exactly one of generate, file, disk or scene, got "
                              + (", ".join(hows) or "none"))
    how = hows[0]
    if "repair" in e and how not in ("file", "disk"):
        raise StudyError(f"{key}.repair", f"has no effect on a {how} entry (it repairs the mesh "
                                          "file of a file or disk entry)")
    entry = {"name": name, "how": how, "repair": _get(key, e, "repair", bool, False)}
    if how == "generate":
        g = e["generate"]
        _check_keys(f"{key}.generate", g, ["kind"] + list(GENERATE_KEYS), ["kind"])
        kind = _check_type(f"{key}.generate.kind", g["kind"], str)
        if kind not in kinds:
            raise StudyError(f"{key}.generate.kind", f"'{kind}' is no {role[:-1]} kind ("
                             + ", ".join(kinds) + ")")
        params = {}
        for k, v in g.items():
            if k != "kind":
                params[k] = _check_type(f"{key}.generate.{k}", v, GENERATE_KEYS[k])
        entry.update(kind=kind, params=params)
    elif how == "file":
        entry["file"] = _resolve_file(f"{key}.file", e["file"], data_root)
    elif how == "disk":
        d = e["disk"]
        if isinstance(d, dict) and "repair" in d:
            raise StudyError(f"{key}.disk.repair", "belongs beside disk, on the entry "
                                                   "(repair: true next to name and disk)")
        _check_keys(f"{key}.disk", d, ["file", "center", "rings", "radius", "seed"], ["file"])
        entry["file"] = _resolve_file(f"{key}.disk.file", d["file"], data_root)
        center = d.get("center", "relief")
        if isinstance(center, bool) or not (isinstance(center, int) or center in ("relief", "interior")):
            raise StudyError(f"{key}.disk.center", f"expects relief, interior or a vertex index, "
                                                   f"got {center!r}")
        if isinstance(center, int):
            _positive(f"{key}.disk.center", center, allow_zero=True)
        has_rings, has_radius = "rings" in d, "radius" in d
        if has_rings == has_radius:
            raise StudyError(f"{key}.disk", "needs exactly one of rings (a ring count) or radius "
                                            "(a fraction of the source's diagonal)")
        entry.update(center=center, seed=_get(f"{key}.disk", d, "seed", int, 1))
        if has_rings:
            entry["rings"] = _positive(f"{key}.disk.rings", _check_type(f"{key}.disk.rings",
                                                                         d["rings"], int))
        else:
            entry["radius"] = _positive(f"{key}.disk.radius", _check_type(f"{key}.disk.radius",
                                                                           d["radius"], float))
    else:
        scene = _check_type(f"{key}.scene", e["scene"], str)
        names = SCENE_PATCHES if role == "patches" else SCENE_BASES
        if scene not in names:
            raise StudyError(f"{key}.scene", f"'{scene}' is no scene of blend figures ("
                             + ", ".join(names) + ")")
        entry["scene"] = scene
    return entry


def _resolve_file(key, value, data_root):
    path = _check_type(key, value, str)
    full = path if os.path.isabs(path) else os.path.join(data_root, path)
    if not os.path.isfile(full):
        raise StudyError(key, f"no file {full} (paths are relative to data_root, here "
                              f"{data_root})")
    return os.path.abspath(full)


def _placement(key, p, patches, bases, study_dir):
    _check_keys(key, p, ["name", "as_is", "refs", "random", "vertex", "patches", "bases"],
                ["name"])
    name = _check_type(f"{key}.name", p["name"], str)
    if not NAME.match(name):
        raise StudyError(f"{key}.name", f"'{name}' may hold letters, digits, '_', '.' and '-' only")
    hows = [h for h in ("as_is", "refs", "random", "vertex") if h in p]
    if len(hows) != 1:
        raise StudyError(key, "needs exactly one of as_is, refs, random or vertex, got "
                              + (", ".join(hows) or "none"))
    out = {"name": name, "how": hows[0]}
    for which, known in (("patches", patches), ("bases", bases)):
        names = _check_type(f"{key}.{which}", p.get(which, list(known)), list)
        for n in names:
            if n not in known:
                raise StudyError(f"{key}.{which}", f"'{n}' names no entry of {which}")
        out[which] = names
    if out["how"] == "as_is":
        _check_type(f"{key}.as_is", p["as_is"], bool)
    elif out["how"] == "refs":
        path = _check_type(f"{key}.refs", p["refs"], str)
        full = path if os.path.isabs(path) else os.path.join(study_dir, path)
        if not os.path.isfile(full):
            raise StudyError(f"{key}.refs", f"no file {full} (relative to the study file)")
        out["refs"] = os.path.abspath(full)
    else:
        h = out["how"]
        r = p[h]
        allowed = (["positions", "seed", "size", "lift"] if h == "random"
                   else ["vertex", "size", "lift"])
        _check_keys(f"{key}.{h}", r, allowed, ["positions"] if h == "random" else ["vertex"])
        out["size"] = _positive(f"{key}.{h}.size", _get(f"{key}.{h}", r, "size", float, 0.2))
        out["lift"] = _get(f"{key}.{h}", r, "lift", float, 0.02)
        if h == "random":
            out["positions"] = _positive(f"{key}.random.positions",
                                         _check_type(f"{key}.random.positions", r["positions"], int))
            out["seed"] = _get(f"{key}.random", r, "seed", int, 1)
        else:
            out["vertex"] = _positive(f"{key}.vertex.vertex",
                                      _check_type(f"{key}.vertex.vertex", r["vertex"], int), True)
    return out


def _slug(value):
    text = json.dumps(value, sort_keys=True) if not isinstance(value, str) else value
    return re.sub(r"[^A-Za-z0-9_.-]", "_", text)


def _option_slug(combo):
    if not combo:
        return "defaults"
    parts = [f"{k.split('.')[-1]}={_slug(v)}" for k, v in combo.items()]
    text = ",".join(parts)
    if len(text) > 60:  # keep file names short and still unique
        text = text[:48] + "~" + hashlib.sha256(text.encode()).hexdigest()[:8]
    return text


def option_patch(options):
    """Dotted options {"a.b": v} as a nested JSON merge patch."""
    patch = {}
    for dotted, v in options.items():
        node = patch
        parts = dotted.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = v
    return patch


def _option_error(blend, tmp, combo):
    """None when `blend transfer --options` accepts the options, else its
    error message. The inputs do not exist: the program validates every
    option before it reads a file, so exit 5 (file error) means the options
    are valid and exit 3 names the bad option."""
    opts = os.path.join(tmp, "options.json")
    with open(opts, "w") as f:
        f.write(json.dumps(option_patch(combo), sort_keys=True))
    missing = os.path.join(tmp, "missing.ply")
    r = subprocess.run([blend, "--quiet", "transfer", "--patch", missing, "--base", missing,
                        "--out", os.path.join(tmp, "out.ply"), "--options", opts],
                       capture_output=True, text=True)
    if r.returncode == 5:
        return None
    return (r.stderr.strip().splitlines() or ["exit code " + str(r.returncode)])[-1]


def check_methods(blend, methods):
    """Each method as reconstruct.method through the blend program's option
    validation (registered methods only). Raises StudyError naming
    methods[i] for the first unknown one."""
    with tempfile.TemporaryDirectory(prefix="blend-study-") as tmp:
        for i, method in enumerate(methods):
            message = _option_error(blend, tmp, {"reconstruct.method": method})
            if message is not None:
                raise StudyError(f"methods[{i}]", message.replace("blend: ", ""))


def check_options(blend, combos):
    """Each option combination through the blend program's option validation
    (_option_error). Raises StudyError for the first bad one."""
    seen = set()
    with tempfile.TemporaryDirectory(prefix="blend-study-") as tmp:
        for key, combo in combos:
            text = json.dumps(option_patch(combo), sort_keys=True)
            if text in seen:
                continue
            seen.add(text)
            message = _option_error(blend, tmp, combo)
            if message is None:
                continue
            m = re.search(r"option ([A-Za-z0-9_.]+)|\(([a-z_0-9.]+)\)", message)
            bad = (m.group(1) or m.group(2)) if m else ""
            where = next((k for k in combo if bad and (k == bad or k.startswith(bad + ".")
                                                        or bad.startswith(k))), None)
            raise StudyError(f"{key}.{where}" if where else key, message.replace("blend: ", ""))


def load_study(config, root, study_dir=None, blend=None, check=True):
    """Validates a study (the parsed YAML mapping) and expands its cases.

    root: the repository root (defaults for data_root and the blend program).
    study_dir: directory that relative `refs` paths start from (default root).
    check: also validate the transfer options with the blend program."""
    s = Study()
    top = ["study", "out", "data_root", "blend", "scenes", "patches", "bases", "placements",
           "methods", "options", "set", "metrics", "resources"]
    if not isinstance(config, dict) or not config:
        raise StudyError("study file", "is empty or not a mapping")
    _check_keys("", config, top, ["study", "patches", "bases", "methods"])
    s.name = _check_type("study", config["study"], str)
    if not NAME.match(s.name):
        raise StudyError("study", f"'{s.name}' may hold letters, digits, '_', '.' and '-' only")
    s.out = _get("", config, "out", str, "") or os.path.join("out", "studies", s.name)
    default_data = os.environ.get("BLEND_DATA") or os.path.join(root, "..", "shared", "data")
    s.data_root = os.path.abspath(os.path.expandvars(_get("", config, "data_root", str,
                                                          default_data)))
    s.blend = os.path.abspath(blend or _get("", config, "blend", str, "") or
                              os.environ.get("BLEND") or
                              os.path.join(root, "build", "experiments", "blend"))
    scenes = config.get("scenes", {})
    _check_keys("scenes", scenes, ["quick"])
    s.scene_quick = _get("scenes", scenes, "quick", bool, False)
    study_dir = study_dir or root

    for role, target in (("patches", s.patches), ("bases", s.bases)):
        entries = _check_type(role, config[role], list)
        if not entries:
            raise StudyError(role, "needs at least one entry")
        for i, e in enumerate(entries):
            entry = _input_entry(f"{role}[{i}]", e, role, s.data_root)
            if entry["name"] in target:
                raise StudyError(f"{role}[{i}].name", f"'{entry['name']}' is used twice")
            target[entry["name"]] = entry

    placements = _check_type("placements", config.get("placements", [{"name": "as-is",
                                                                      "as_is": True}]), list)
    if not placements:
        raise StudyError("placements", "needs at least one entry (or leave it out: as_is)")
    names = set()
    for i, p in enumerate(placements):
        pl = _placement(f"placements[{i}]", p, s.patches, s.bases, study_dir)
        if pl["name"] in names:
            raise StudyError(f"placements[{i}].name", f"'{pl['name']}' is used twice")
        names.add(pl["name"])
        s.placements.append(pl)

    s.methods = _check_type("methods", config["methods"], list)
    if not s.methods:
        raise StudyError("methods", "needs at least one method")
    for i, m in enumerate(s.methods):
        if not isinstance(m, str) or not NAME.match(m):
            raise StudyError(f"methods[{i}]", f"expects a method name, got {m!r}")

    grid = config.get("options", {}) or {}
    _check_type("options", grid, dict)
    for k, values in grid.items():
        if not isinstance(k, str) or not re.match(r"^[a-z_]+(\.[a-z_0-9]+)*$", k):
            raise StudyError(f"options.{k}", "expects a dotted transfer option name, e.g. "
                                             "segment.threshold")
        if k == "reconstruct.method":
            raise StudyError(f"options.{k}", "list the methods under 'methods'")
        if not isinstance(values, list) or not values:
            raise StudyError(f"options.{k}", f"expects a non-empty list of values, got {values!r}")
        s.grid[k] = values
    fixed = config.get("set", {}) or {}
    _check_type("set", fixed, dict)
    for k in fixed:
        if k in s.grid:
            raise StudyError(f"set.{k}", "is also in options (give it in one place)")
        if k == "reconstruct.method":
            raise StudyError(f"set.{k}", "list the methods under 'methods'")
    s.fixed = dict(fixed)

    s.metrics = _check_type("metrics", config.get("metrics", DEFAULT_METRICS), list)
    for i, m in enumerate(s.metrics):
        if m not in METRICS:
            raise StudyError(f"metrics[{i}]", f"'{m}' is no column of the results table (known: "
                             + ", ".join(METRICS) + ")")
    res = config.get("resources", {}) or {}
    _check_keys("resources", res, ["threads", "mem_mb", "mem_mb_per_kvertex", "runtime",
                                   "timeout_s"])
    s.resources = {"threads": _positive("resources.threads",
                                        _get("resources", res, "threads", int, 1)),
                   "mem_mb": _positive("resources.mem_mb",
                                       _get("resources", res, "mem_mb", int, 500)),
                   "mem_mb_per_kvertex": _positive("resources.mem_mb_per_kvertex",
                                                   _get("resources", res, "mem_mb_per_kvertex",
                                                        float, 4.0)),
                   "runtime": _positive("resources.runtime",
                                        _get("resources", res, "runtime", int, 30))}
    if "timeout_s" in res:
        s.resources["timeout_s"] = _positive("resources.timeout_s",
                                             _get("resources", res, "timeout_s", float, 0.0))

    _check_scenes(s)
    combos = [dict(zip(s.grid, values)) for values in itertools.product(*s.grid.values())]
    if check:
        if not os.access(s.blend, os.X_OK):
            raise StudyError("blend", f"no blend program at {s.blend} (build it, or set "
                                      "'blend:' in the study or $BLEND)")
        check_methods(s.blend, s.methods)
        check_options(s.blend, [("set", s.fixed)] +
                      [("options", {**s.fixed, **c}) for c in combos])
    _expand(s, combos)
    for base in s.bases.values():
        path = scene_data_file(s, base)
        if path and not os.path.isfile(path):
            n = sum(c["base"] == base["name"] for c in s.cases)
            s.warnings.append(f"study {s.name}: no {path}: scene {base['scene']}'s cases ({n}) "
                              f"are rows 'skipped: {SCENE_DATA[base['scene']]} not found' (set "
                              "data_root or $BLEND_DATA)")
    return s


def scene_data_file(study, entry):
    """The data file `blend figures` reads for a scene base, or None."""
    if entry["how"] != "scene" or entry["scene"] not in SCENE_DATA:
        return None
    return os.path.join(study.data_root, SCENE_DATA[entry["scene"]])


def job_timeout(runtime_minutes):
    """Seconds a job's blend command may run: 90% of the job's runtime
    (minutes), which leaves the rest of the scheduler's time limit for
    writing the job's record."""
    return 0.9 * 60.0 * float(runtime_minutes)


def case_timeout(resources, runtime_minutes):
    """Seconds a case's blend command may run: the study's
    resources.timeout_s, else job_timeout."""
    if resources.get("timeout_s"):
        return float(resources["timeout_s"])
    return job_timeout(runtime_minutes)


def _check_scenes(s):
    """Scene cases run `blend figures`' own table rows: only with scene
    bases, as_is placement, its methods and the split option."""
    scene_patches = [p for p in s.patches.values() if p["how"] == "scene"]
    scene_bases = [b for b in s.bases.values() if b["how"] == "scene"]
    if not scene_patches and not scene_bases:
        return
    if len(scene_patches) != len(s.patches) or len(scene_bases) != len(s.bases):
        raise StudyError("patches" if len(scene_patches) != len(s.patches) else "bases",
                         "scene entries (blend figures' scenes) cannot be mixed with others")
    for i, p in enumerate(s.placements):
        if p["how"] != "as_is":
            raise StudyError(f"placements[{i}]", "scene cases are placed by blend figures: "
                                                 "as_is only")
    for i, m in enumerate(s.methods):
        if m not in SCENE_METHODS:
            raise StudyError(f"methods[{i}]", f"scene cases support {', '.join(SCENE_METHODS)}")
    for k, values in s.grid.items():
        if k != "segment.split" or any(v not in ("whole", "paper") for v in values):
            raise StudyError(f"options.{k}", "scene cases take segment.split: [whole, paper] "
                                             "only (blend figures' two splits)")
    if s.fixed:
        raise StudyError("set", "scene cases take no fixed options")


def _expand(s, combos):
    for base in s.bases.values():
        for patch in s.patches.values():
            for pl in s.placements:
                if patch["name"] not in pl["patches"] or base["name"] not in pl["bases"]:
                    continue
                positions = range(pl["positions"]) if pl["how"] == "random" else [None]
                for pos in positions:
                    where = pl["name"] + ("" if pos is None else f"-{pos}")
                    for combo in combos:
                        for method in s.methods:
                            options = {**s.fixed, **combo}
                            cid = "__".join([base["name"], patch["name"], where, method,
                                             _option_slug(combo)])
                            s.cases.append({
                                "id": cid, "base": base["name"], "patch": patch["name"],
                                "placement": pl["name"], "position": pos, "method": method,
                                "grid": combo, "options": options,
                                "scene": base["how"] == "scene"})
    ids = [c["id"] for c in s.cases]
    if len(set(ids)) != len(ids):
        raise StudyError("options", "two option combinations give the same case name")
    if not s.cases:
        raise StudyError("placements", "no case: every placement leaves out every patch/base pair")


def placement_of(study, case):
    return next(p for p in study.placements if p["name"] == case["placement"])


def option_columns(study):
    """The grid options that get their own column: every grid key except
    segment.split, which is the table's split column."""
    return [k for k in study.grid if k != "segment.split"]


def generated_vertices(kind, params):
    """Vertex count of `blend generate KIND` with these flags: the
    generators' meshing (libblend/synth/synth.h) under the program's
    defaults and flag mapping (experiments/synth_cli.cpp)."""
    r = params.get("resolution")
    if kind in PATCH_KINDS:
        r = r or 65
        if params.get("shape", "square") == "disk":
            k = r // 2  # concentric rings of 6k vertices around a centre
            return 1 + 3 * k * (k + 1)
        return r * r
    if kind == "plane":
        return (r or 33) ** 2
    if kind == "sphere":
        s = params.get("subdivisions", 3)
        return 10 * 4 ** s + 2
    if kind == "cylinder":
        around, along = (r, max(2, r // 2)) if r else (64, 32)
        return around * along + (2 if params.get("capped") else 0)
    if kind == "blade":
        return (2 * ((r + 1) // 2)) * max(2, r // 2) if r else 96 * 48
    raise ValueError(f"unknown kind {kind}")


def estimate_vertices(entry):
    """Vertex count of an input before it is made, for memory estimates: the
    generator's count, the file's, or a scene's (20000, about the largest)."""
    how = entry["how"]
    if how == "scene":
        return 20000
    if how == "generate":
        return generated_vertices(entry["kind"], entry["params"])
    return count_vertices(entry["file"])


def count_vertices(path):
    """Vertex count from a mesh file (PLY header, OFF counts, OBJ 'v' lines);
    0 when the format is not one of those."""
    ext = os.path.splitext(path)[1].lower()
    with open(path, "rb") as f:
        if ext == ".ply":
            for line in f:
                if line.startswith(b"element vertex"):
                    return int(line.split()[2])
                if line.strip() == b"end_header":
                    break
        elif ext == ".off":
            for line in f:
                parts = line.split(b"#")[0].split()
                if parts and parts[0] not in (b"OFF",):
                    return int(parts[0])
        elif ext == ".obj":
            return sum(1 for line in f if line.startswith(b"v "))
    return 0


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_atomic(path, text):
    """Writes text to path through a temporary file and a rename."""
    d = os.path.dirname(path) or "."
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=os.path.basename(path))
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
