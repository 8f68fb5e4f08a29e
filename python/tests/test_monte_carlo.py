"""Standard errors of Monte Carlo components (`rough-subsurface`, THEORY.md Sec. 9) come
through `stderr=True`; a build whose library has no Monte Carlo component type skips."""

import numpy as np
import pytest

import polscat

ROUGH = """
[[component]]
type = "rough-subsurface"
n = 1.5
slopes = { distribution = "exponential", rms = 0.5 }
g = 0.3
albedo = 1.0
reflectance = 0.05
samples = 2000
seed = 1
"""


@pytest.fixture(scope="module")
def rough():
    try:
        return polscat.Model.from_toml(ROUGH, origin="rough.toml")
    except ValueError as e:
        if 'unknown component type "rough-subsurface"' in str(e):
            pytest.skip("this build has no Monte Carlo component type")
        raise


def test_monte_carlo_estimates_carry_standard_errors(rough):
    ts = np.linspace(-60.0, 60.0, 5)
    m, se = rough.mueller(40.0, ts, 0.0, stderr=True)
    assert se.shape == m.shape == (5, 4, 4)
    assert np.all(se[:, 0, 0] > 0)
    # 2000 samples resolve the BRDF to a few per cent, not to nothing.
    assert np.all(se[:, 0, 0] < 0.2 * m[:, 0, 0])
    # Fixed seeds: the value does not depend on whether errors were asked for.
    np.testing.assert_array_equal(m, rough.mueller(40.0, ts, 0.0))


def test_monte_carlo_errors_propagate_to_stokes_and_parameters(rough):
    ts = np.linspace(-60.0, 60.0, 5)
    m, se = rough.mueller(40.0, ts, 0.0, stderr=True)
    s, s_se = rough.stokes(40.0, ts, 0.0, "p", stderr=True)
    # p-polarized light (1, -1, 0, 0): I = m00 - m01. Its error is estimated from the
    # per-sample Stokes vectors, so it carries the correlation of m00 and m01 and lies
    # between the bounds that any correlation allows.
    np.testing.assert_allclose(s[:, 0], m[:, 0, 0] - m[:, 0, 1], rtol=1e-12)
    assert np.all(s_se[:, 0] <= (se[:, 0, 0] + se[:, 0, 1]) * (1 + 1e-12))
    assert np.all(s_se[:, 0] >= np.abs(se[:, 0, 0] - se[:, 0, 1]) * (1 - 1e-12))
    assert np.all(s_se[:, 0] > 0)
    p = rough.parameters(40.0, ts, 0.0, polarization="p", stderr=True)
    np.testing.assert_array_equal(p["brdf_se"], s_se[:, 0])
    assert np.all(p["dop_se"] > 0)


def test_radiative_transfer_by_adding_doubling_is_deterministic_and_agrees_with_the_paths():
    keys = """
[[component]]
type = "radiative-transfer"
n = 1.5
g = 0.3
albedo = 0.9
"""
    exact = polscat.Model.from_toml(keys + 'method = "adding-doubling"\n', origin="ad.toml")
    paths = polscat.Model.from_toml(keys + "samples = 16384\nseed = 3\n", origin="mc.toml")
    ts = np.array([-60.0, 0.0, 45.0])
    m, se = exact.mueller(60.0, ts, 0.0, stderr=True)
    # No sampling: no standard errors, and the same numbers every time.
    np.testing.assert_array_equal(se, np.zeros_like(se))
    np.testing.assert_array_equal(m, exact.mueller(60.0, ts, 0.0))
    mc, mc_se = paths.mueller(60.0, ts, 0.0, stderr=True)
    assert np.all(np.abs(m - mc) <= 4.5 * mc_se + 2e-4)
