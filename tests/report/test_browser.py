"""Open written reports in a real headless Chromium: every image decodes, the viewer draws
(WebGL or its canvas-2D fallback), reacts to drag / wheel / selector, no script or console error.

The page checks itself (``check.js``) and writes the result into ``#report-status``; Chromium's
``--dump-dom`` gives the DOM after the load event, ``--screenshot`` a PNG of the first screen.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from grainshape import TriangleMesh
from grainshape import plot as gp
from grainshape.report import ReportFigure, Section, Table, write_report

pytestmark = pytest.mark.browser

_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync",
          "--virtual-time-budget=5000", "--hide-scrollbars"]
_SHARED_STONES = Path("/work/shared/data/stones-epfl-132")


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("no Chromium binary (chromium, chromium-browser, google-chrome) on PATH")


def _run(args: list[str], tmp_path: Path) -> str:
    profile = tmp_path / f"profile-{len(list(tmp_path.glob('profile-*')))}"
    cmd = [_chromium(), *_FLAGS, f"--user-data-dir={profile}", *args]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


class _Status(HTMLParser):
    def __init__(self):
        super().__init__()
        self.attrs, self.text, self._inside = None, "", False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id") == "report-status":
            self.attrs, self._inside = a, True

    def handle_endtag(self, tag):
        self._inside = False

    def handle_data(self, data):
        if self._inside:
            self.text += data


def _status(dom: str) -> tuple[dict, str]:
    parser = _Status()
    parser.feed(dom)
    assert parser.attrs is not None, "no #report-status element in the dumped DOM"
    return parser.attrs, parser.text


def _grains():
    try:
        from grainshape.datasets import stones

        real = list(stones())[:3]
    except (ImportError, AttributeError):
        real = []
    if not real and _SHARED_STONES.is_dir():
        import trimesh

        for p in sorted(_SHARED_STONES.glob("stone_*.obj"))[:3]:
            t = trimesh.load(p, process=False)
            real.append(TriangleMesh(t.vertices, t.faces, name=p.stem, unit="cm"))
    if not real:
        import trimesh

        s = trimesh.creation.icosphere(subdivisions=3)
        real = [TriangleMesh(s.vertices * np.array(a), s.faces, name=f"ellipsoid {i}")
                for i, a in enumerate([(3, 2, 1), (2, 2, 1), (3, 1, 1)])]
    generated = [m.transformed(np.diag([1.0, -1.0, 1.0]), name=f"mirror of {m.name}")
                 for m in real[:2]]
    return {"real": real, "generated": generated}


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    rng = np.random.default_rng(3)
    e = np.cumsum(0.6 ** np.arange(15))
    e /= e[-1]
    c = rng.normal(size=(40, 8))
    sections = [
        Section("POD", "Energy and coefficients.",
                [ReportFigure(gp.energy_figure(e, 1 - e)[0], "energy (PNG)"),
                 ReportFigure(gp.coefficient_cdf_figure(c[:, 0])[0], "CDF (SVG)", fmt="svg")],
                [Table(["k", "energy"], [[1, e[0]], [2, e[1]]], caption="energy")]),
        Section("Coefficients", figures=[gp.coefficient_histograms_figure(c, n=4)[0]]),
    ]
    out = tmp_path_factory.mktemp("report") / "report.html"
    return write_report(out, title="Browser check", sections=sections, settings={"seed": 3},
                        version="0.0.test", viewer_grains=_grains())


@pytest.mark.parametrize(("query", "renderers"), [("?selftest", ("webgl", "canvas2d")),
                                                  ("?renderer=2d&selftest", ("canvas2d",))])
def test_report_loads_without_errors(report, tmp_path, query, renderers):
    dom = _run(["--dump-dom", report.as_uri() + query], tmp_path)
    attrs, text = _status(dom)
    assert attrs["data-ok"] == "true", text
    assert attrs["data-images"] == "3" and attrs["data-broken"] == "0", text
    assert attrs["data-errors"] == "0", text
    assert attrs["data-renderer"] in renderers, text
    assert int(attrs["data-lit"]) > 2000, text          # the grain covers part of the canvas
    assert attrs["data-interaction"] == "drag ok wheel ok select ok", text
    assert re.search(r"viewer ready \((webgl|canvas2d), 5 grains", text)


def test_screenshot_shows_the_viewer(tmp_path):
    page = write_report(tmp_path / "viewer.html", title="Viewer", sections=[], settings={},
                        version="0.0.test", viewer_grains=_grains())
    shots = {}
    for name, query in (("default", ""), ("canvas2d", "?renderer=2d")):
        shot = tmp_path / f"screenshot-{name}.png"
        _run([f"--screenshot={shot}", "--window-size=1000,1100", page.as_uri() + query], tmp_path)
        data = shot.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        from matplotlib.image import imread

        img = imread(shot)[..., :3]
        assert img.std() > 0.05                              # not blank
        # shaded pixels of the grey-blue real grain: blue above red, neither black nor white
        rgb = np.round(img * 255).astype(int)
        grain = (rgb[..., 2] - rgb[..., 0] >= 6) & (rgb.mean(axis=2) > 50) & \
                (rgb.mean(axis=2) < 240)
        assert grain.sum() > 10_000, f"{name}: only {grain.sum()} grain-coloured pixels"
        shots[name] = grain
    # WebGL (depth buffer) and the canvas-2D painter's algorithm draw the same silhouette
    a, b = shots["default"], shots["canvas2d"]
    assert (a & b).sum() / (a | b).sum() > 0.95


def test_page_check_reports_external_loads_and_script_errors(tmp_path):
    """Negative control: the in-page check fails on a blocked external image and a script error."""
    page = write_report(tmp_path / "bad.html", title="Bad", sections=[], settings={},
                        version="0.0.test")
    text = page.read_text(encoding="utf-8")
    text = text.replace("</main>", '<img src="http://127.0.0.1:9/x.png" alt="external">\n'
                                   "<script>undefinedFunction();</script>\n</main>")
    page.write_text(text, encoding="utf-8")
    attrs, status = _status(_run(["--dump-dom", page.as_uri()], tmp_path))
    assert attrs["data-ok"] == "false", status
    assert attrs["data-broken"] == "1" and int(attrs["data-errors"]) >= 2, status
    assert "blocked load of http://127.0.0.1:9/x.png" in status
    assert "undefinedFunction is not defined" in status
