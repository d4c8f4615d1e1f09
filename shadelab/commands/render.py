"""``shadelab render``: render a scene to OUT.exr (linear float32) and OUT.png (sRGB).

By default the effects planner (shadelab/planner/) runs first: the scene is rendered with
only the light transport it can show, and the summary line names every reduction. ``--full``
renders exactly what the scene file says.
"""
from __future__ import annotations

import os

from .. import imageio, planner, render as pipeline, scenes
from ._common import activate, add_scene_arguments, parse_defines, parse_resolution, positive_int

NAME = "render"
HELP = "render a scene (XML, Python or shipped name) to EXR and PNG"


def add_arguments(parser) -> None:
    add_scene_arguments(parser)
    parser.add_argument("-o", "--output", help="output path without extension "
                        "(default out/<scene name>); writes .exr and .png")
    parser.add_argument("--spp", type=positive_int, help="samples per pixel (default: the scene's)")
    parser.add_argument("--res", help="film resolution WIDTHxHEIGHT (default: the scene's)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--full", action="store_true",
                        help="render exactly what the scene file says (no effects plan)")
    parser.add_argument("--deferred", action="store_true",
                        help="deferred shading: a G-buffer pass, then local lighting per pixel; "
                             "also writes the G-buffer layers (OUT_gbuffer.exr and pictures)")


def default_output(scene_spec: str) -> str:
    name = os.path.splitext(os.path.basename(scene_spec))[0]
    return os.path.join("out", name)


def load_for_render(args, defines) -> tuple[object, object, str, str]:
    """(scene, integrator to render it with or None for its own, variant, note for the
    summary line): planned unless --full. The planned integrator is loaded alone, so the
    scene is loaded once."""
    variant = activate(args)
    if args.full or args.deferred:        # deferred shading replaces the integrator anyway
        import mitsuba as mi
        scene = scenes.load_scene(args.scene, defines)
        # A dict scene without one: Mitsuba's XML default.
        integrator = mi.load_dict({"type": "path"}) if scene.integrator() is None else None
        return scene, integrator, variant, "full (no plan)"
    planned = planner.plan_scene(args.scene, defines, args.variant)
    return planned.scene, planned.integrator(), planned.plan.variant, planner.summary_suffix(planned.plan)


def _render_deferred(scene, stem, args):
    """Deferred shading (shadelab/deferred.py); spp 1 means one sample at each pixel centre."""
    import time
    from .. import deferred
    spp = args.spp or 1
    start = time.perf_counter()
    layers = deferred.render_deferred(scene, spp=spp, seed=args.seed)
    seconds = time.perf_counter() - start
    outputs = deferred.write_gbuffer(stem, layers)
    h, w = layers["image"].shape[:2]
    return pipeline.RenderResult(layers["image"], spp, seconds, 1, w, h), outputs


def run(args) -> int:
    defines = parse_defines(args.defines)
    resolution = parse_resolution(args.res)
    stem = imageio.output_stem(args.output or default_output(args.scene))
    imageio.check_writable(stem)                  # fail before a long render, not after
    scene, integrator, variant, note = load_for_render(args, defines)
    if resolution:
        scenes.set_resolution(scene, *resolution)
    if args.deferred:
        result, outputs = _render_deferred(scene, stem, args)
        note = "deferred: " + note
    else:
        result = pipeline.render(scene, spp=args.spp, seed=args.seed, integrator=integrator)
        outputs = imageio.write_image(stem, result.image)
    print(pipeline.summary_line(os.path.basename(stem), result, variant, outputs) + "; " + note)
    return 0
