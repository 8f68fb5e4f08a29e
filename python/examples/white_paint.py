# %% [markdown]
# # The glossy white paint, from Python
#
# The paper's white paint: a pigmented bulk of reflectance 0.93 that scatters light
# totally diffusely beneath the smooth surface of a binder of index 1.5
# (`examples/white-paint.toml`), with the facet model of the binder's rough surface for the
# specular region beside it. Run as a script (`python python/examples/white_paint.py`
# writes `white-paint.png`) or cell by cell in a notebook; needs matplotlib.

# %%
import pathlib

import matplotlib

if __name__ == "__main__":
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import polscat

root = pathlib.Path(__file__).resolve().parents[2] if "__file__" in globals() else pathlib.Path(".")
white = polscat.Model.from_file(root / "examples" / "white-paint.toml")
facet = polscat.Model.from_dict(
    {"component": [{"type": "facet", "n": 1.5, "slopes": {"distribution": "gaussian", "rms": 0.05}}]}
)

# %% The in-plane scan: signed scattering angle, negative on the source side.
theta_i = 60.0
theta_s = np.arange(-89.0, 89.5, 0.5)
curves = {
    "diffuse beneath the surface": white.parameters(theta_i, theta_s, 0.0, polarization="45"),
    "facet (rough surface)": facet.parameters(theta_i, theta_s, 0.0, polarization="45"),
}

# %% Where a curve has no light (the facet far from specular) its polarization means
# nothing, and eta is undefined where the light is unpolarized: leave those out.
for p in curves.values():
    dark = p["brdf"] < 1e-3
    for key in ("dop", "docp", "eta"):
        p[key] = np.where(dark, np.nan, p[key])
    p["eta"] = np.where(p["dop"] < 1e-3, np.nan, p["eta"])

# %% The paper's four panels.
fig, axes = plt.subplots(4, 1, sharex=True, figsize=(5, 9))
for (label, p), style in zip(curves.items(), ["-", "--"]):
    axes[0].semilogy(theta_s, p["brdf"], style, label=label)
    axes[1].plot(theta_s, p["dop"], style)
    axes[2].plot(theta_s, p["docp"], style)
    axes[3].plot(theta_s, p["eta"], style)
axes[0].set_ylim(1e-3, 1e2)
for ax, name in zip(axes, ["BRDF (sr$^{-1}$)", "DOP", "DOCP", "η (deg)"]):
    ax.set_ylabel(name)
axes[3].set_xlabel("θs (deg), θi = 60°, 45° incident polarization")
axes[0].legend(fontsize="small")
fig.tight_layout()

# %%
if __name__ == "__main__":
    fig.savefig("white-paint.png", dpi=120)
    print("wrote white-paint.png")
