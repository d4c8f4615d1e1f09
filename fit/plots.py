"""Pictures of a fit: measured vs fitted in the incidence plane, and two lit spheres.

The spheres are rendered by evaluating the BRDF per pixel for one directional light
(orthographic view, radiance L = f(wi, wo) E cos(theta_o)): the exact solution of the
rendering equation for that light, noise-free, and the same code path for every source
(a MERL table, a Mitsuba BSDF and a fitted model alike; no render noise).
"""
from __future__ import annotations

import numpy as np

from .samples import dir_to_spherical

INCIDENCE_DEG = (0, 30, 60, 75)
CHANNELS = (("r", "tab:red"), ("g", "tab:green"), ("b", "tab:blue"))
# A light from the upper left and in front, the usual material-preview key light.
LIGHT = np.array([-0.5, 0.6, 0.75]) / np.linalg.norm([-0.5, 0.6, 0.75])


def incidence_plane(f, theta_i_deg, n=181):
    """theta_o in degrees (positive: the mirror side, peak of a specular lobe at +theta_i) and f."""
    t = np.radians(np.linspace(-89, 89, n))
    ti = np.radians(theta_i_deg)
    wi = np.tile([np.sin(ti), 0.0, np.cos(ti)], (n, 1))
    wo = np.stack([-np.sin(t), np.zeros(n), np.cos(t)], axis=1)
    return np.degrees(t), f(wi, wo)


def lit_sphere(f, size=128):
    """Linear RGB image (size x size x 3) of a sphere with BRDF f under a directional light (E = pi)."""
    y, x = np.mgrid[1:-1:size * 1j, -1:1:size * 1j]
    inside = x * x + y * y < 1
    n = np.stack([x[inside], y[inside], np.sqrt(1 - x[inside] ** 2 - y[inside] ** 2)], axis=1)
    # Any tangent frame will do for isotropic BRDFs; this one is smooth away from +-x.
    t = np.cross(n, [1.0, 0.0, 0.0])
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    b = np.cross(n, t)

    def local(w):
        return np.stack([t @ w, b @ w, n @ w], axis=1)

    wi, wo = local(np.array([0.0, 0.0, 1.0])), local(LIGHT)
    lit = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    radiance = np.zeros((len(n), 3))
    radiance[lit] = np.nan_to_num(f(wi[lit], wo[lit])) * np.pi * wo[lit, 2:3]
    image = np.zeros((size, size, 3))
    image[inside] = radiance
    return image


def _display(images):
    """sRGB for display, one exposure for all (99.5th percentile of the first to 0.9)."""
    import colour
    scale = 0.9 / max(np.percentile(images[0], 99.5), 1e-6)
    return [np.clip(colour.cctf_encoding(np.clip(im * scale, 0, 1)), 0, 1) for im in images]


def plot_fit(path, fitted, reference=None, samples=None, title=""):
    """Write a PNG: incidence-plane slices per channel (measured solid, fitted dashed) and
    lit spheres measured | fitted. ``reference``: f(wi, wo) of the measurement, when it can
    be evaluated anywhere; otherwise ``samples`` near each plane are drawn as dots."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(3.2 * len(INCIDENCE_DEG), 6.6))
    grid = fig.add_gridspec(2, len(INCIDENCE_DEG), height_ratios=[1, 1.1])
    for k, theta_i in enumerate(INCIDENCE_DEG):
        ax = fig.add_subplot(grid[0, k])
        t, f_fit = incidence_plane(fitted, theta_i)
        if reference is not None:
            f_ref = incidence_plane(reference, theta_i)[1]
        for c, (name, col) in enumerate(CHANNELS):
            if reference is not None:
                ax.semilogy(t, np.maximum(f_ref[:, c], 1e-4), color=col, lw=1.5, label=f"measured {name}")
            ax.semilogy(t, np.maximum(f_fit[:, c], 1e-4), color=col, lw=1.2, ls="--", label=f"fitted {name}")
        if reference is None and samples is not None:
            _plot_nearby_samples(ax, samples, theta_i)
        ax.set_title(f"theta_i = {theta_i} deg", fontsize=9)
        ax.set_xlabel("theta_o in the incidence plane (deg)", fontsize=8)
        ax.axvline(theta_i, color="0.8", lw=0.8, zorder=0)
        if k == 0:
            ax.set_ylabel("BRDF f (1/sr)", fontsize=8)
            ax.legend(fontsize=6, ncol=2)
    spheres = [lit_sphere(fitted)] if reference is None else [lit_sphere(reference), lit_sphere(fitted)]
    labels = ["fitted"] if reference is None else ["measured", "fitted"]
    for k, (image, label) in enumerate(zip(_display(spheres), labels)):
        ax = fig.add_subplot(grid[1, k + (len(INCIDENCE_DEG) - len(spheres)) // 2])
        ax.imshow(image)
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_nearby_samples(ax, samples, theta_i, tol_deg=5.0):
    """Samples within tol_deg of the plane at theta_i (azimuths folded onto the plane)."""
    ti, pi = dir_to_spherical(samples.wi)
    to, po = dir_to_spherical(samples.wo)
    dphi = np.mod(po - pi, 2 * np.pi)
    near_i = np.abs(np.degrees(ti) - theta_i) < tol_deg
    mirror_side = np.abs(dphi - np.pi) < np.radians(tol_deg)
    same_side = np.minimum(dphi, 2 * np.pi - dphi) < np.radians(tol_deg)
    for side, sign in ((mirror_side, 1), (same_side, -1)):
        keep = near_i & side
        for c, (_, col) in enumerate(CHANNELS):
            ax.semilogy(sign * np.degrees(to[keep]), np.maximum(samples.value[keep, c], 1e-4), ".",
                        color=col, ms=2, alpha=0.5)
