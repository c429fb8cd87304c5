"""The report's "Mechanics" summary of mechanics.csv results (no engine needed)."""

import pytest

from grainshape.errors import GrainReadError
from grainshape.mechanics import MECHANICS_COLUMNS, mechanics_summary, read_mechanics_csv

HEADER = ",".join(MECHANICS_COLUMNS) + "\n"


def _run(folder, rows):
    folder.mkdir(parents=True)
    (folder / "mechanics.csv").write_text(HEADER + "".join(
        f"repose,liggghts,{m},{v!r},{u},{s}\n" for m, v, u, s in rows))
    return folder


def test_seeds_of_one_set_are_one_group_with_mean_and_sd(tmp_path):
    runs = tmp_path / "runs"
    for seed, angle in enumerate([30.0, 32.0, 34.0]):
        _run(runs / f"real_s{seed}_repose_liggghts",
             [("angle_of_repose", angle, "deg", seed), ("n_grains", 300, "-", seed),
              ("porosity_stderr", 0.002, "-", seed)])
    _run(runs / "spheres_s0_repose_liggghts", [("angle_of_repose", 20.0, "deg", 0)])
    s = mechanics_summary([runs])
    assert s.columns == ("test", "engine", "measure", "unit", "real_repose_liggghts",
                         "spheres_repose_liggghts")
    rows = {r[2]: r for r in s.rows}
    assert rows["angle_of_repose"][4] == "32 ± 2 (3)"        # mean 32, s.d. 2 over 3 seeds
    assert rows["angle_of_repose"][5] == "20"
    assert rows["n_grains"][5] == "–"                       # the spheres' run does not say
    assert "porosity_stderr" not in rows                     # bookkeeping left out
    assert "4 mechanical test results in 2 group(s)" in s.text[0]


def test_a_single_result_folder_or_file(tmp_path):
    run = _run(tmp_path / "heap", [("angle_of_repose", 31.5, "deg", 0)])
    for path in (run, run / "mechanics.csv"):
        s = mechanics_summary([path])
        assert s.rows == [["repose", "liggghts", "angle_of_repose", "deg", "31.5"]]


@pytest.mark.parametrize("text, problem", [
    ("a,b\n1,2\n", "columns"),
    (HEADER, "holds no measure"),
    (HEADER + "repose,liggghts,angle_of_repose,steep,deg,0\n", "is not a number"),
])
def test_foreign_or_broken_files_are_refused_naming_the_file(tmp_path, text, problem):
    path = tmp_path / "mechanics.csv"
    path.write_text(text)
    with pytest.raises(GrainReadError, match=problem) as err:
        read_mechanics_csv(path)
    assert str(path) in str(err.value)


def test_a_folder_without_results_is_refused(tmp_path):
    with pytest.raises(GrainReadError, match="holds no mechanics.csv"):
        mechanics_summary([tmp_path])
    with pytest.raises(GrainReadError, match="no such file"):
        mechanics_summary([tmp_path / "missing"])
