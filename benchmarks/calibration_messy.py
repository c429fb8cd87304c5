"""Descriptor calibration on messy scans: the command line from simulated point clouds to grains.

Every third embedded stone (44) becomes a seeded messy point-cloud scan (``simulate_scan``:
0.5 % noise, 1 % stray points, a floor, the bottom 3 % unseen, 15 holes, 3 debris clusters, no
normals), and one corrupt file is put beside them. ``grainshape analyze`` reads them (robust
surface fit; files it refuses are reported and the rest go on), then ``grainshape generate``
draws ``--count`` grains with the published method (``--preset paper``), the published method
with ``--calibrate convexity,sphericity``, and the default (``--preset calibrated``: size/shape
separation, log radii, the same calibration). All are compared (KS p, medians) with the **exact descriptors of the
analysed scans** (``radial_dataset.npz``), the reference the calibration is fitted on.

    nice .venv/bin/python benchmarks/calibration_messy.py            # about 2 minutes
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SEVEN = ("volume", "area", "mean_radius", "elongation", "flatness", "sphericity", "convexity")


def main(argv=None) -> int:
    from scipy.stats import ks_2samp

    from grainshape.datasets import stones
    from grainshape.generate import GrainGenerator
    from grainshape.radial import RadialDataset
    from grainshape.scan import simulate_scan, write_scan_ply

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=1000)
    p.add_argument("--every", type=int, default=3, help="use every k-th stone")
    args = p.parse_args(argv)
    exe = str(Path(sys.executable).with_name("grainshape"))
    with tempfile.TemporaryDirectory(prefix="grainshape-messy-") as tmp:
        root = Path(tmp)
        scans = root / "scans"
        scans.mkdir()
        t0 = time.perf_counter()
        meshes = stones()
        for i in range(0, len(meshes), args.every):
            scan = simulate_scan(meshes[i], noise=0.005, outliers=0.01, floor=True, cut=0.03,
                                 holes=15, debris=3, normals=None, rng=i)
            write_scan_ply(scan, scans / f"stone_{i:03d}.ply")
        (scans / "broken.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 5\n")
        print(f"{len(list(scans.glob('stone_*.ply')))} scans + 1 corrupt file written "
              f"({time.perf_counter() - t0:.0f} s)")
        t0 = time.perf_counter()
        run = subprocess.run([exe, "analyze", str(scans), "--output", str(root / "A"),
                              "--unit", "cm", "-q"], capture_output=True, text=True)
        print(f"analyze: exit {run.returncode} ({time.perf_counter() - t0:.0f} s)")
        print("  " + run.stderr.strip().replace("\n", "\n  "))
        ds = RadialDataset.load(root / "A" / "radial_dataset.npz")
        print(f"{len(ds.radii)} grains analysed")
        print("| generator | " + " | ".join(SEVEN) + " | seconds |")
        print("|" + "---|" * (len(SEVEN) + 2))
        for label, extra in (("published method (--preset paper)", ["--preset", "paper"]),
                             ("--preset paper --calibrate convexity,sphericity",
                              ["--preset", "paper", "--calibrate", "convexity,sphericity"]),
                             ("the default (--preset calibrated)", [])):
            out = root / "".join(c if c.isalnum() else "_" for c in label)
            t0 = time.perf_counter()
            subprocess.run([exe, "generate", str(root / "A"), "--count", str(args.count),
                            "--seed", "1", "--format", "none", "--output", str(out), "-q",
                            *extra], check=True)
            seconds = time.perf_counter() - t0
            with open(out / "properties.csv", newline="") as handle:
                rows = list(csv.DictReader(handle))
            cells = []
            for k in SEVEN:
                g = np.array([float(r[k]) for r in rows])
                real = np.asarray(ds.properties[k], dtype=float)
                pv = ks_2samp(real[np.isfinite(real)], g).pvalue
                cells.append(f"{pv:.2g} ({np.median(g):.4g} / {np.median(real):.4g})")
            print(f"| {label} | " + " | ".join(cells) + f" | {seconds:.0f} |")
            gen = GrainGenerator.load(out / "generator.npz")
            if gen.calibration_ is not None:
                print(f"acceptance of the calibration: {gen.calibration_.acceptance:.3f}")
        print("cells: KS p (median generated / median of the analysed scans)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
