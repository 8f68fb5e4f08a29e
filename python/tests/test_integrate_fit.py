"""`Model.integrate` and `polscat.fit`: the command line's `integrate` and `fit`, from Python."""

import json

import numpy as np
import pytest

import polscat
from conftest import EXAMPLES
from test_command_line_parity import rows_of, run_cli

LAMBERTIAN = '[[component]]\ntype = "lambertian"\nreflectance = 0.8\n'
DEMO_FREE = ["slopes.rms", "component[1].weight", "component[2].reflectance", "g"]


def test_a_lambertian_reflector_reflects_its_reflectance_at_every_incidence():
    m = polscat.Model.from_toml(LAMBERTIAN)
    s, err = m.integrate([0.0, 30.0, 60.0, 89.0])
    assert s.shape == (4, 4) and err.shape == (4,)
    np.testing.assert_allclose(s[:, 0], 0.8, rtol=1e-9)
    np.testing.assert_allclose(s[:, 1:], 0.0, atol=1e-12)
    assert np.all(err < 1e-9)


def test_integrate_broadcasts_over_the_incidence_angles_and_p_light_dips_near_brewster():
    m = polscat.Model.from_file(EXAMPLES / "red-paint.toml")
    ti = np.array([[10.0, 40.0], [60.0, 80.0]])
    s, err = m.integrate(ti, "p")
    assert s.shape == (2, 2, 4) and err.shape == (2, 2)
    one, one_err = m.integrate(60.0, "p")
    assert one.shape == (4,) and one_err.shape == ()
    np.testing.assert_array_equal(s[1, 0], one)
    # p-polarized light: the reflectance falls towards Brewster's angle of the binder
    # (56.3° for n = 1.5) and rises again towards grazing.
    r = s[..., 0]
    assert r[0, 0] > r[0, 1] > r[1, 0] < r[1, 1]


def test_integrate_matches_polscat_integrate():
    path = EXAMPLES / "red-paint.toml"
    out = run_cli("integrate", path, "--incidence", 45, "--polarization", "s")
    assert out.returncode == 0, out.stderr
    cols = rows_of(out.stdout)
    s, err = polscat.Model.from_file(path).integrate(45.0, "s")
    np.testing.assert_array_equal(s, [cols[k][0] for k in "IQUV"])
    assert float(err) == cols["error"][0]


def test_integrate_refuses_bad_arguments():
    m = polscat.Model.from_toml(LAMBERTIAN)
    with pytest.raises(ValueError, match=r"incidence angle 90° is outside \[0°, 90°\)"):
        m.integrate(90.0)
    with pytest.raises(ValueError, match="not a finite number"):
        m.integrate(float("nan"))
    with pytest.raises(ValueError, match="rel_tol: must be positive"):
        m.integrate(30.0, rel_tol=0.0)
    with pytest.raises(ValueError, match="unknown polarization"):
        m.integrate(30.0, "sideways")


def test_fitting_the_demo_scan_recovers_the_red_paint():
    r = polscat.fit(EXAMPLES / "red-paint-start.toml", EXAMPLES / "fit-demo-synthetic.csv", DEMO_FREE)
    # The demo scan was made from examples/red-paint.toml.
    truth = [0.05, 0.2, 0.05, 0.5]
    params = r.report["parameters"]
    assert [p["path"] for p in params] == DEMO_FREE
    for p, t in zip(params, truth):
        assert abs(p["value"] - t) < 4 * p["stderr"], p
    assert r.report["dof"] == 3 * 171 - 4
    assert r.report["chi2"] / r.report["dof"] < 1.5
    # The fitted text is the start file with the four values changed.
    start = (EXAMPLES / "red-paint-start.toml").read_text()
    changed = [a for a, b in zip(start.splitlines(), r.toml.splitlines()) if a != b]
    assert len(changed) == 4 and len(start.splitlines()) == len(r.toml.splitlines())
    ts = np.linspace(-80, 80, 9)
    np.testing.assert_array_equal(r.model.mueller(60.0, ts, 0.0), polscat.Model.from_toml(r.toml).mueller(60.0, ts, 0.0))


def test_fit_matches_polscat_fit(tmp_path):
    start, data = EXAMPLES / "red-paint-start.toml", EXAMPLES / "fit-demo-synthetic.csv"
    fitted, report = tmp_path / "fitted.toml", tmp_path / "report.json"
    args = ["fit", start, data, "-o", fitted, "--report", report]
    for f in DEMO_FREE:
        args += ["--free", f]
    out = run_cli(*args)
    assert out.returncode == 0, out.stderr
    r = polscat.fit(start, data, DEMO_FREE)
    assert r.toml == fitted.read_text()
    assert r.report == json.loads(report.read_text())


def test_fit_refuses_bad_free_parameters_with_the_command_line_message():
    start, data = EXAMPLES / "red-paint-start.toml", EXAMPLES / "fit-demo-synthetic.csv"
    with pytest.raises(ValueError, match=r"3 component\(s\)"):
        polscat.fit(start, data, ["component[3].g"])
    with pytest.raises(ValueError, match="-1 < g < 1"):
        polscat.fit(start, data, ["component[1].g=-3:1"])
    with pytest.raises(ValueError, match="nothing to fit"):
        polscat.fit(start, data, [])
    with pytest.raises(ValueError, match="cannot read the model file"):
        polscat.fit(EXAMPLES / "absent.toml", data, ["g"])
    with pytest.raises(ValueError, match="difference step 0.7 is out of range"):
        polscat.fit(start, data, ["g"], difference_step=0.7)


def test_a_larger_difference_step_is_the_command_lines_and_moves_the_solver(tmp_path):
    # difference_step is --difference-step: the same fitted file and report; and the
    # solver does use it (a coarse Jacobian takes it along another path).
    start, data = EXAMPLES / "red-paint-start.toml", EXAMPLES / "fit-demo-synthetic.csv"
    fitted, report = tmp_path / "fitted.toml", tmp_path / "report.json"
    args = ["fit", start, data, "-o", fitted, "--report", report, "--difference-step", "0.05"]
    for f in DEMO_FREE:
        args += ["--free", f]
    out = run_cli(*args)
    assert out.returncode == 0, out.stderr
    coarse = polscat.fit(start, data, DEMO_FREE, difference_step=0.05)
    assert coarse.toml == fitted.read_text()
    assert coarse.report == json.loads(report.read_text())
    default = polscat.fit(start, data, DEMO_FREE)
    assert coarse.report["evaluations"] != default.report["evaluations"]
