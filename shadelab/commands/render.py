"""``shadelab render``: render a scene to OUT.exr (linear float32) and OUT.png (sRGB).

By default the effects planner (shadelab/planner.py) runs first: the scene is rendered with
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
    sweep = parser.add_argument_group("sweep (shadelab.sweep): every combination, on Dask, -o is a folder")
    sweep.add_argument("--sweep", action="append", metavar="NAME=V1,V2,...",
                       help="render each value of a scene parameter (as -D sets it); repeat to combine")
    sweep.add_argument("--workers", type=positive_int, help="local Dask worker processes (default: the cores)")
    sweep.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786")


def default_output(scene_spec: str) -> str:
    name = os.path.splitext(os.path.basename(scene_spec))[0]
    return os.path.join("out", name)


def load_for_render(args, defines) -> tuple[object, str, str]:
    """(scene, variant, note for the summary line): planned unless --full."""
    variant = activate(args)
    if args.full or args.deferred:        # deferred shading replaces the integrator anyway
        source = planner.Source(args.scene, defines)
        scene = source.load()
        if scene.integrator() is None:        # a dict scene without one: Mitsuba's XML default
            scene = source.load(planner.IntegratorChange(type="path"))
        return scene, variant, "full (no plan)"
    planned = planner.plan_scene(args.scene, defines, args.variant)
    plan = planned.plan
    scene = planned.source.load(plan.change) if plan.change else planned.scene
    return scene, plan.variant, planner.summary_suffix(plan)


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
    if args.sweep:
        from .. import sweep
        return sweep.run_command(args, defines, resolution)
    stem = imageio.output_stem(args.output or default_output(args.scene))
    imageio.check_writable(stem)                  # fail before a long render, not after
    scene, variant, note = load_for_render(args, defines)
    if resolution:
        scenes.set_resolution(scene, *resolution)
    if args.deferred:
        result, outputs = _render_deferred(scene, stem, args)
        note = "deferred: " + note
    else:
        result = pipeline.render(scene, spp=args.spp, seed=args.seed)
        outputs = imageio.write_image(stem, result.image)
    print(pipeline.summary_line(os.path.basename(stem), result, variant, outputs) + "; " + note)
    return 0
