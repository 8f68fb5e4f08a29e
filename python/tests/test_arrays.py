"""numpy in, numpy out: broadcasting of the angle arguments, output shapes and layouts,
the Stokes vector and polarization parameters, standard errors."""

import numpy as np
import pytest

import polscat
from conftest import EXAMPLES, REFERENCE

FACET = REFERENCE / "facet_gaussian.toml"


@pytest.fixture(scope="module")
def red():
    return polscat.Model.from_file(EXAMPLES / "red-paint.toml")


@pytest.fixture(scope="module")
def white():
    return polscat.Model.from_file(EXAMPLES / "white-paint.toml")


def one_at_a_time(model, ti, ts, ps):
    """The Mueller matrices of every element of the broadcast angles, one call each."""
    ti, ts, ps = np.broadcast_arrays(ti, ts, ps)
    out = np.empty(ti.shape + (4, 4))
    for idx in np.ndindex(ti.shape):
        out[idx] = model.mueller(float(ti[idx]), float(ts[idx]), float(ps[idx]))
    return out


def test_scalar_angles_give_one_4x4_matrix(red):
    m = red.mueller(60.0, 30.0, 0.0)
    assert m.shape == (4, 4) and m.dtype == np.float64
    assert m[0, 0] > 0


def test_a_vector_of_angles_gives_a_stack_of_matrices(red):
    ts = np.linspace(-80, 80, 17)
    m = red.mueller(60.0, ts, 0.0)
    assert m.shape == (17, 4, 4)
    np.testing.assert_array_equal(m, one_at_a_time(red, 60.0, ts, 0.0))


def test_column_and_row_angles_broadcast_to_a_grid(red):
    ti = np.array([0.0, 30.0, 60.0])[:, None]
    ts = np.linspace(-85, 85, 5)[None, :]
    m = red.mueller(ti, ts, 10.0)
    assert m.shape == (3, 5, 4, 4)
    np.testing.assert_array_equal(m, one_at_a_time(red, ti, ts, 10.0))


def test_three_dimensional_broadcasting_keeps_numpy_order(red):
    ti = np.array([20.0, 50.0]).reshape(2, 1, 1)
    ts = np.array([-40.0, 0.0, 40.0]).reshape(1, 3, 1)
    ps = np.array([0.0, 45.0, 90.0, 135.0])
    m = red.mueller(ti, ts, ps)
    assert m.shape == (2, 3, 4, 4, 4)
    np.testing.assert_array_equal(m, one_at_a_time(red, ti, ts, ps))


def test_lists_ints_float32_and_strided_arrays_are_accepted(red):
    ts = np.linspace(-80, 80, 33)
    want = red.mueller(45.0, ts[::2], 0.0)
    np.testing.assert_array_equal(red.mueller(45, list(ts[::2]), 0), want)
    np.testing.assert_array_equal(red.mueller([45.0], ts[::2], [0]), want)
    np.testing.assert_array_equal(
        red.mueller(np.float32(45.0), ts[::2].astype(np.float32).astype(np.float64), 0), want
    )
    back = red.mueller(45.0, ts[::-2], 0.0)
    np.testing.assert_array_equal(back, want[::-1])


def test_an_empty_array_gives_an_empty_stack(red):
    assert red.mueller(60.0, np.zeros(0), 0.0).shape == (0, 4, 4)
    assert red.stokes(60.0, np.zeros((2, 0)), 0.0).shape == (2, 0, 4)


def test_output_is_row_major_m_rc(red):
    # A facet reflection in the plane of incidence couples s and p only through m01 = m10,
    # and its 2x2 lower-right block is [[m22, m23], [-m23, m22]] (THEORY.md Sec. 3).
    m = polscat.Model.from_file(REFERENCE / "facet_metal.toml").mueller(50.0, 40.0, 0.0)
    assert m[0, 1] == pytest.approx(m[1, 0], rel=1e-12)
    assert m[2, 3] == pytest.approx(-m[3, 2], rel=1e-12)
    assert m[2, 3] != 0.0
    assert m[0, 2] == pytest.approx(0.0, abs=1e-15 * m[0, 0])


def test_large_arrays_match_small_calls(red):
    # Many parallel blocks, compared with calls small enough to run on one thread.
    rng = np.random.default_rng(7)
    n = 5000
    ti, ts, ps = rng.uniform(0, 89, n), rng.uniform(-89, 89, n), rng.uniform(0, 360, n)
    big = red.mueller(ti, ts, ps)
    small = np.concatenate([red.mueller(ti[k : k + 100], ts[k : k + 100], ps[k : k + 100]) for k in range(0, n, 100)])
    np.testing.assert_array_equal(big, small)


def test_negative_theta_s_is_the_source_side_of_the_plane(red):
    np.testing.assert_array_equal(red.mueller(60.0, -30.0, 0.0), red.mueller(60.0, 30.0, 180.0))


def test_stokes_is_the_mueller_matrix_times_the_incident_state(red):
    ts = np.linspace(-80, 80, 9)
    m = red.mueller(60.0, ts, 0.0)
    states = {
        "s": [1, 1, 0, 0],
        "p": [1, -1, 0, 0],
        "45": [1, 0, 1, 0],
        "-45": [1, 0, -1, 0],
        "R": [1, 0, 0, 1],
        "L": [1, 0, 0, -1],
        "unpolarized": [1, 0, 0, 0],
        "1,0.5,0.5,0": [1, 0.5, 0.5, 0],
    }
    for name, s_in in states.items():
        s = red.stokes(60.0, ts, 0.0, name)
        assert s.shape == (9, 4)
        np.testing.assert_allclose(s, m @ np.array(s_in, float), rtol=1e-14, atol=0)
    np.testing.assert_array_equal(red.stokes(60.0, ts, 0.0), red.stokes(60.0, ts, 0.0, "45"))
    np.testing.assert_array_equal(red.stokes(60.0, ts, 0.0, [1, 0.5, 0.5, 0]), red.stokes(60.0, ts, 0.0, "1,0.5,0.5,0"))


def test_parameters_follow_from_the_stokes_vector(red):
    ti = np.array([30.0, 60.0])[:, None]
    ts = np.linspace(-80, 80, 9)
    p = red.parameters(ti, ts, 0.0, polarization="45")
    assert set(p) == {"brdf", "eta", "dop", "docp"}
    s = red.stokes(ti, ts, 0.0, polarization="45")
    for v in p.values():
        assert v.shape == (2, 9)
    i, q, u, v = np.moveaxis(s, -1, 0)
    np.testing.assert_array_equal(p["brdf"], i)
    np.testing.assert_allclose(p["dop"], np.sqrt(q * q + u * u + v * v) / i, rtol=1e-14)
    np.testing.assert_allclose(p["docp"], v / i, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(p["eta"], 0.5 * np.degrees(np.arctan2(u, q)), rtol=1e-14)


def test_white_paint_scatters_p_polarized_light_towards_grazing(white):
    # Light refracted out of the binder is p-polarized (eta = 90°) with a degree of
    # polarization that grows towards grazing exit (THEORY.md Sec. 5).
    p = white.parameters(45.0, np.array([20.0, 50.0, 80.0]), 0.0, polarization="45")
    np.testing.assert_allclose(np.abs(p["eta"]), 90.0, atol=1e-9)
    assert np.all(np.diff(p["dop"]) > 0)


def test_closed_form_models_have_zero_standard_errors(red):
    ts = np.linspace(-80, 80, 9)
    m, se = red.mueller(60.0, ts, 0.0, stderr=True)
    assert se.shape == m.shape == (9, 4, 4)
    np.testing.assert_array_equal(m, red.mueller(60.0, ts, 0.0))
    assert not se.any()
    s, s_se = red.stokes(60.0, ts, 0.0, "p", stderr=True)
    assert s.shape == s_se.shape == (9, 4) and not s_se.any()
    p = red.parameters(60.0, ts, 0.0, stderr=True)
    assert set(p) == {"brdf", "eta", "dop", "docp", "brdf_se", "eta_se", "dop_se", "docp_se"}
    assert not p["brdf_se"].any() and not p["dop_se"].any()


def test_scalar_parameters_are_zero_dimensional_arrays(red):
    p = red.parameters(60.0, 30.0, 0.0)
    assert all(v.shape == () for v in p.values())
    assert float(p["brdf"]) == red.mueller(60.0, 30.0, 0.0)[0, 0]


def test_model_reports_its_mode_and_components(red):
    assert red.mode == "reflection"
    assert red.components == ["facet", "single-scatter", "diffuse"]
    assert "facet" in repr(red)
    t = polscat.Model.from_file(REFERENCE / "facet_transmission_gaussian.toml")
    assert t.mode == "transmission"


def test_threads_share_one_model(red):
    from concurrent.futures import ThreadPoolExecutor

    ts = np.linspace(-89, 89, 20001)
    want = red.mueller(60.0, ts, 0.0)
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda _: red.mueller(60.0, ts, 0.0), range(4)))
    for r in results:
        np.testing.assert_array_equal(r, want)


def test_results_can_be_written_into_an_existing_array(red):
    ti = np.array([20.0, 60.0])[:, None]
    ts = np.linspace(-80, 80, 7)
    out = np.full((2, 7, 4, 4), np.nan)
    got = red.mueller(ti, ts, 0.0, out=out)
    assert got is out
    np.testing.assert_array_equal(out, red.mueller(ti, ts, 0.0))
    s_out = np.empty((2, 7, 4))
    assert red.stokes(ti, ts, 0.0, "p", out=s_out) is s_out
    np.testing.assert_array_equal(s_out, red.stokes(ti, ts, 0.0, "p"))


def test_evaluation_lets_other_python_threads_run(red):
    # The evaluation releases the GIL: while one thread is inside a long mueller call, the
    # main thread keeps running Python code throughout. (Held, the main thread would get
    # at most one switch interval, 1 ms here, at the start of the call.)
    import sys
    import threading
    import time

    ts = np.random.default_rng(3).uniform(-89.0, 89.0, 1_000_000)
    window = {}

    def work():
        window["start"] = time.perf_counter()
        red.mueller(60.0, ts, 0.0)
        window["end"] = time.perf_counter()

    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.001)
    try:
        thread = threading.Thread(target=work)
        ticks = []
        thread.start()
        while thread.is_alive():
            ticks.append(time.perf_counter())
        thread.join()
    finally:
        sys.setswitchinterval(interval)
    start, end = window["start"], window["end"]
    inside = [t for t in ticks if start < t < end]
    assert end - start > 0.02, "the call is too short to tell"
    assert inside and inside[-1] - inside[0] > 0.5 * (end - start), (len(inside), end - start)
