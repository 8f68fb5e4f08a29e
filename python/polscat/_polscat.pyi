"""Type stubs of the compiled module ``polscat._polscat``."""

from collections.abc import Sequence
from os import PathLike
from typing import Any, Literal, overload

import numpy as np
import numpy.typing as npt

__version__: str

_Angles = npt.ArrayLike
_Array = npt.NDArray[np.float64]
_Polarization = str | Sequence[float]
_Basis = Literal["psps", "xyxy", "plane"]

class Model:
    """An incoherent sum of scattering components, as a model file describes it.

    Angles are in degrees and broadcast against each other; a negative ``theta_s`` is
    the signed in-plane convention (``|theta_s|`` at azimuth ``phi_s + 180``). Invalid
    models, angles or polarizations raise ``ValueError`` with the command line's message.
    """

    @staticmethod
    def from_file(path: str | PathLike[str]) -> Model:
        """Reads and validates a model file (TOML)."""
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> Model:
        """Parses and validates model-file text; ``origin`` names it in error messages."""
    @staticmethod
    def from_dict(d: dict[str, object]) -> Model:
        """Builds a model from a dict shaped like a model file: an optional ``"mode"``
        and a ``"component"`` list of dicts, each with a ``"type"`` and its parameters."""
    @property
    def mode(self) -> Literal["reflection", "transmission"]:
        """``"reflection"`` (a BRDF) or ``"transmission"`` (a BTDF)."""
    @property
    def components(self) -> list[str]:
        """The component type names, in file order."""
    @overload
    def mueller(
        self,
        theta_i: _Angles,
        theta_s: _Angles,
        phi_s: _Angles,
        *,
        stderr: Literal[False] = False,
        out: _Array | None = None,
        basis: _Basis = "psps",
        wavelength: _Angles | None = None,
    ) -> _Array:
        """The Mueller-matrix BRDF (or BTDF) in sr^-1, shape ``(..., 4, 4)`` with
        ``M[..., r, c]`` the element ``m_rc``, in the polarization basis ``basis``
        (``psps``, the s/p basis; ``xyxy``; ``plane``, of scattering: THEORY.md Sec. 12;
        ``plane`` at exact forward or back scattering raises ``ValueError``); written into
        ``out`` (a C-contiguous float64 array of that shape) if given. ``wavelength``
        (µm, broadcast with the angles) evaluates each geometry with the model built at
        its wavelength (once per distinct value) instead of the model file's; a
        wavelength outside a table the model names raises ``ValueError`` naming it."""
    @overload
    def mueller(
        self,
        theta_i: _Angles,
        theta_s: _Angles,
        phi_s: _Angles,
        *,
        stderr: Literal[True],
        basis: _Basis = "psps",
        wavelength: _Angles | None = None,
    ) -> tuple[_Array, _Array]:
        """The Mueller-matrix BRDF and the standard error of each element."""
    @overload
    def stokes(
        self,
        theta_i: _Angles,
        theta_s: _Angles,
        phi_s: _Angles,
        polarization: _Polarization = "45",
        *,
        stderr: Literal[False] = False,
        out: _Array | None = None,
        basis: _Basis = "psps",
        wavelength: _Angles | None = None,
    ) -> _Array:
        """The scattered Stokes vector ``(I, Q, U, V)`` in sr^-1 for unit incident light of
        the given polarization (``s``, ``p``, ``45``, ``-45``, ``R``, ``L``,
        ``unpolarized``, ``"I,Q,U,V"`` or four numbers), shape ``(..., 4)``; written into
        ``out`` if given."""
    @overload
    def stokes(
        self,
        theta_i: _Angles,
        theta_s: _Angles,
        phi_s: _Angles,
        polarization: _Polarization = "45",
        *,
        stderr: Literal[True],
        basis: _Basis = "psps",
        wavelength: _Angles | None = None,
    ) -> tuple[_Array, _Array]:
        """The scattered Stokes vector and its standard errors."""
    def parameters(
        self,
        theta_i: _Angles,
        theta_s: _Angles,
        phi_s: _Angles,
        polarization: _Polarization = "45",
        *,
        stderr: bool = False,
        basis: _Basis = "psps",
        wavelength: _Angles | None = None,
    ) -> dict[str, _Array]:
        """``brdf`` (sr^-1), ``eta`` (degrees from s towards p), ``dop`` and ``docp`` of the
        scattered light, arrays of the broadcast shape; with ``stderr=True`` also
        ``brdf_se``, ``eta_se``, ``dop_se`` and ``docp_se``. The incident state and
        ``eta`` are in the basis ``basis``, as for :meth:`mueller`."""
    def integrate(
        self,
        theta_i: _Angles,
        polarization: _Polarization = "unpolarized",
        *,
        rel_tol: float = 1e-10,
    ) -> tuple[_Array, _Array]:
        """The directional–hemispherical reflectance (transmittance in transmission mode),
        as ``polscat integrate``: for unit incident light of the given polarization at each
        angle of incidence (degrees, any shape), the hemispherically integrated Stokes
        vector, shape ``(..., 4)``, and the estimated absolute error of its ``I``, shape
        ``(...)``."""

class FitResult:
    """The result of :func:`fit`."""

    @property
    def model(self) -> Model:
        """The fitted model."""
    @property
    def toml(self) -> str:
        """The model file with the fitted values (comments and layout kept), as
        ``polscat fit -o`` writes it."""
    @property
    def report(self) -> dict[str, Any]:
        """The report, as ``polscat fit --report`` writes it: ``parameters`` (each with
        ``path``, ``value``, ``stderr``, ...), ``chi2``, ``dof``, ``iterations``,
        ``correlation`` and more."""

def fit(
    model: str | PathLike[str],
    data: str | PathLike[str],
    free: Sequence[str],
    *,
    polarization: _Polarization | None = None,
    max_iterations: int = 200,
    basis: _Basis = "psps",
    wavelength: float | None = None,
    difference_step: float | None = None,
) -> FitResult:
    """Fits a model file to a measured data file, as ``polscat fit MODEL DATA --free ...``.

    Each entry of ``free`` is ``PATH`` or ``PATH=LO:HI``, with ``PATH`` as
    ``component[I].KEY``, ``component[I].slopes.rms``, or a bare key for that key of every
    component, tied; ``KEY.cauchy[J]`` frees coefficient ``J`` of a Cauchy dispersion and a
    trailing ``@each`` one value per wavelength of the data (docs/src/fitting.md, "Fits
    across wavelengths"). ``polarization`` (default ``45``) is the incident state of data rows
    without a ``polarization`` column, ``basis`` (default ``psps``) the polarization basis
    of rows without a ``basis`` column: the model is converted into it (THEORY.md
    Sec. 12). ``wavelength`` (µm, as ``--wavelength``) is the wavelength of data rows
    without a ``wavelength`` column (default: the model file's); rows with one are
    compared with the model at theirs. ``difference_step`` is ``--difference-step``, the
    relative step of the finite-difference Jacobian (default 1.5e-8; at least 1e-3 for a
    model with Monte Carlo components)."""

def color(
    model: str | PathLike[str] | dict[str, object] | Model,
    theta_i: _Angles,
    theta_s: _Angles,
    phi_s: _Angles,
    polarization: _Polarization | None = None,
    *,
    step: int = 5,
) -> dict[str, npt.NDArray[np.float64]]:
    """The colour of the light ``model`` scatters under illuminant D65 (CIE 1931 2°
    observer) at each geometry, as ``polscat color``: ``model`` is a model file (its
    dispersions and spectral tables evaluated every ``step`` nm of 380–780 nm), a model dict,
    or a ``Model`` (built at one wavelength, so a grey). The scattered intensity for incident
    light of ``polarization`` (default unpolarized: m00) is integrated to XYZ with Y = 100
    for the perfect white diffuser. Returns arrays of the broadcast shape plus a last axis:
    ``"XYZ"`` (3), ``"xy"`` (2), ``"Lab"`` (3), ``"rgb_linear"`` (3, unclipped), ``"rgb"``
    (3, encoded sRGB in [0, 1]) and ``"rgb8"`` (3, 0–255)."""
    ...

def export_pbsdf(
    model: Model | str | dict[str, object],
    path: str | PathLike[str],
    grid: tuple[int, int, int],
    theta_h: str,
    wavelengths: Sequence[int],
    origin: str = "<string>",
) -> None:
    """Evaluates ``model`` (a Model, the same at each wavelength; model-file text named
    ``origin``; or a model dict) on the Rusinkiewicz grid (phi_d, theta_d, theta_h nodes) at
    each of the five wavelengths (nm) and writes the pBSDF table to ``path``, as
    ``polscat export MODEL --mitsuba PATH``."""

def pbsdf_prefix_bytes(grid: tuple[int, int, int], theta_h: str, wavelengths: Sequence[int]) -> bytes:
    """The bytes of a pBSDF file before its Mueller-matrix data."""

def pbsdf_slabs(
    model: Model | str | dict[str, object],
    grid: tuple[int, int, int],
    theta_h: str,
    wavelengths: Sequence[int],
    start: int,
    stop: int,
    origin: str = "<string>",
) -> npt.NDArray[np.float32]:
    """The Mueller-matrix data (float32, file order, flat) of phi_d slabs ``start..stop``."""
