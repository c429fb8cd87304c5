"""Start-up: the package and the CLI import only what a command needs (timings:
benchmarks/startup.py). Checked by the modules a fresh process has loaded, not by time."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("scipy.stats", "matplotlib", "numba", "tqdm", "trimesh", "dask", "embreex")


def _loaded(code: str, *args: str) -> set[str]:
    probe = (f"import sys\n{code}\n"
             f"print('LOADED:', *(m for m in {HEAVY!r} if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", probe, *args], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    last = [ln for ln in proc.stdout.splitlines() if ln.startswith("LOADED:")][-1]
    return set(last.split()[1:])


def test_import_grainshape_and_help_load_no_heavy_module():
    assert _loaded("import grainshape, grainshape.cli") == set()
    code = ("from grainshape.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass")
    assert _loaded(code) == set()


def test_generate_loads_neither_scipy_stats_nor_tqdm(tmp_path):
    """``grainshape generate MODEL --count 10 --format none --preset paper`` (stderr not a
    terminal): no scipy.stats, no matplotlib, no tqdm; numba only as the optional compiled
    kernel. The default preset adds scipy.stats (the calibration's kernel densities) and nothing
    else."""
    from grainshape.datasets import stones
    from grainshape.pod import ShapeModel
    from grainshape.radial import build_dataset

    model = tmp_path / "model.npz"
    ShapeModel().fit(build_dataset(stones()[:20], directions=100)).save(model)
    for preset, allowed in (("paper", {"numba"}), (None, {"numba", "scipy.stats"})):
        out = tmp_path / f"out_{preset}"
        extra = f", '--preset', {preset!r}" if preset else ""
        code = ("from grainshape.cli import main\n"
                "assert main(['generate', sys.argv[1], '--count', '10', '--format', 'none', "
                f"'--output', sys.argv[2], '--quiet'{extra}]) == 0")
        loaded = _loaded(code, str(model), str(out))
        assert loaded <= allowed, (preset, loaded)
        assert (out / "properties.csv").is_file()


def test_analyze_of_the_embedded_stones_loads_no_scipy_stats(tmp_path):
    """``grainshape analyze --embedded``: the KS tests of its reconstruction study are
    grainshape's own (grainshape._kstest), so scipy.stats (about 0.5 s of import) is not
    loaded; Embree and numba are its kernels."""
    code = ("from grainshape.cli import main\n"
            "assert main(['analyze', '--embedded', '--output', sys.argv[1], '--quiet']) == 0")
    loaded = _loaded(code, str(tmp_path / "out"))
    assert "scipy.stats" not in loaded and "matplotlib" not in loaded, loaded
    assert (tmp_path / "out" / "reconstruction.csv").is_file()
