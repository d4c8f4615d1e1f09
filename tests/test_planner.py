"""The effects planner: pure decisions on hand-made facts, inspection of real scenes, each
reduction rendered planned vs full (within the Monte-Carlo noise of two full renders), hard
cases, golden plans of every shipped scene, and the plan/render commands."""
import json
import os

import numpy as np
import pytest

from conftest import shared_path
from shadelab import cli, meshes, planner, scenes
from shadelab.commands import plan as plan_command

DATA = os.path.join(os.path.dirname(__file__), "data")
GOLDEN = os.path.join(os.path.dirname(__file__), "golden", "plans")


def data(name):
    return os.path.join(DATA, f"planner_{name}.xml")


def sphere(name="ball", **kw):
    kw = {"closed": True, "convex": True, "lobes": frozenset({"diffuse"}),
          "bbox": ((-1, -1, -1), (1, 1, 1)), **kw}
    return planner.ShapeFacts(name, "sphere", **kw)


def floor(name="floor", **kw):
    kw = {"planar": True, "lobes": frozenset({"diffuse"}), "plane": ((0, -1, 0), (0, 1, 0)),
          "bbox": ((-5, -1, -5), (5, -1, 5)), **kw}
    return planner.ShapeFacts(name, "rectangle", **kw)


ENV = planner.EmitterFacts("env", "constant", infinite=True)
POINT = planner.EmitterFacts("lamp", "point", delta=True, small=True)


def facts(shapes, emitters, integrator="path", **kw):
    return planner.SceneFacts(shapes=shapes, emitters=emitters,
                              integrator=planner.IntegratorFacts(integrator), **kw)


# --- decisions (pure) ---------------------------------------------------------------

def test_single_convex_object_needs_direct_light_only_and_no_shadows():
    plan = planner.decide(facts([sphere()], [POINT]))
    assert plan.golden()["transport"] == "direct" and plan.golden()["shadows"] == "off"
    assert plan.change == planner.IntegratorChange(type="local", keep=("hide_emitters",),
                                                   set=(("shadows", False),))
    assert plan.reductions == ["transport", "shadows"]
    with_env = planner.decide(facts([sphere()], [ENV, POINT]))
    assert with_env.reductions == ["transport"] and with_env.golden()["shadows"] == "traced anyway"


def test_sphere_on_floor_interreflects_and_shadows():
    plan = planner.decide(facts([sphere(), floor()], [POINT]))
    g = plan.golden()
    assert g["interreflection"] == "unbounded" and g["transport"] == "path" and g["shadows"] == "traced"
    assert plan.change is None


def test_surface_behind_a_one_sided_plane_is_not_lit_by_it():
    below = sphere(bbox=((-1, -4, -1), (1, -2, 1)))
    plan = planner.decide(facts([below, floor()], [ENV]))
    assert plan.golden()["interreflection"] == "none"
    assert plan.golden()["shadows"] == "traced"       # the floor still blocks the environment


def test_black_shapes_do_not_reflect_but_two_sided_closed_shapes_see_themselves():
    lamp = floor("lamp", black=True, emitter=True)
    assert planner.decide(facts([sphere(), lamp], [ENV])).golden()["interreflection"] == "none"
    inside = sphere(two_sided=True)
    assert planner.decide(facts([inside], [POINT])).golden()["interreflection"] == "unbounded"


def test_delta_lobes_keep_direct_with_shadow_rays():
    mirror = sphere(lobes=frozenset({"delta"}))
    plan = planner.decide(facts([mirror], [ENV]))
    assert plan.golden()["shadows"] == "traced anyway" and plan.change.type == "direct"


def test_glass_on_floor_under_point_light_reports_missing_caustic():
    glass = sphere(lobes=frozenset({"delta", "transmission"}))
    assert planner.decide(facts([glass, floor()], [POINT])).golden()["caustics"] == "missing"


def test_glass_under_a_small_area_light_reports_noisy_caustic():
    glass = sphere(lobes=frozenset({"delta", "transmission"}))
    bulb = planner.EmitterFacts("bulb", "area", shape="bulb", small=True)
    caustics = planner.decide(facts([glass, floor()], [bulb])).decision("caustics")
    assert caustics.decision == "noisy" and "fireflies" in caustics.reason


def test_environment_importance_sampling_only_for_a_textured_map():
    assert planner.decide(facts([sphere()], [ENV])).golden()["env_sampling"] == "uniform"
    probe = planner.EmitterFacts("probe", "envmap", infinite=True, constant=False)
    assert planner.decide(facts([sphere()], [probe])).golden()["env_sampling"] == "importance"


def test_aovs_only_when_asked():
    assert planner.decide(facts([sphere()], [ENV])).golden()["aovs"] == "none"
    f = facts([sphere()], [ENV], integrator="aov")
    f.integrator.aovs = ("dd.y:depth",)
    plan = planner.decide(f)
    assert plan.golden()["aovs"] == "asked" and plan.change is None


def test_no_emitters_is_black_and_traces_nothing():
    plan = planner.decide(facts([sphere()], []))
    assert plan.golden()["lights"] == "none" and "black" in plan.decision("lights").reason
    assert plan.change.set == (("max_depth", 0),)


def test_local_ambient_lights_a_scene_without_emitters():
    f = facts([sphere()], [], integrator="local")
    f.integrator.ambient = True
    plan = planner.decide(f)
    assert plan.golden()["lights"] == "ambient only" and ("max_depth", 0) not in plan.change.set


def test_volpath_without_media_becomes_path_but_media_keep_it():
    plan = planner.decide(facts([sphere(), floor()], [POINT], integrator="volpath"))
    assert plan.change.type == "path" and plan.golden()["media"] == "dropped"
    kept = planner.decide(facts([sphere(), floor()], [POINT], integrator="path", media=("ball interior",)))
    assert kept.golden()["media"] == "ignored by path" and any("media" in k for k in kept.kept)


def test_unknown_integrator_is_left_alone():
    f = facts([sphere()], [ENV], integrator="my_plugin")
    f.integrator.known = False
    plan = planner.decide(f)
    assert plan.change is None and plan.golden()["transport"] == "as written"
    assert "not one the planner knows" in plan.decision("transport").reason


def test_explicit_variant_is_kept_and_reported():
    f = facts([sphere()], [ENV], requested_variant="llvm_ad_spectral")
    plan = planner.decide(f)
    assert plan.variant == "llvm_ad_spectral" and "llvm_ad_rgb" in plan.kept[0]
    spectral = facts([sphere()], [ENV], source=planner.SourceFacts(spectral=("blackbody 'x'",)))
    assert planner.decide(spectral).variant == "llvm_ad_spectral"
    polar = facts([sphere()], [ENV], source=planner.SourceFacts(polarising=("polarizer bsdf",)))
    assert planner.decide(polar).variant == "llvm_ad_spectral_polarized"


def test_spectral_inputs_found_in_xml_and_dict():
    import xml.etree.ElementTree as ET
    xml = ET.fromstring('<scene><bsdf type="diffuse"><spectrum name="reflectance" value="400:0.1, 700:0.9"/>'
                        '</bsdf><bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>'
                        '<bsdf type="roughconductor"><string name="material" value="Au"/></bsdf></scene>')
    assert planner.spectral_in_xml(xml).spectral == ("wavelength:value spectrum 'reflectance'",
                                                     "conductor material Au")
    d = {"type": "scene", "e": {"type": "point", "intensity": {"type": "blackbody", "temperature": 3000}},
         "b": {"type": "polarizer"}}
    found = planner.spectral_in_dict(d)
    assert found.spectral == ("blackbody 'intensity'",) and found.polarising == ("polarizer bsdf",)


def _write_tensor_file(path, fields):
    """A Mitsuba tensor file (the container of RGL .bsdf data) holding float32 ``fields``.

    Written by hand: Mitsuba's Python API reads tensor files but cannot write them.
    """
    import struct
    head = b"tensor_file\0" + struct.pack("<BBI", 1, 0, len(fields))
    entries = [(name.encode(), np.ascontiguousarray(a, "<f4")) for name, a in fields.items()]
    size = len(head) + sum(13 + len(n) + 8 * a.ndim for n, a in entries)
    offset, table, blobs = -(-size // 8) * 8, b"", b""
    for n, a in entries:
        table += struct.pack("<H", len(n)) + n + struct.pack("<HBQ", a.ndim, 10, offset + len(blobs))
        table += struct.pack(f"<{a.ndim}Q", *a.shape)
        blobs += a.tobytes() + b"\0" * (-a.nbytes % 8)
    path.write_bytes(head + table + b"\0" * (offset - size) + blobs)


def test_spectral_measured_data_plans_spectral(tmp_path):
    _write_tensor_file(tmp_path / "paint_spec.bsdf", {"wavelengths": np.array([400.0, 700.0]),
                                                      "spectra": np.zeros((1, 2, 2))})
    scene = tmp_path / "scene.xml"
    scene.write_text('<scene version="3.0.0"><bsdf type="measured">'
                     '<string name="filename" value="paint_spec.bsdf"/></bsdf></scene>')
    found = ("spectral measured data paint_spec.bsdf",)
    assert planner.Source(str(scene)).facts().spectral == found
    d = {"type": "scene", "b": {"type": "measured", "filename": "paint_spec.bsdf"}}
    assert planner.spectral_in_dict(d, str(tmp_path)).spectral == found
    assert planner.decide(facts([sphere()], [ENV], source=planner.SourceFacts(found))).variant == "llvm_ad_spectral"


def test_rgb_measured_data_stays_rgb():
    import xml.etree.ElementTree as ET
    path = shared_path("rgl", "paper_white_rgb.bsdf")
    root = ET.fromstring(f'<scene><bsdf type="measured"><string name="filename" value="{path}"/></bsdf></scene>')
    assert planner.spectral_in_xml(root).spectral == ()


# --- geometry --------------------------------------------------------------------------

def _cube():
    p = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    return p, f


def test_cube_is_closed_convex_and_encloses_its_centre():
    p, f = _cube()
    assert meshes.mesh_topology(p, f) == (True, True, False)
    assert meshes.point_in_mesh([0.1, 0.2, 0.3], p, f) and not meshes.point_in_mesh([2, 0, 0], p, f)


def test_dented_cube_is_closed_not_convex_and_open_quad_is_planar():
    p, f = _cube()
    dented = p.copy()
    dented[7] *= 0.2
    assert meshes.mesh_topology(dented, f) == (True, False, False)
    assert meshes.mesh_topology(p, f[:2]) == (False, False, True)


def test_inspection_of_a_loaded_scene():
    import mitsuba as mi
    scene = mi.load_file(data("volpath_no_media"))
    f = planner.inspect_scene(scene)
    by_id = {s.id: s for s in f.shapes}
    assert by_id["ball"].convex and by_id["ball"].closed and by_id["floor"].planar
    assert by_id["lamp"].black and by_id["lamp"].emitter and not by_id["ball"].black
    assert f.emitters[0].kind == "area" and f.emitters[0].shape == "lamp"
    assert f.integrator.type == "volpath" and f.integrator.max_depth == 4


# --- planned vs full renders -----------------------------------------------------------

def _render(scene, spp, seed):
    import mitsuba as mi
    return np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)


def _noise_check(source, change, spp=32):
    """(RMSE planned vs full, the RMSE the two estimators' own noise explains, mean).

    Two renders of each configuration with different seeds measure each one's noise:
    E[RMSE(a1, a2)^2] = 2 s_a^2, and without bias E[RMSE(p, f)^2] = s_p^2 + s_f^2.
    """
    full, planned = source.load(), source.load(change)
    f1, f2 = _render(full, spp, 1), _render(full, spp, 2)
    p1, p2 = _render(planned, spp, 3), _render(planned, spp, 4)
    rmse = lambda a, b: float(np.sqrt(np.mean((a - b) ** 2)))
    expected = np.sqrt((rmse(f1, f2) ** 2 + rmse(p1, p2) ** 2) / 2)
    return rmse(p1, f1), float(expected), float(f1.mean())


@pytest.mark.parametrize("name,reductions", [
    ("sphere_points", ["transport", "shadows"]),
    ("sphere_env", ["transport"]),
    ("mirror_envmap", ["transport"]),
    ("volpath_no_media", ["media"]),
    ("fog_noop", ["fog"]),
    ("dark", ["transport"]),
])
def test_reduction_keeps_the_image_within_noise(name, reductions, variant):
    planned = planner.plan_scene(data(name))
    assert planned.plan.reductions == reductions
    diff, noise, mean = _noise_check(planned.source, planned.plan.change)
    assert diff <= 1.5 * noise + 1e-3 * max(mean, 1e-3), (diff, noise)


def test_noise_check_detects_a_wrong_reduction():
    source = planner.Source(data("fog_noop"))
    diff, noise, _ = _noise_check(source, planner.IntegratorChange(unwrap_fog=True, type="direct"))
    assert diff > 1.5 * noise, "direct lighting drops the floor's light on the ball"


# --- hard cases ------------------------------------------------------------------------

def test_empty_scene_plans_a_black_image(tmp_path):
    path = tmp_path / "empty.py"
    path.write_text('"""Nothing at all."""\n'
                    'def scene():\n'
                    '    return {"type": "scene", "sensor": {"type": "perspective", '
                    '"film": {"type": "hdrfilm", "width": 8, "height": 8}}}\n')
    planned = planner.plan_scene(str(path))
    assert planned.plan.golden()["lights"] == "none"
    assert not _render(planned.source.load(planned.plan.change), 1, 0).any()


def test_only_an_environment_is_direct(tmp_path):
    path = tmp_path / "env.xml"
    path.write_text('<scene version="3.0.0"><sensor type="perspective"><film type="hdrfilm">'
                    '<integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>'
                    '<emitter type="constant"/></scene>')
    plan = planner.plan_scene(str(path)).plan
    assert plan.golden()["transport"] == "direct" and plan.golden()["interreflection"] == "none"


def test_camera_inside_closed_box_sees_no_environment():
    plan = planner.plan_scene(data("inside_box")).plan
    assert plan.golden()["env_sampling"] == "unused" and "inside closed shape box" in plan.decision(
        "interreflection").reason
    assert plan.golden()["interreflection"] == "unbounded"


def test_unknown_integrator_plugin_on_a_loaded_scene():
    import mitsuba as mi

    class Flat(mi.SamplingIntegrator):
        def sample(self, scene, sampler, ray, medium=None, active=True):
            return mi.Spectrum(1.0), active, []

    mi.register_integrator("planner_test_flat", lambda props: Flat(props))
    scene = mi.load_dict({"type": "scene", "integrator": {"type": "planner_test_flat"},
                          "sensor": {"type": "perspective"}, "s": {"type": "sphere"},
                          "e": {"type": "constant"}})
    plan = planner.decide(planner.inspect_scene(scene))
    assert plan.change is None and "not one the planner knows" in plan.decision("transport").reason


def test_blackbody_scene_plans_spectral(variant):
    plan = planner.plan_scene(data("blackbody")).plan
    assert plan.variant == "llvm_ad_spectral" and "blackbody" in plan.decision("colour").reason


def test_matpreview_plans_path_with_importance_sampled_probe():
    path = shared_path("scenes", "matpreview", "matpreview.xml")
    g = planner.plan_scene(path).plan.golden()
    assert g["transport"] == "path" and g["env_sampling"] == "importance" and g["interreflection"] == "unbounded"


def _sphere_under_a_lamp(tmp_path, integrator):
    path = tmp_path / "lamp.xml"
    path.write_text('<scene version="3.0.0">' + integrator + '<sensor type="perspective">'
                    '<transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/>'
                    '</transform><film type="hdrfilm"><integer name="width" value="8"/>'
                    '<integer name="height" value="8"/></film></sensor>'
                    '<shape type="sphere"><bsdf type="diffuse"/></shape>'
                    '<emitter type="point"><point name="position" x="2" y="2" z="3"/></emitter></scene>')
    return str(path)


def test_explicit_settings_the_plan_changes_are_reported(tmp_path):
    written = _sphere_under_a_lamp(tmp_path, '<integrator type="path"><integer name="max_depth" value="6"/>'
                                   '<boolean name="hide_emitters" value="true"/></integrator>')
    plan = planner.plan_scene(written).plan
    assert plan.change.type == "local"
    assert plan.changed == ["max_depth as written is dropped (path -> local(shadows=false))"]
    assert "changed: max_depth as written is dropped" in planner.format_table(plan)
    assert "; changed: max_depth as written" in planner.summary_suffix(plan)
    local = planner.plan_scene(_sphere_under_a_lamp(
        tmp_path, '<integrator type="local"><boolean name="shadows" value="true"/></integrator>')).plan
    assert local.changed == ["shadows as written -> false"]
    # Nothing written, nothing to report.
    assert planner.plan_scene(_sphere_under_a_lamp(tmp_path, '<integrator type="path"/>')).plan.changed == []


# --- golden plans of the shipped scenes -----------------------------------------------

def test_every_shipped_scene_has_a_golden_plan():
    missing = [i.name for i in scenes.list_scenes() if not os.path.exists(os.path.join(GOLDEN, i.name + ".json"))]
    assert not missing, f"no golden plan for {missing}: run `shadelab plan --write-golden tests/golden/plans`"


@pytest.mark.parametrize("info", scenes.list_scenes(), ids=lambda i: i.name)
def test_shipped_scene_matches_its_golden_plan(info, variant):
    path = os.path.join(GOLDEN, info.name + ".json")
    if not os.path.exists(path):
        pytest.fail(f"no golden plan for {info.name}: run `shadelab plan --write-golden tests/golden/plans`")
    with open(path) as f:
        assert plan_command.golden_plan(info.path) == json.load(f)


# --- commands ----------------------------------------------------------------------------

def test_plan_command_prints_table_with_pilot_costs(capsys):
    assert cli.main(["plan", data("sphere_points")]) == 0
    out = capsys.readouterr().out
    assert "transport" in out and "path -> direct lighting" in out and "ms/spp" in out
    assert "pilot" in out and "planned" in out


def test_render_names_reductions_and_full_renders_as_written(tmp_path, capsys):
    assert cli.main(["render", data("sphere_points"), "-o", str(tmp_path / "p"), "--spp", "4"]) == 0
    assert "plan: direct only (path -> direct), no shadow rays" in capsys.readouterr().out
    assert cli.main(["render", data("sphere_env"), "-o", str(tmp_path / "f"), "--spp", "4", "--full"]) == 0
    assert "full (no plan)" in capsys.readouterr().out
