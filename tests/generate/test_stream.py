"""One seeded stream: the library, the command line and the report draw the same grains."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from grainshape.cli import main
from grainshape.commands import default_generator
from grainshape.generate import STREAM_BLOCK, GrainGenerator, stream_blocks
from grainshape.geometry import radial_properties


def _column(path, name):
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    j = rows[0].index(name)
    return [row[0] for row in rows[1:]], np.array([float(row[j]) for row in rows[1:]])


@pytest.fixture(scope="module")
def model_file(synthetic_model, tmp_path_factory):
    return synthetic_model.save(tmp_path_factory.mktemp("model") / "model.npz")


@pytest.mark.parametrize("jobs", [1, 2])
def test_sample_equals_generate_command(synthetic_model, model_file, tmp_path, jobs):
    """``sample(10_000, rng=1)`` of the command line's default generator
    (``commands.default_generator``: calibrated, here on the training grains' radial meshes, as
    a model file has no analysed scans beside it) is ``grainshape generate --count 10000 --seed
    1``, grain for grain, for any ``--jobs``."""
    n = 10_000
    out = tmp_path / "gen"
    assert main(["generate", str(model_file), "--count", str(n), "--seed", "1", "--format",
                 "none", "--properties", "basic", "--jobs", str(jobs), "--output", str(out),
                 "-q"]) == 0
    default = default_generator(synthetic_model)
    assert default.calibration_ is not None
    grains = default.sample(n, rng=1)
    props = radial_properties(grains.radii, synthetic_model.directions_, descriptors="basic")
    names, volume = _column(out / "properties.csv", "volume")
    assert names == grains.names
    # the same radii: volumes equal to the last bits (the CLI measures block by block)
    np.testing.assert_allclose(volume, props.volume, rtol=1e-13, atol=0)
    _, radius = _column(out / "properties.csv", "mean_radius")
    np.testing.assert_allclose(radius, props.mean_radius, rtol=1e-13, atol=0)
    # and not by accident: another seed differs everywhere
    other = default.sample(n, rng=2)
    other_v = radial_properties(other.radii, synthetic_model.directions_,
                                descriptors="volume").volume
    assert np.mean(np.isclose(other_v, volume, rtol=1e-13)) < 0.01


def test_stream_is_the_blocks_of_spawned_seeds(synthetic_model):
    """The definition: block i is drawn from ``default_rng(SeedSequence(s).spawn(...)[i])``,
    whoever draws it, and ``sample`` / ``sample_iter`` / ``sample_block`` agree."""
    gen = GrainGenerator().fit(synthetic_model)
    n = 2 * STREAM_BLOCK + 10
    root, blocks = stream_blocks(n, 4)
    assert root.entropy == 4 and [b.start for b in blocks] == [0, STREAM_BLOCK, 2 * STREAM_BLOCK]
    children = np.random.SeedSequence(4).spawn(3)
    assert [b.seed.spawn_key for b in blocks] == [c.spawn_key for c in children]
    whole = gen.sample(n, 4)
    # block 1 drawn on its own, in reverse order of the blocks, gives the same grains
    parts = [gen.sample_block(b) for b in reversed(blocks)][::-1]
    np.testing.assert_array_equal(np.concatenate([p.radii for p in parts]), whole.radii)
    assert parts[1].names[0] == f"grain_{STREAM_BLOCK:05d}"
    pieces = list(gen.sample_iter(n, 4, chunk=333))
    np.testing.assert_array_equal(np.concatenate([p.radii for p in pieces]), whole.radii)
    assert pieces[-1].n_drawn == whole.n_drawn == sum(p.n_drawn for p in parts)


def test_report_regenerates_the_stream(synthetic_model):
    """The report's generated sample (``count`` grains of ``seed``) is the same stream."""
    from grainshape import commands

    gen = GrainGenerator().fit(synthetic_model)
    table, meshes = commands.generated_sample(gen, count=50, seed=6, n_meshes=3)
    grains = GrainGenerator().fit(synthetic_model).sample(50, rng=6)
    np.testing.assert_array_equal(
        table["volume"], radial_properties(grains.radii, synthetic_model.directions_).volume)
    np.testing.assert_allclose(meshes[2].vertices,
                               grains.radii[2][:, None] * synthetic_model.directions_.directions)


def test_report_describes_the_generator_that_was_run(tmp_path):
    """With --format none the report shows grains of the generator that made the set (its
    copula named), not of a default one; in memory (demo) and from the folders alike."""
    from grainshape import commands
    from grainshape.datasets import stones

    analysis = commands.analyze(stones()[:8], directions=100, compare=False)
    commands.write_analysis(analysis, tmp_path / "a")
    generation = commands.generate(tmp_path / "a" / "model.npz", count=60, seed=4,
                                   output=tmp_path / "g", fmt="none",
                                   options={"copula": "student-t", "marginal": "interpolated"})
    first = generation.generator.meshes(generation.generator.sample(8, 4))
    for kwargs in ({"analysis": analysis, "generation": generation},
                   {"generated": tmp_path / "g"}):
        html = commands.report(tmp_path / "a", output=tmp_path / "r.html", **kwargs).read_text()
        assert "a Student-t copula" in html and "interpolated empirical marginals" in html
        assert "Gaussian copula" not in html
    # the gallery shows the first grains of that generator's stream for the seed of the run
    table, meshes = commands.generated_sample(generation.generator, count=0, seed=4, n_meshes=8)
    np.testing.assert_array_equal(meshes[7].vertices, first[7].vertices)
