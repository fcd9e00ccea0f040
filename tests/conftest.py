"""Shared test set-up: every cache the code writes goes to a temporary folder."""

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _private_caches(tmp_path_factory):
    """Keep exported FMUs out of the user's ~/.cache (and share them across the session)."""
    old = os.environ.get("CONTOUR_COSIM_CACHE")
    os.environ["CONTOUR_COSIM_CACHE"] = str(tmp_path_factory.mktemp("fmu-cache"))
    yield
    if old is None:
        os.environ.pop("CONTOUR_COSIM_CACHE", None)
    else:
        os.environ["CONTOUR_COSIM_CACHE"] = old
