"""The light scenes: each renders from its defaults; point vs directional agree where they should."""
import glob
import os

import mitsuba as mi
import numpy as np
import pytest

from checks import REPOSITORY
from conftest import shared_path

SCENES = os.path.join(REPOSITORY, "scenes")
LIGHT_SCENES = sorted(glob.glob(os.path.join(SCENES, "lights_*.xml")))
SMALL = {"width": "48", "height": "32", "spp": "8"}


def render_small(path, **params):
    scene = mi.load_file(path, **dict(SMALL, **params))
    return np.array(mi.render(scene, seed=0))


def test_every_light_type_has_a_scene():
    names = {os.path.basename(p)[len("lights_"):-len(".xml")] for p in LIGHT_SCENES}
    assert {"point", "directional", "spot_grid", "goniometric_wall", "area", "ibl", "ambient"} <= names


@pytest.mark.parametrize("path", LIGHT_SCENES, ids=lambda p: os.path.basename(p))
def test_scene_renders_from_defaults(path):
    with open(path) as f:
        assert f.readline().startswith("<!-- ")          # the description `shadelab scenes` lists
    image = render_small(path)
    assert np.all(np.isfinite(image)) and image.mean() > 1e-3


def test_point_falls_off_and_directional_does_not():
    params = {"width": "64", "height": "48", "spp": "16"}
    point = render_small(os.path.join(SCENES, "lights_point.xml"), **params)[..., 0]
    sun = render_small(os.path.join(SCENES, "lights_directional.xml"), **params)[..., 0]
    # The sun's brightest point is the sphere's Lambert peak, albedo / pi x irradiance.
    assert np.percentile(sun, 99.5) == pytest.approx(0.7 / np.pi * 1.6, rel=0.1)
    # On the floor's front edge, left and right: flat under the sun, 1/d^2 under the point
    # light (which stands to the right).
    left, right = (slice(42, 48), slice(0, 6)), (slice(42, 48), slice(58, 64))
    assert abs(sun[left].mean() / sun[right].mean() - 1) < 0.05
    assert point[right].mean() / point[left].mean() > 1.2


def test_spot_grid_shows_wider_cones_for_larger_cutoff_and_smaller_exponent():
    image = render_small(os.path.join(SCENES, "lights_spot_grid.xml"), width="96", height="64", spp="32")
    lit = image[..., 0] > 1e-3
    areas = [[lit[r * 32:(r + 1) * 32, c * 32:(c + 1) * 32].sum() for c in range(3)] for r in range(2)]
    for row in areas:
        assert row[0] > row[1] > row[2] > 0               # n = 1, 8, 50
    assert all(areas[1][c] > areas[0][c] for c in range(3))   # 45 vs 20 degrees


def test_ibl_with_a_real_probe():
    probe = shared_path("probes", "museum.exr")
    image = render_small(os.path.join(SCENES, "lights_ibl.xml"), probe=probe)
    assert np.all(np.isfinite(image)) and image.mean() > 1e-3
