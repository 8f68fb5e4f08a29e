"""Shared fixtures: the repository's reference tables and example models."""

import csv
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "crates" / "polscat" / "tests" / "reference"
EXAMPLES = ROOT / "examples"

REFERENCE_NAMES = sorted(p.stem for p in REFERENCE.glob("*.toml"))
MUELLER_COLUMNS = [f"m{r}{c}" for r in range(4) for c in range(4)]


def read_table(path):
    """The angles (three arrays, degrees) and Mueller matrices (n, 4, 4) of a table."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    angles = [np.array([float(r[k]) for r in rows]) for k in ("theta_i", "theta_s", "phi_s")]
    mueller = np.array([[float(r[k]) for k in MUELLER_COLUMNS] for r in rows]).reshape(-1, 4, 4)
    return angles, mueller


@pytest.fixture(scope="session")
def reference_dir():
    return REFERENCE


@pytest.fixture(scope="session")
def examples_dir():
    return EXAMPLES
