import pytest

from grainshape import commands
from grainshape.datasets import stones


@pytest.fixture(scope="session")
def small_study(tmp_path_factory):
    """An analysis folder of 24 embedded stones on 200 directions (small, quick)."""
    folder = tmp_path_factory.mktemp("study")
    analysis = commands.analyze(stones()[:24], directions=200, compare=False)
    commands.write_analysis(analysis, folder)
    return folder
