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
