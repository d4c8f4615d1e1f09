"""Goniometric light (`goniometric`): a point light whose intensity is a measured table I(theta, phi).

The table comes from an IES LM-63 file (type C photometry, see `ies.py`) or inline strings.
theta is the vertical angle, measured from the luminaire's nadir, which is the light's local
+z axis (so `to_world` with a lookat aims it like a spot); phi is the horizontal angle,
0 along local +x and 90 along local -y (counter-clockwise seen from above the lamp, as in
LM-63). Between table entries

    I(theta, phi) = bilinear interpolation of the table in (theta, phi),

with the file's symmetry (axial, quadrant, bilateral) unfolded by mirroring, which keeps I
continuous across every seam; the rows at the poles (theta = 0, 180) are replaced by their
mean over phi and the 0/360 columns by their mean, so I is continuous there too (a
physical light has one value at its pole). Outside the table's theta range I = 0. As for
every point light, the radiance arriving at P is I / |L - P|^2.

Units: I = candela x `scale` x `intensity`, i.e. one candela of the file is one unit of
Mitsuba's radiant intensity (W/sr), and a scene's brightness reads in candela. With
`units="watts"` the candela are divided by 683 lm/W, the radiant intensity of a 555 nm
source of that luminous intensity. Candela values already include the file's candela
multiplier and ballast factors (absolute photometry), so the flux of the table equals the
luminaire's lumens.

`sample_ray` picks a table cell with probability proportional to its exact flux (the
integral of the bilinear patch times sin(theta)), then a direction uniformly in the cell's
solid angle: every direction with I > 0 can be sampled and the weight I / pdf is bounded,
so light tracing (`ptracer`) converges.

    <emitter type="goniometric">
        <string name="filename" value="ies/downlight_axial.ies"/>
        <float name="scale" value="0.01"/>
        <transform name="to_world"> <lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/> </transform>
    </emitter>
    <emitter type="goniometric">           <!-- inline: len(phi) rows of len(theta) values -->
        <string name="theta" value="0 45 90"/>
        <string name="phi" value="0"/>
        <string name="values" value="100 70 0"/>
    </emitter>

Differentiable parameter: `intensity` (the colour/spectrum the table is multiplied by).
"""
from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

from shadelab.errors import ShadelabError
from shadelab.plugins.params import Reader, declarations

from . import _point_light as pl
from . import ies

LUMENS_PER_WATT = 683.0


# ---- the table over the whole sphere (numpy, at load time) -------------------------------

def _unfold_phi(horizontal, symmetry):
    """Horizontal angles over [0, 360] and, for each, the file angle it mirrors."""
    h = np.asarray(horizontal, dtype=np.float64)
    if symmetry == "axial":
        return np.array([0.0, 360.0]), np.array([0.0, 0.0])
    if symmetry == "quadrant":
        full = np.concatenate([h, 180 - h[::-1], 180 + h, 360 - h[::-1]])
    elif symmetry == "bilateral":
        full = np.concatenate([h, 360 - h[::-1]])
    else:
        full = h
    full = np.unique(np.round(full, 9))
    if symmetry == "none":
        return full, full
    mirrored = np.where(full <= 180, full, 360 - full)            # about the 0-180 plane
    if symmetry == "quadrant":
        mirrored = np.where(mirrored <= 90, mirrored, 180 - mirrored)  # and the 90-270 plane
    return full, mirrored


def full_table(photometry):
    """(theta, phi, values): degrees, and candela values[phi, theta] on the whole phi circle."""
    theta = np.asarray(photometry.vertical, dtype=np.float64)
    phi, mirrored = _unfold_phi(photometry.horizontal, photometry.symmetry)
    columns = np.searchsorted(photometry.horizontal, mirrored - 1e-6)
    values = np.array(photometry.candela, dtype=np.float64)[columns]
    values[[0, -1]] = 0.5 * (values[0] + values[-1])          # phi = 0 and 360 are one plane
    for pole in np.flatnonzero((theta == 0) | (theta == 180)):
        values[:, pole] = np.trapezoid(values[:, pole], phi) / 360.0
    return theta, phi, values


def cell_flux(theta, phi, values):
    """Exact integral of each bilinear cell times sin(theta): flux per cell [phi, theta] (lm).

    On [ta, tb] x [pa, pb], integrating the bilinear patch over phi leaves
    dphi ((1 - t) A + t B) with A, B the mean of the corners at ta, tb and t = (x - ta) / dt;
    then int sin = cos ta - cos tb and int t sin = (sin tb - sin ta) / dt - cos tb.
    """
    t, p = np.radians(theta), np.radians(phi)
    dt, dp = np.diff(t), np.diff(p)
    c0 = np.cos(t[:-1]) - np.cos(t[1:])
    c1 = (np.sin(t[1:]) - np.sin(t[:-1])) / dt - np.cos(t[1:])
    a = 0.5 * (values[:-1, :-1] + values[1:, :-1])
    b = 0.5 * (values[:-1, 1:] + values[1:, 1:])
    return dp[:, None] * (a * (c0 - c1) + b * c1)


def table_flux(photometry):
    """The flux of the interpolated table over the sphere, in lumens (candela x sr)."""
    return float(cell_flux(*full_table(photometry)).sum())


# ---- the same table inside a kernel (Dr.Jit) ---------------------------------------------

def _interval(nodes, count, x):
    """Index i with nodes[i] <= x < nodes[i + 1], in [0, count - 2]."""
    return mi.math.find_interval(count, lambda i: pl.lookup(nodes, i) <= x)


def _angles(d):
    """(theta, phi) in radians of a unit local direction, phi in [0, 2 pi)."""
    theta = dr.acos(dr.clip(d.z, -1.0, 1.0))
    phi = dr.atan2(-d.y, d.x)
    return theta, dr.select(phi < 0, phi + dr.two_pi, phi)


class Goniometric(pl.PointLight):
    """Point light with a tabulated (IES) intensity distribution, bilinearly interpolated."""

    NAME = "goniometric"
    PARAMS = declarations(NAME)

    def __init__(self, props):
        pl.PointLight.__init__(self, props, self.NAME)
        photometry = self._photometry(props)
        read = Reader(props, self.NAME)
        units = read.value("units")
        scale = read.value("scale") / (LUMENS_PER_WATT if units == "watts" else 1.0)
        theta, phi, values = full_table(photometry)
        flux = cell_flux(theta, phi, values)
        if not flux.sum() > 0:
            raise ShadelabError("goniometric: the table has no positive candela value: it emits nothing")
        self.m_n_theta, self.m_n_phi = len(theta), len(phi)
        self.m_theta_range = tuple(float(x) for x in np.radians(theta[[0, -1]]))
        self.m_theta = pl.table(np.radians(theta))
        self.m_phi = pl.table(np.radians(phi))
        self.m_values = pl.table(values * scale)
        self.m_cells = mi.DiscreteDistribution(pl.table(flux))
        cos_t, p = np.cos(np.radians(theta)), np.radians(phi)
        self.m_cos_theta = pl.table(cos_t)
        self.m_cell_solid_angle = pl.table(np.outer(np.diff(p), cos_t[:-1] - cos_t[1:]))

    @staticmethod
    def _photometry(props):
        has_file = "filename" in props
        has_table = any(k in props for k in ("theta", "phi", "values"))
        if has_file == has_table:
            raise ShadelabError("goniometric: give either 'filename' (an IES file) or the inline "
                                "table 'theta', 'phi' and 'values'")
        if has_file:
            path = mi.file_resolver().resolve(props.get("filename"))
            return ies.read(str(path))
        if not all(k in props for k in ("theta", "phi", "values")):
            raise ShadelabError("goniometric: an inline table needs all of 'theta', 'phi' and 'values'")
        return ies.from_strings(props.get("theta"), props.get("phi"), props.get("values"),
                                where="goniometric inline table")

    def _cell(self, d_local):
        """The table cell holding a local direction: (theta, phi, i, j, inside)."""
        theta, phi = _angles(d_local)
        inside = (theta >= self.m_theta_range[0]) & (theta <= self.m_theta_range[1])
        i = _interval(self.m_theta, self.m_n_theta, theta)
        j = _interval(self.m_phi, self.m_n_phi, phi)
        return theta, phi, i, j, inside

    def local_intensity(self, d_local):
        """I(d) / intensity: the bilinearly interpolated table in a local direction."""
        theta, phi, i, j, inside = self._cell(d_local)
        node = pl.lookup
        t = (theta - node(self.m_theta, i)) / dr.maximum(node(self.m_theta, i + 1) - node(self.m_theta, i), 1e-12)
        u = (phi - node(self.m_phi, j)) / dr.maximum(node(self.m_phi, j + 1) - node(self.m_phi, j), 1e-12)
        t, u = dr.clip(t, 0.0, 1.0), dr.clip(u, 0.0, 1.0)
        row, n = j * self.m_n_theta + i, self.m_n_theta
        value = dr.lerp(dr.lerp(node(self.m_values, row), node(self.m_values, row + 1), t),
                        dr.lerp(node(self.m_values, row + n), node(self.m_values, row + n + 1), t), u)
        return dr.select(inside, value, 0.0)

    def local_pdf(self, d_local):
        _, _, i, j, inside = self._cell(d_local)
        cell = j * (self.m_n_theta - 1) + i
        density = self.m_cells.eval_pmf_normalized(cell) / \
            dr.maximum(pl.lookup(self.m_cell_solid_angle, cell), 1e-30)
        return dr.select(inside, density, 0.0)

    def sample_local(self, u):
        """A cell by its flux, then a direction uniform in its solid angle."""
        cell, u_reused = self.m_cells.sample_reuse(u.x)
        i, j = cell % (self.m_n_theta - 1), cell // (self.m_n_theta - 1)
        cos_theta = dr.lerp(pl.lookup(self.m_cos_theta, i), pl.lookup(self.m_cos_theta, i + 1), u_reused)
        phi = dr.lerp(pl.lookup(self.m_phi, j), pl.lookup(self.m_phi, j + 1), u.y)
        sin_theta = dr.sqrt(dr.maximum(1.0 - dr.square(cos_theta), 0.0))
        sin_phi, cos_phi = dr.sincos(phi)
        d_local = mi.Vector3f(sin_theta * cos_phi, -sin_theta * sin_phi, cos_theta)
        return d_local, self.local_intensity(d_local), self.local_pdf(d_local)

    def to_string(self):
        return f"Goniometric[{self.m_n_theta} x {self.m_n_phi} table, intensity={self.m_intensity}]"


PLUGINS = {"goniometric": Goniometric}
