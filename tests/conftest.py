import importlib.util
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import flexexo

ROOT = Path(__file__).resolve().parent.parent


def _load_module(path, name=None):
    """Import the Python file ``path`` (absolute, or relative to the repository root) as
    module ``name`` (its stem by default), registered in ``sys.modules`` (dataclasses look
    their module up there) and returned."""
    path = ROOT / path
    name = path.stem if name is None else name
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod


@pytest.fixture(scope="session")
def load_module():
    """``load_module(path, name=None)``: a script, benchmark or test file imported as a module
    (``path`` relative to the repository root), e.g. ``load_module("scripts/check_book.py")``."""
    return _load_module


@pytest.fixture
def rng():
    """A seeded random generator, fresh for each test."""
    return np.random.default_rng(20230032)


@pytest.fixture
def paper_params():
    return flexexo.Params.paper()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")
