"""Invalid models, angles and polarizations raise ValueError with the command line's
messages."""

import math

import numpy as np
import pytest

import polscat
from conftest import EXAMPLES, REFERENCE


@pytest.fixture(scope="module")
def red():
    return polscat.Model.from_file(EXAMPLES / "red-paint.toml")


def test_grazing_incidence_is_outside_the_domain(red):
    with pytest.raises(ValueError, match=r"^incidence angle 90° is outside \[0°, 90°\)$"):
        red.mueller(90.0, 0.0, 0.0)


def test_the_first_bad_angle_of_an_array_is_named_with_its_index(red):
    ts = np.zeros((2, 3))
    ts[1, 1] = 91.0
    ts[1, 2] = -95.0
    with pytest.raises(ValueError, match=r"^scattering angle 91° is outside \[-90°, 90°\], at index \[1, 1\]$"):
        red.mueller(10.0, ts, 0.0)
    with pytest.raises(ValueError, match=r"incidence angle -1° is outside"):
        red.stokes([10.0, -1.0], 0.0, 0.0)


def test_non_finite_angles_are_refused(red):
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="angle is not a finite number"):
            red.parameters(10.0, 0.0, bad)


def test_shapes_that_do_not_broadcast_are_refused(red):
    with pytest.raises(ValueError, match="do not broadcast together"):
        red.mueller(np.zeros(3), np.zeros(4), 0.0)


def test_non_numeric_angles_are_refused(red):
    with pytest.raises((ValueError, TypeError)):
        red.mueller("sixty", 0.0, 0.0)


def test_unknown_polarization_is_refused(red):
    with pytest.raises(ValueError, match=r"^polarization: unknown polarization 'diagonal'"):
        red.stokes(60.0, 0.0, 0.0, "diagonal")
    with pytest.raises(ValueError, match="unknown polarization"):
        red.parameters(60.0, 0.0, 0.0, polarization=[1.0, 1.0, 1.0, 0.0])  # over-polarized
    with pytest.raises(ValueError, match="unknown polarization"):
        red.stokes(60.0, 0.0, 0.0, [1.0, 0.0])


def test_out_of_range_parameter_names_origin_component_and_key():
    text = '[[component]]\ntype = "single-scatter"\nn = 1.5\ng = 1.2\n'
    with pytest.raises(ValueError) as e:
        polscat.Model.from_toml(text, origin="bad.toml")
    assert str(e.value) == "bad.toml: component[0] (single-scatter): key 'g': value 1.2 is out of range; valid: -1 < g < 1"


def test_toml_syntax_errors_name_the_line():
    with pytest.raises(ValueError, match=r"(?s)^<string>: not valid TOML: .*\(line 2\)"):
        polscat.Model.from_toml('[[component]]\ntype = = "facet"\n')


def test_a_missing_model_file_is_a_value_error_naming_it(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(ValueError, match=r"absent\.toml: cannot read the model file"):
        polscat.Model.from_file(path)


def test_dict_models_are_validated_like_files():
    with pytest.raises(ValueError) as e:
        polscat.Model.from_dict({"component": [{"type": "facet", "n": 1.5, "slopes": {"distribution": "gaussian", "rms": -1}}]})
    assert str(e.value) == "<dict>: component[0] (facet): key 'slopes.rms': value -1 is out of range; valid: 1e-12 ≤ rms ≤ 1e6"
    with pytest.raises(ValueError, match="unknown key"):
        polscat.Model.from_dict({"component": [{"type": "lambertian", "reflectance": 0.5}], "colour": "red"})
    with pytest.raises(ValueError, match=r"<dict>: key 'component\[0\]\.n': a value of type 'object' has no model-file form"):
        polscat.Model.from_dict({"component": [{"type": "facet", "n": object()}]})
    with pytest.raises(ValueError, match="keys must be strings"):
        polscat.Model.from_dict({1: 2})


def test_dict_models_accept_numpy_scalars_and_tuples():
    d = {
        "mode": "reflection",
        "component": (
            {"type": "facet", "n": np.float64(1.5), "slopes": {"distribution": "gaussian", "rms": np.float32(0.25)}},
            {"type": "lambertian", "reflectance": np.int64(0), "weight": 1},
        ),
    }
    m = polscat.Model.from_dict(d)
    want = polscat.Model.from_toml(
        '[[component]]\ntype = "facet"\nn = 1.5\nslopes = { distribution = "gaussian", rms = %r }\n'
        '[[component]]\ntype = "lambertian"\nreflectance = 0\n' % float(np.float32(0.25))
    )
    np.testing.assert_array_equal(m.mueller(30.0, 20.0, 0.0), want.mueller(30.0, 20.0, 0.0))


def test_a_transmission_model_refuses_reflection_only_components():
    text = 'mode = "transmission"\n[[component]]\ntype = "lambertian"\nreflectance = 0.5\n'
    with pytest.raises(ValueError, match="lambertian"):
        polscat.Model.from_toml(text)


def test_reference_models_load_from_path_objects_and_strings():
    path = REFERENCE / "facet_gaussian.toml"
    a = polscat.Model.from_file(path).mueller(30.0, 20.0, 0.0)
    b = polscat.Model.from_file(str(path)).mueller(30.0, 20.0, 0.0)
    np.testing.assert_array_equal(a, b)


def test_an_out_array_must_fit_the_result(red):
    ts = np.linspace(-80, 80, 7)
    with pytest.raises(ValueError, match=r"out: shape \[7, 4\] is not the result's shape \[7, 4, 4\]"):
        red.mueller(60.0, ts, 0.0, out=np.empty((7, 4)))
    with pytest.raises(ValueError, match="dtype float64"):
        red.mueller(60.0, ts, 0.0, out=np.empty((7, 4, 4), dtype=np.float32))
    with pytest.raises(ValueError, match="C-contiguous"):
        red.mueller(60.0, ts, 0.0, out=np.empty((7, 4, 8))[:, :, ::2])
    frozen = np.empty((7, 4, 4))
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="out: "):
        red.mueller(60.0, ts, 0.0, out=frozen)
    with pytest.raises(ValueError, match="stderr=False"):
        red.mueller(60.0, ts, 0.0, stderr=True, out=np.empty((7, 4, 4)))
