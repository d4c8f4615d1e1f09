"""goniometric: flux against the files' lumens, sampling, interpolation, seams, hard tables."""
import math
import os

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from light_checks import (chi2_ray_directions, irradiance, ray_flux, render, sampled_rays,
                          small_scene)
from shadelab.plugins.emitters import goniometric, ies

IES_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "scenes", "ies"))
FILES = ["downlight_axial", "batwing_quadrant", "wallwash_bilateral", "asymmetric_none"]


def from_file(name, **extra):
    return dict({"type": "goniometric", "filename": os.path.join(IES_DIR, f"{name}.ies")}, **extra)


def inline(theta, phi, values, **extra):
    return dict({"type": "goniometric", "theta": theta, "phi": phi, "values": values}, **extra)


def local_dirs(theta_deg, phi_deg):
    """Local directions for (theta from +z, phi counter-clockwise from +x toward -y)."""
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack([np.sin(t) * np.cos(p), -np.sin(t) * np.sin(p), np.cos(t)], -1)


def intensity(light, theta_deg, phi_deg):
    """I at unit distance from a light at the origin (to_world = identity)."""
    value, _, _ = irradiance(light, local_dirs(theta_deg, phi_deg))
    return value[:, 0]


@pytest.mark.parametrize("name", FILES)
def test_table_flux_matches_file_lumens(name):
    # The files tabulate formulas whose exact flux is their lumens (see their [_FORMULA]).
    photometry = ies.read(os.path.join(IES_DIR, f"{name}.ies"))
    assert goniometric.table_flux(photometry) == pytest.approx(photometry.lumens, rel=4e-3)


@pytest.mark.parametrize("name", FILES)
def test_sample_ray_flux_matches_table(name):
    mean, err = ray_flux(from_file(name, scale=0.5), n=1 << 19)
    expected = 0.5 * goniometric.table_flux(ies.read(os.path.join(IES_DIR, f"{name}.ies")))
    assert abs(mean - expected) <= 4 * err + 1e-4 * expected


@pytest.mark.parametrize("name", FILES)
def test_chi2_sample_ray(name):
    passed, log = chi2_ray_directions(from_file(name), ires=16)
    assert passed, log


def test_values_at_nodes_and_between_them():
    # wallwash: 400 (1 + 0.6 cos phi) sin^2 theta at 10 x 22.5 degree nodes (stored / 2, x 2).
    light = from_file("wallwash_bilateral")
    at_nodes = intensity(light, [90, 40, 90, 40], [0, 45, 337.5, 315])
    formula = 400 * (1 + 0.6 * np.cos(np.radians([0, 45, 22.5, 45]))) * np.sin(np.radians([90, 40, 90, 40])) ** 2
    assert np.allclose(at_nodes, formula, rtol=2e-3)
    # Half way between nodes in theta and in phi: the mean of the neighbours (bilinear).
    mid = intensity(light, [45, 90], [45, 11.25])
    assert mid[0] == pytest.approx(0.5 * sum(intensity(light, [40, 50], [45, 45])), rel=1e-4)
    assert mid[1] == pytest.approx(0.5 * sum(intensity(light, [90, 90], [0, 22.5])), rel=1e-4)


@pytest.mark.parametrize("name,seams", [("batwing_quadrant", [0, 90, 180, 270, 360]),
                                        ("wallwash_bilateral", [0, 180, 360]),
                                        ("asymmetric_none", [0, 360])])
def test_continuous_across_symmetry_seams(name, seams):
    light = from_file(name)
    theta = np.tile(np.linspace(2, 178, 45), len(seams))
    phi = np.repeat(np.asarray(seams, dtype=float), 45)
    eps = 1e-2
    before, after = intensity(light, theta, phi - eps), intensity(light, theta, phi + eps)
    scale = intensity(light, theta, phi).max()
    assert np.max(np.abs(before - after)) < 2e-3 * scale


@pytest.mark.parametrize("name", FILES)
def test_continuous_at_the_poles(name):
    light = from_file(name)
    phi = np.linspace(0, 360, 73)
    for pole in (0.0, 180.0):
        near = intensity(light, np.full_like(phi, abs(pole - 1e-3)), phi)
        assert np.ptp(near) <= 1e-3 * max(near.max(), 1.0)


def test_mirrored_quadrants_agree():
    light = from_file("batwing_quadrant")
    theta, phi = np.full(4, 57.0), np.array([33.0, 180 - 33.0, 180 + 33.0, 360 - 33.0])
    values = intensity(light, theta, phi)
    assert np.allclose(values, values[0], rtol=1e-5)


def test_zero_outside_the_vertical_range():
    values = intensity(from_file("downlight_axial"), [10, 89.9, 90.5, 135, 179], [0, 0, 0, 0, 0])
    assert values[0] > 0 and np.all(values[2:] == 0)


def test_one_nonzero_entry():
    # Zeros everywhere but at (theta 40, phi 90): light only in the four cells around it.
    values = np.zeros((5, 10))
    values[2, 4] = 50.0
    light = inline(" ".join(str(t) for t in range(0, 91, 10)), "0 45 90 135 180",
                   " ".join(f"{v:g}" for v in values.ravel()))
    mean, err = ray_flux(light, n=1 << 18)
    expected = goniometric.table_flux(ies.from_strings(light["theta"], light["phi"], light["values"]))
    assert abs(mean - expected) <= 4 * err + 1e-4 * expected
    # Histogram of sampled directions over the table cells against pdf x cell solid angle
    # (mitsuba.chi2's grid cannot resolve such hard cell edges).
    from scipy import stats
    _, d, w = sampled_rays(light, n=1 << 18)
    theta = np.degrees(np.arccos(np.clip(d[:, 2], -1, 1)))
    phi = np.degrees(np.arctan2(-d[:, 1], d[:, 0])) % 360
    assert np.all(np.isfinite(w)) and np.all(w >= 0)
    theta_edges, phi_edges = np.arange(0, 91, 10.0), np.arange(0, 361, 45.0)
    counts, _, _ = np.histogram2d(theta, phi, bins=[theta_edges, phi_edges])
    centres = np.meshgrid(theta_edges[:-1] + 5, phi_edges[:-1] + 22.5, indexing="ij")
    pdf = np.array(mi.load_dict(light).pdf_ray_direction(mi.Vector3f(local_dirs(*centres).reshape(-1, 3).T)))
    solid_angle = np.outer(-np.diff(np.cos(np.radians(theta_edges))), np.radians(np.diff(phi_edges)))
    expected = pdf.reshape(counts.shape) * solid_angle
    assert expected.sum() == pytest.approx(1.0, rel=1e-5)
    assert np.count_nonzero(expected) == 8 and np.all(counts[expected == 0] == 0)
    nonzero = expected > 0
    assert stats.chisquare(counts[nonzero], expected[nonzero] * len(theta)).pvalue > 1e-3


def test_one_angle_table_equals_cosspot():
    # I = cos(theta) tabulated at 1 degree is the n = 1, 90-degree cosspot (up to interpolation).
    theta = np.arange(0, 91, 1.0)
    table = inline(" ".join(f"{t:g}" for t in theta), "0", " ".join(f"{v:.7f}" for v in np.cos(np.radians(theta))))
    spot = {"type": "cosspot", "exponent": 1, "cutoff_angle": 90}
    t, p = np.random.default_rng(0).uniform(0, 89, 200), np.random.default_rng(1).uniform(0, 360, 200)
    assert np.allclose(intensity(table, t, p), intensity(spot, t, p), atol=1e-4)
    assert ray_flux(table)[0] == pytest.approx(math.pi, rel=1e-3)


def test_inverse_square_law_and_aiming():
    light = from_file("downlight_axial", position=[0, 0, 3], target=[0, 0, 0])
    dist = np.array([0.5, 1.0, 2.0, 3.0])
    value, value2, _ = irradiance(light, np.stack([np.zeros(4), np.zeros(4), 3 - dist], 1))
    assert np.allclose(value[:, 0], 1000 / dist ** 2, rtol=1e-4)
    assert np.allclose(value2, value, rtol=1e-5)
    above, _, _ = irradiance(light, [[0, 0, 4]])
    assert np.all(above == 0)


def test_receiver_at_light_is_finite():
    value, value2, ds = irradiance(from_file("batwing_quadrant", position=[1, 1, 1]), [[1, 1, 1]])
    assert np.all(value == 0) and np.all(np.isfinite(value2)) and np.all(np.isfinite(np.array(ds.d)))


def test_is_a_delta_light():
    light = mi.load_dict(from_file("downlight_axial"))
    assert mi.has_flag(light.flags(), mi.EmitterFlags.DeltaPosition)
    ps, w = light.sample_position(0.0, mi.Point2f(0.5))
    assert dr.all(ps.delta) and dr.all(w == 1)


def test_units_and_scale():
    base = intensity(from_file("downlight_axial"), [20], [0])[0]
    watts = intensity(from_file("downlight_axial", units="watts", scale=2.0), [20], [0])[0]
    assert watts == pytest.approx(2 * base / 683, rel=1e-6)


def test_ptracer_matches_path_tracer():
    light = from_file("batwing_quadrant", position=[0, 0, 2.5], scale=0.01)
    ref = render(small_scene(light, "path"), spp=64)
    pt = render(small_scene(light, "ptracer"), spp=256)
    assert np.all(np.isfinite(pt)) and pt.mean() == pytest.approx(ref.mean(), rel=0.02)


def test_spectral_variant(variant):
    variant("llvm_ad_spectral")
    light = from_file("asymmetric_none", position=[0, 0, 2.5], scale=0.01,
                      intensity={"type": "d65"})
    image = render(small_scene(light, "path"), spp=4)
    assert np.all(np.isfinite(image)) and image.mean() > 0


@pytest.mark.parametrize("props,message", [
    ({"theta": "0 90", "phi": "0", "values": "1 1", "filename": "x.ies"}, "either 'filename'"),
    ({"theta": "0 90", "phi": "0"}, "needs all of 'theta', 'phi' and 'values'"),
    ({"theta": "0 90", "phi": "0", "values": "0 0"}, "no positive candela"),
    ({"filename": "missing.ies"}, "cannot read IES file"),
    ({"theta": "0 90", "phi": "0", "values": "1 1", "units": "lux"}, "units = 'lux' is unknown"),
])
def test_bad_input_gives_clear_errors(props, message):
    with pytest.raises(Exception, match=message):
        mi.load_dict(dict({"type": "goniometric"}, **props))
