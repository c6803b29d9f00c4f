"""The HTML reports in a real browser: headless Chromium loads each page,
runs its scripts without an error, draws the meshes, redraws when a layer is
toggled, and shows the JSON report's numbers.

Run by ctest (report_browser) with BLEND_CLI at the blend program; skips
with a message where Chromium is absent (scripts/setup.sh installs it).
"""
import html.parser
import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (scripts/setup.sh installs it)")
WINDOW = (1200, 700)
SIDE = 340  # the page's side panel; the views fill the rest


def blend(*args):
    exe = os.environ.get("BLEND_CLI", str(pathlib.Path(__file__).resolve().parents[2] / "build/experiments/blend"))
    r = subprocess.run([exe, "-q", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def chromium(tmp, url, *mode):
    r = subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                        "--enable-unsafe-swiftshader", f"--user-data-dir={tmp / 'profile'}",
                        f"--window-size={WINDOW[0]},{WINDOW[1]}", "--virtual-time-budget=15000",
                        *mode, url], capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


class Dom(html.parser.HTMLParser):
    """The attributes the tests read from the page after its scripts ran."""

    def __init__(self):
        super().__init__()
        self.body, self.cells, self.errors, self._in_errors = {}, [], "", False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "body":
            self.body = a
        if tag == "td" and "data-pointer" in a:
            self.cells.append(a)
        self._in_errors = tag == "pre" and a.get("id") == "blend-errors"

    def handle_data(self, data):
        if self._in_errors:
            self.errors += data

    def handle_endtag(self, tag):
        self._in_errors = False


def loaded(tmp, page):
    dom = Dom()
    dom.feed(chromium(tmp, page.as_uri(), "--dump-dom"))
    return dom


def screenshot(tmp, page, name, fragment=""):
    import matplotlib.image

    out = tmp / f"{name}.png"
    chromium(tmp, page.as_uri() + fragment, f"--screenshot={out}")
    return (matplotlib.image.imread(out)[..., :3] * 255).round().astype(np.uint8)


def resolve(report, pointer):
    value = report
    for part in pointer.lstrip("/").split("/"):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pages")
    blend("demo", "-o", tmp / "demo", "--no-scratch")
    patch, base = tmp / "demo" / "patch.ply", tmp / "demo" / "base.ply"
    blend("transfer", "--patch", patch, "--base", base, "-o", tmp / "out.ply",
          "--report", tmp / "transfer.json", "--html", tmp / "transfer.html")
    blend("compare", "--patch", patch, "--base", base, "--json", tmp / "compare.json",
          "--html", tmp / "compare.html")
    blend("view", patch, base, "--html", tmp / "view.html")
    return tmp


@pytest.mark.parametrize("name, report, layer", [
    ("transfer", "transfer.json", "result"),
    ("compare", "compare.json", "result-0"),
    ("demo/index", None, "result"),
    ("view", None, "mesh-1"),  # the base: the larger of the two meshes
])
def test_page_loads_draws_and_toggles(pages, tmp_path, name, report, layer):
    page = pages / f"{name}.html"
    dom = loaded(tmp_path, page)
    assert dom.body.get("data-ready") == "1", "the page's script did not finish"
    assert dom.body.get("data-errors", "0") == "0" and dom.errors == "", dom.errors
    shot = screenshot(tmp_path, page, "default")
    views = shot[:, SIDE + 10:]
    background = np.all(views == 255, axis=-1)
    assert background.mean() < 0.97, "the views are blank"
    assert len(np.unique(views.reshape(-1, 3), axis=0)) > 50, "no shaded mesh in the views"
    hidden = screenshot(tmp_path, page, "hidden", f"#hide={layer}")
    changed = np.any(hidden[:, SIDE + 10:] != views, axis=-1).mean()
    assert changed > 0.005, f"hiding layer {layer} changed {changed:.4%} of the pixels"
    if report:
        data = json.loads((pages / report).read_text())
        # The cells show real numbers, not only the "-" of missing values.
        assert sum(json.loads(c["data-value"]) is not None for c in dom.cells) >= 6
        for cell in dom.cells:
            shown = json.loads(cell["data-value"])
            try:
                expected = resolve(data, cell["data-pointer"])
            except (KeyError, IndexError):
                expected = None
            assert shown == expected, cell["data-pointer"]


def test_a_million_vertex_mesh_gives_a_page_under_the_cap(pages, tmp_path):
    big = tmp_path / "big.ply"
    blend("generate", "noise", "-r", 1000, "-o", big)  # 1,000,000 vertices, 1,996,002 triangles
    page = tmp_path / "big.html"
    blend("view", big, "--html", page)
    size = page.stat().st_size
    assert size < 32 * 2**20, f"{size} bytes"
    dom = loaded(tmp_path, page)
    assert dom.body.get("data-ready") == "1" and dom.errors == "", dom.errors
    text = page.read_text()
    assert "preview: " in text and "of 1996002 triangles" in text


def test_a_missing_three_js_is_a_file_error_and_writes_no_page(pages, tmp_path):
    exe = os.environ.get("BLEND_CLI", str(pathlib.Path(__file__).resolve().parents[2] / "build/experiments/blend"))
    page = tmp_path / "none.html"
    r = subprocess.run([exe, "-q", "view", pages / "demo" / "patch.ply", "--html", page],
                       capture_output=True, text=True,
                       env=dict(os.environ, BLEND_THREE_DIR=str(tmp_path / "no-three")))
    assert r.returncode == 5 and "libjs-three" in r.stderr
    assert not page.exists()
