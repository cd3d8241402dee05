"""Shared fixtures: paths to the example configs in this checkout."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture
def root():
    return ROOT


@pytest.fixture
def thesis_rocket_path():
    return ROOT / "configs" / "thesis-rocket.toml"


@pytest.fixture
def aksaray_path():
    return ROOT / "sites" / "aksaray.toml"


@pytest.fixture
def calisto_path():
    return ROOT / "configs" / "calisto.toml"


@pytest.fixture(scope="session")
def default_run(tmp_path_factory):
    """One small real run of the embedded default (the thesis rocket at Aksaray), report
    included: ``dispersion run -n 30 --chunk-size 15 --seed 3`` (two chunks), flown once for
    the session and shared by the tests that read a real run (test_report, test_report_honest,
    test_boundary). Read it only: a test that changes a run copies it first
    (``shutil.copytree``)."""
    from dispersion import cli

    out = tmp_path_factory.mktemp("default-run")
    assert cli.main(["run", "-n", "30", "--chunk-size", "15", "--seed", "3", "--out", str(out),
                     "--run-id", "r"]) == 0
    return out / "r"


@pytest.fixture(scope="session")
def members_run(tmp_path_factory):
    """One real run given weather members, report included, flown once for the session and
    shared by test_members and test_member_stats: Calisto at Ponte de Sor (conftest_post's
    ``site_file``, with a range boundary 0.1 deg around the pad), the four hourly steps
    08:00-11:00Z of tests/data/weather/euroc_2023_all_windows.nc as members and the nominal
    flight at 10:00Z; 24 rockets in three chunks of 8, seed 11. Read it only: a test that
    changes a run copies it first (``shutil.copytree``)."""
    from dispersion import cli

    from conftest_post import PONTE_DE_SOR, site_file

    tmp = tmp_path_factory.mktemp("members-run")
    lat, lon = PONTE_DE_SOR[:2]
    site = site_file(tmp, extra=f"[range]\nboundary_deg = [[{lat + 0.1}, {lon - 0.1}], "
                                f"[{lat + 0.1}, {lon + 0.1}], [{lat - 0.1}, {lon + 0.1}], "
                                f"[{lat - 0.1}, {lon - 0.1}]]\n")
    weather = DATA / "weather" / "euroc_2023_all_windows.nc"
    assert cli.main(["run", str(ROOT / "configs" / "calisto.toml"), str(site), "-n", "24",
                     "--chunk-size", "8", "--seed", "11", "--out", str(tmp / "runs"),
                     "--run-id", "r", "--wind", str(weather), "--wind-members",
                     "--wind-window", "2023-10-13T08:00Z/2023-10-13T11:00Z",
                     "--wind-time", "2023-10-13T10:00Z"]) == 0
    return tmp / "runs" / "r"
