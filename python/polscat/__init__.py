"""polscat: the full 4×4 Mueller-matrix BRDF of glossy and matte paints, on numpy arrays.

The same model files and the same numbers as the ``polscat`` command line::

    import numpy as np
    import polscat

    m = polscat.Model.from_file("examples/white-paint.toml")
    theta_s = np.arange(-80.0, 81.0, 1.0)
    M = m.mueller(60.0, theta_s, 0.0)            # shape (161, 4, 4), sr^-1
    p = m.parameters(60.0, theta_s, 0.0, polarization="45")
    p["brdf"], p["eta"], p["dop"], p["docp"]

``Model.integrate`` and ``polscat.fit`` are the command line's ``integrate`` and ``fit``;
``polscat.color`` is ``polscat color`` (CIE XYZ, L*a*b* and sRGB under D65);
``polscat.export`` is ``polscat export`` (a pBSDF table for Mitsuba 3), and
``polscat.evaluate_distributed`` is ``Model.mueller`` over a Dask cluster.
Angles are in degrees and broadcast against each other as numpy's arguments do; a
negative ``theta_s`` is the signed in-plane convention (``|theta_s|`` at ``phi_s + 180``).
Invalid models, angles and polarizations raise ``ValueError`` with the command line's
message.
"""

from ._polscat import FitResult, Model, __version__, color, fit
from .distributed import evaluate_distributed, export

__all__ = ["FitResult", "Model", "__version__", "color", "evaluate_distributed", "export", "fit"]
