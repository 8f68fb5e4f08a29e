"""The package gives the command line's numbers and messages. Needs the `polscat` binary:
from $POLSCAT_CLI, or built in target/release or target/debug (`.ci/run` builds it)."""

import csv
import io
import os
import subprocess

import numpy as np
import pytest

import polscat
from conftest import EXAMPLES, ROOT


def find_cli():
    candidates = [os.environ.get("POLSCAT_CLI")] + [str(ROOT / "target" / p / "polscat") for p in ("release", "debug")]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    pytest.skip("the polscat binary is not built")


def run_cli(*args):
    return subprocess.run([find_cli(), *map(str, args)], capture_output=True, text=True)


def rows_of(stdout):
    rows = list(csv.DictReader(io.StringIO(stdout)))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("paint", ["red-paint", "white-paint"])
def test_mueller_matrices_match_polscat_eval(paint):
    path = EXAMPLES / f"{paint}.toml"
    out = run_cli("eval", path, "--incidence", 60, "--scan=-85:85:5")
    assert out.returncode == 0, out.stderr
    cols = rows_of(out.stdout)
    got = polscat.Model.from_file(path).mueller(60.0, np.arange(-85.0, 85.1, 5.0), 0.0)
    for r in range(4):
        for c in range(4):
            # The command line prints the shortest round-tripping decimal: exact.
            np.testing.assert_array_equal(got[:, r, c], cols[f"m{r}{c}"])


@pytest.mark.parametrize("polarization", ["45", "p", "R", "0.9,0.3,0.2,0.1"])
def test_polarization_parameters_match_polscat_eval(polarization):
    path = EXAMPLES / "red-paint.toml"
    out = run_cli("eval", path, "--incidence", 30, "--scan=-80:80:10", "--azimuth", 15, "--polarization", polarization, "--stderr")
    assert out.returncode == 0, out.stderr
    cols = rows_of(out.stdout)
    model = polscat.Model.from_file(path)
    ts = np.arange(-80.0, 80.1, 10.0)
    s, s_se = model.stokes(30.0, ts, 15.0, polarization, stderr=True)
    p = model.parameters(30.0, ts, 15.0, polarization=polarization, stderr=True)
    for k, name in enumerate("IQUV"):
        np.testing.assert_array_equal(s[:, k], cols[name])
        np.testing.assert_array_equal(s_se[:, k], cols[f"{name}_se"])
    for name in ("brdf", "eta", "dop", "docp", "brdf_se", "eta_se", "dop_se", "docp_se"):
        np.testing.assert_array_equal(p[name], cols[name])


def test_model_errors_have_the_command_line_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[component]]\ntype = "diffuse"\nn = 1.5\nreflectance = 1.5\n')
    out = run_cli("eval", bad, "--incidence", 60, "--scan=0:80:10")
    assert out.returncode != 0 and out.stdout == ""
    with pytest.raises(ValueError) as e:
        polscat.Model.from_file(bad)
    assert str(e.value) in out.stderr
    assert "key 'reflectance'" in str(e.value)


def test_polarization_errors_have_the_command_line_message():
    out = run_cli("eval", EXAMPLES / "red-paint.toml", "--incidence", 60, "--scan=0:80:10", "--polarization", "diagonal")
    assert out.returncode != 0
    with pytest.raises(ValueError) as e:
        polscat.Model.from_file(EXAMPLES / "red-paint.toml").stokes(60.0, 0.0, 0.0, "diagonal")
    # The command line names its option, the package its argument; the rest is the same.
    assert str(e.value).removeprefix("polarization: ") in out.stderr
