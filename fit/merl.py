"""The MERL BRDF database format (Matusik et al. 2003, "A Data-Driven Reflectance Model").

A ``.binary`` file holds three int32 dimensions (90, 90, 180) and then 3 x 1,458,000
float64 values in planar R, G, B blocks. Entries are indexed by Rusinkiewicz's half/difference
angles (theta_h, theta_d, phi_d): theta_h with the non-linear bins idx = floor(sqrt(theta_h /
(pi/2) * 90) * 90) that put more bins near the specular peak, theta_d and phi_d (in [0, pi),
using reciprocity) linearly. Stored numbers times the channel scales 1/1500, 1.15/1500,
1.66/1500 are the BRDF f; negative entries mark missing measurements.
"""
from __future__ import annotations

import os

import mitsuba as mi
import numpy as np

from shadelab import assets
from shadelab.errors import ShadelabError
# The file's layout lives in the core (the asset checks read it too); its meaning here.
from shadelab.merlfile import COUNT, FILE_SIZE, RES_PHI_D, RES_THETA_D, RES_THETA_H, SHAPE  # noqa: F401

from .bsdfs import bsdf_function
from .samples import BRDFSamples

SCALE = np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])


# --- Rusinkiewicz half/difference coordinates --------------------------------------------

def _rotate(v, axis, angle):
    """Rotate vectors v (N x 3) about the unit axis (3,) by angle (N) (Rodrigues)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    axis = np.broadcast_to(axis, v.shape)
    return v * c + np.cross(axis, v) * s + axis * np.sum(axis * v, axis=1, keepdims=True) * (1 - c)


def half_diff_from_dirs(wi, wo):
    """(theta_h, theta_d, phi_d) of direction pairs; phi_d folded into [0, pi) by reciprocity."""
    wi, wo = np.atleast_2d(wi), np.atleast_2d(wo)
    h = wi + wo
    h /= np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-300)
    theta_h = np.arccos(np.clip(h[:, 2], -1, 1))
    phi_h = np.arctan2(h[:, 1], h[:, 0])
    d = _rotate(_rotate(wi, np.array([0.0, 0.0, 1.0]), -phi_h), np.array([0.0, 1.0, 0.0]), -theta_h)
    theta_d = np.arccos(np.clip(d[:, 2], -1, 1))
    phi_d = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    return theta_h, theta_d, phi_d


def dirs_from_half_diff(theta_h, theta_d, phi_d, phi_h=None):
    """Direction pairs (wi, wo) for half/difference angles (inverse of half_diff_from_dirs)."""
    theta_h, theta_d, phi_d = (np.atleast_1d(np.asarray(a, np.float64)) for a in (theta_h, theta_d, phi_d))
    phi_h = np.zeros_like(theta_h) if phi_h is None else np.asarray(phi_h, np.float64)
    st = np.sin(theta_d)
    d = np.stack([st * np.cos(phi_d), st * np.sin(phi_d), np.cos(theta_d)], axis=1)
    wi = _rotate(_rotate(d, np.array([0.0, 1.0, 0.0]), theta_h), np.array([0.0, 0.0, 1.0]), phi_h)
    sh = np.sin(theta_h)
    h = np.stack([sh * np.cos(phi_h), sh * np.sin(phi_h), np.cos(theta_h)], axis=1)
    wo = 2 * np.sum(wi * h, axis=1, keepdims=True) * h - wi
    return wi, wo


# --- the table's bins -----------------------------------------------------------------

def bin_index(theta_h, theta_d, phi_d):
    """Flat MERL table index of half/difference angles (the reference reader's rounding)."""
    x = np.clip(np.asarray(theta_h) / (np.pi / 2), 0, None) * RES_THETA_H
    i_h = np.clip(np.sqrt(x * RES_THETA_H).astype(np.int64), 0, RES_THETA_H - 1)
    i_d = np.clip((np.asarray(theta_d) / (np.pi / 2) * RES_THETA_D).astype(np.int64), 0, RES_THETA_D - 1)
    i_p = np.clip((np.asarray(phi_d) / np.pi * RES_PHI_D).astype(np.int64), 0, RES_PHI_D - 1)
    return (i_h * RES_THETA_D + i_d) * RES_PHI_D + i_p


def bin_centres():
    """(theta_h, theta_d, phi_d) at the centre of every bin, flat in table order."""
    i_h, i_d, i_p = np.meshgrid(np.arange(RES_THETA_H), np.arange(RES_THETA_D), np.arange(RES_PHI_D),
                                indexing="ij")
    # theta_h bins are uniform in sqrt(theta_h): centre at ((i + 1/2) / 90)^2 * pi/2.
    theta_h = ((i_h + 0.5) / RES_THETA_H) ** 2 * (np.pi / 2)
    theta_d = (i_d + 0.5) / RES_THETA_D * (np.pi / 2)
    phi_d = (i_p + 0.5) / RES_PHI_D * np.pi
    return theta_h.ravel(), theta_d.ravel(), phi_d.ravel()


# --- the measured BRDF ------------------------------------------------------------------

class MERL:
    """A MERL table: ``values`` (1,458,000 x 3) BRDF f in RGB, NaN where data is missing."""

    def __init__(self, values: np.ndarray, path: str | None = None):
        self.values = values
        self.path = path

    def __call__(self, wi, wo):
        """f(wi, wo) (N x 3) by table lookup; NaN for missing bins, 0 below the horizon."""
        wi, wo = np.atleast_2d(wi), np.atleast_2d(wo)
        f = self.values[bin_index(*half_diff_from_dirs(wi, wo))]
        below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
        return np.where(below[:, None], 0.0, f)

    def samples(self, n: int | None = None, seed: int = 0):
        """BRDFSamples at the bin centres with data and both directions above the horizon.

        n: keep a random subset of that many (all when None). The density follows the
        table's bins: dense near the specular peak, as the measurement was.
        """
        wi, wo = dirs_from_half_diff(*bin_centres())
        keep = (wi[:, 2] > 1e-6) & (wo[:, 2] > 1e-6) & np.isfinite(self.values).all(axis=1)
        index = np.flatnonzero(keep)
        if index.size == 0:
            raise ShadelabError(f"{self.path or 'MERL table'}: no bin holds data above the horizon")
        if n is not None and n < index.size:
            index = np.sort(np.random.default_rng(seed).choice(index, n, replace=False))
        return BRDFSamples(wi[index], wo[index], self.values[index])


def load_merl(path: str) -> MERL:
    """Read a MERL ``.binary`` file; a wrong header or size is a clear error, found before
    the table is read (shadelab.merlfile), as is a FIFO or a Git LFS pointer in its place."""
    if not os.path.lexists(path):
        raise ShadelabError(f"{path}: no such file")
    try:
        assets.check_file(path, expect="MERL")
    except assets.CorruptAsset as e:
        if isinstance(e, assets.LfsPointer):
            raise assets.asset_error(path, e) from None
        raise ShadelabError(f"{path}: {e}") from None
    with open(path, "rb") as f:
        f.seek(len(SHAPE) * 4)
        raw = np.frombuffer(f.read(), dtype="<f8").reshape(3, COUNT)
    values = raw.T * SCALE
    values[(raw.T < 0) | ~np.isfinite(raw.T)] = np.nan
    return MERL(values, path)


def write_merl(path: str, fn) -> None:
    """Tabulate a BRDF into a MERL ``.binary`` file.

    fn: a callable ``f(wi, wo) -> (N, 3)`` BRDF values (no cosine), or anything
    :func:`shadelab.fit.bsdfs.load_bsdf` accepts (dict, XML snippet, path, mi.BSDF).
    Bins whose directions fall below the horizon, and non-finite or negative values,
    are written as missing (-1).
    """
    f = fn if callable(fn) and not _is_bsdf(fn) else bsdf_function(fn)
    wi, wo = dirs_from_half_diff(*bin_centres())
    values = np.full((COUNT, 3), -1.0)
    above = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    v = np.asarray(f(wi[above], wo[above]), dtype=np.float64)
    if v.shape != (int(above.sum()), 3):
        raise ShadelabError(f"write_merl: the BRDF function returned shape {v.shape}, "
                            f"expected ({int(above.sum())}, 3)")
    ok = np.isfinite(v).all(axis=1) & (v >= 0).all(axis=1)
    values[np.flatnonzero(above)[ok]] = v[ok] / SCALE
    # Written whole or not at all, as every shadelab output (a temporary renamed over it).
    from shadelab.imageio import commit, text_writer
    commit([text_writer(path, np.array(SHAPE, dtype="<i4").tobytes()
                        + np.ascontiguousarray(values.T, dtype="<f8").tobytes())])


def _is_bsdf(obj):
    return isinstance(obj, mi.BSDF)
