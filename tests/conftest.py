"""Shared fixtures: small configurations built inline."""

import pytest

import legsim


@pytest.fixture
def make_config():
    """Build a Config from the defaults (the paper robot) plus overrides."""

    def make(*overrides: str, path=None) -> legsim.Config:
        return legsim.load_config(path, ["simulation.progress=false", *overrides])

    return make
