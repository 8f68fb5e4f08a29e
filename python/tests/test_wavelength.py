"""wavelength= on mueller, stokes, parameters and fit: each geometry is evaluated with the
model built at its wavelength, the wavelengths broadcast with the angles."""

import numpy as np
import pytest

import polscat

# A dispersive, coated binder over a white bulk: its colour changes with wavelength.
PAINT = """wavelength = 0.55
[[component]]
type = "facet"
n = { cauchy = [1.5, 0.004] }
slopes = { distribution = "gaussian", rms = 0.2 }
films = [{ n = 1.38, thickness = 0.1 }]
[[component]]
type = "diffuse"
n = { cauchy = [1.5, 0.004] }
reflectance = 0.6
"""


def at(wavelength):
    """The same model file read at another wavelength."""
    return polscat.Model.from_toml(PAINT.replace("wavelength = 0.55", f"wavelength = {float(wavelength)!r}"))


def test_a_wavelength_array_broadcasts_with_the_angles_like_numpy():
    model = polscat.Model.from_toml(PAINT)
    ts = np.linspace(-60, 60, 5)[None, :]
    wavelengths = np.array([0.45, 0.55, 0.7])[:, None]
    m = model.mueller(30.0, ts, 0.0, wavelength=wavelengths)
    assert m.shape == (3, 5, 4, 4)
    for i, w in enumerate(wavelengths[:, 0]):
        np.testing.assert_array_equal(m[i], at(w).mueller(30.0, ts[0], 0.0))
    # The file's own wavelength is what no wavelength means.
    np.testing.assert_array_equal(m[1], model.mueller(30.0, ts[0], 0.0))
    assert not np.array_equal(m[0], m[2])


def test_stokes_and_parameters_take_the_wavelength_of_each_geometry():
    model = polscat.Model.from_toml(PAINT)
    wavelengths = np.array([0.45, 0.7, 0.45])
    ts = np.array([10.0, 20.0, 30.0])
    s = model.stokes(30.0, ts, 0.0, "s", wavelength=wavelengths)
    p = model.parameters(30.0, ts, 0.0, "p", wavelength=wavelengths)
    for k, w in enumerate(wavelengths):
        np.testing.assert_array_equal(s[k], at(w).stokes(30.0, ts[k], 0.0, "s"))
        assert p["brdf"][k] == at(w).parameters(30.0, ts[k], 0.0, "p")["brdf"]
    # A scalar wavelength applies to every geometry.
    np.testing.assert_array_equal(
        model.mueller(30.0, ts, 0.0, wavelength=0.7), at(0.7).mueller(30.0, ts, 0.0)
    )


def test_wavelengths_that_do_not_broadcast_or_lie_outside_a_table_raise(tmp_path):
    model = polscat.Model.from_toml(PAINT)
    with pytest.raises(ValueError, match="broadcast"):
        model.mueller(30.0, np.zeros(3), 0.0, wavelength=np.array([0.5, 0.6]))
    (tmp_path / "binder.csv").write_text("wavelength,n\n0.4,1.52\n0.7,1.50\n")
    path = tmp_path / "paint.toml"
    path.write_text(
        '[[component]]\ntype = "facet"\nn = { table = "binder.csv" }\n'
        'slopes = { distribution = "gaussian", rms = 0.2 }\n'
    )
    tabled = polscat.Model.from_file(path)
    with pytest.raises(ValueError, match=r"index \[1\].*binder\.csv"):
        tabled.mueller(30.0, np.array([10.0, 20.0]), 0.0, wavelength=np.array([0.5, 0.9]))
    with pytest.raises(ValueError, match="wavelength"):
        tabled.mueller(30.0, 10.0, 0.0, wavelength=-1.0)


def test_fit_reads_the_wavelength_column_and_takes_a_default(tmp_path):
    model = tmp_path / "paint.toml"
    model.write_text(PAINT)
    data = tmp_path / "data.csv"
    data.write_text(
        "wavelength,theta_i,theta_s,phi_s,brdf\n"
        "0.45,30,30,0,0.9\n0.7,30,30,0,0.85\n,30,50,0,0.08\n,30,60,0,0.06\n"
    )
    a = polscat.fit(model, data, ["slopes.rms"], polarization="s", wavelength=0.45)
    b = polscat.fit(model, data, ["slopes.rms"], polarization="s", wavelength=0.7)
    assert a.report["chi2"] != b.report["chi2"]
    # The fitted model keeps its dispersion and is evaluated at any wavelength.
    assert "cauchy" in a.toml
    a.model.mueller(30.0, 30.0, 0.0, wavelength=0.5)
