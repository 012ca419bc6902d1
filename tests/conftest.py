"""Shared fixtures and the HIL options: the integration suite's CAN interface and channel come
from ``--can-interface`` / ``--can-channel`` or python-can's configuration (CAN_INTERFACE, ...);
by default everything runs in one process on the ``lockstep`` bus."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import settings

from bus.catalogue import default_catalogue

# Property tests draw the same examples on every run (CI must not pass or fail by chance);
# HYPOTHESIS_PROFILE=explore draws fresh ones.
settings.register_profile("repeatable", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


def pytest_addoption(parser):
    group = parser.getgroup("adcs")
    group.addoption("--can-interface", default=None, help="python-can interface for integration tests")
    group.addoption("--can-channel", default=None, help="python-can channel for integration tests")


@pytest.fixture(scope="session")
def catalogue():
    return default_catalogue()


@pytest.fixture(scope="session")
def run_sim(tmp_path_factory):
    """``run_sim(scenario, duration_s)``: the output folder of ``adcs sim`` run on it (asserted to succeed)."""
    from tools.commands.cli import main

    def run(scenario: str, duration_s: float):
        out = tmp_path_factory.mktemp(scenario)
        assert main(["sim", "--scenario", scenario, "--duration", f"{duration_s:g}", "--out", str(out)]) == 0
        return out
    return run


@pytest.fixture(scope="session")
def can_bus_options(pytestconfig):
    return {"interface": pytestconfig.getoption("--can-interface"),
            "channel": pytestconfig.getoption("--can-channel")}


def _random_dcm(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random proper rotation matrix (QR of a Gaussian matrix, signs fixed)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _angle_deg(a, b) -> float:
    """The angle between two vectors, deg."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.acos(max(-1.0, min(1.0, float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b))))))


@pytest.fixture(scope="session")
def random_dcm():
    """``random_dcm(rng)``: a uniformly random rotation matrix."""
    return _random_dcm


@pytest.fixture(scope="session")
def angle_deg():
    """``angle_deg(a, b)``: the angle between two vectors, deg."""
    return _angle_deg
