"""`polscat.color`: the command line's `polscat color`, from Python."""

import numpy as np
import pytest

import polscat
from conftest import EXAMPLES
from test_command_line_parity import rows_of, run_cli

WHITE = {"component": [{"type": "lambertian", "reflectance": 1.0}]}


def test_a_perfect_white_diffuser_has_luminance_100_and_the_white_point_of_d65():
    c = polscat.color(WHITE, 30.0, np.array([[-60.0, 0.0], [20.0, 70.0]]), 0.0)
    assert c["XYZ"].shape == (2, 2, 3) and c["xy"].shape == (2, 2, 2)
    np.testing.assert_allclose(c["XYZ"][..., 1], 100.0, rtol=1e-12)
    np.testing.assert_allclose(c["xy"], np.broadcast_to([0.3127, 0.3290], (2, 2, 2)), atol=2e-4)
    np.testing.assert_allclose(c["Lab"], np.broadcast_to([100.0, 0.0, 0.0], (2, 2, 3)), atol=1e-9)
    np.testing.assert_array_equal(c["rgb8"], 255.0)


def test_a_model_built_at_one_wavelength_is_a_grey():
    m = polscat.Model.from_file(EXAMPLES / "red-paint.toml")
    c = polscat.color(m, 45.0, np.arange(-80.0, 81.0, 10.0), 0.0)
    np.testing.assert_allclose(c["Lab"][:, 1:], 0.0, atol=1e-9)


def test_colours_match_polscat_color():
    path = EXAMPLES / "red-paint-spectral.toml"
    out = run_cli("color", path, "--incidence", 45, "--scan=-80:80:5", "--polarization", "s")
    assert out.returncode == 0, out.stderr
    cols = rows_of(out.stdout)
    c = polscat.color(str(path), 45.0, np.arange(-80.0, 80.1, 5.0), 0.0, "s")
    for k, name in enumerate("XYZ"):
        np.testing.assert_array_equal(c["XYZ"][:, k], cols[name])
    for k, name in enumerate("Lab"):
        np.testing.assert_array_equal(c["Lab"][:, k], cols[name])
    for k, name in enumerate("RGB"):
        np.testing.assert_array_equal(c["rgb8"][:, k], cols[name])
        np.testing.assert_array_equal(c["rgb_linear"][:, k], cols[f"{name}_linear"])
    # Red off the highlight, nearly white in it.
    assert c["Lab"][0, 1] > 30.0 and abs(c["Lab"][25, 1]) < 5.0  # θs = 45°, specular


def test_bad_arguments_raise_value_error():
    with pytest.raises(ValueError, match="step"):
        polscat.color(WHITE, 30.0, 0.0, 0.0, step=7)
    with pytest.raises(ValueError, match="model"):
        polscat.color(3, 30.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="incidence"):
        polscat.color(WHITE, 95.0, 0.0, 0.0)
