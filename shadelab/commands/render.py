"""``shadelab render``: render a scene to OUT.exr (linear float32) and OUT.png (sRGB).

Every argument is checked before the scene is loaded, and the memory the render needs
before it starts (shadelab/memory.py). An output path that is a folder (``-o renders/``)
gets the scene's name inside it. The outputs of one render are committed as a unit
(shadelab/imageio.py): SIGINT or SIGTERM leaves all of them or none, and no temporary file.

By default the effects planner (shadelab/planner/) runs first: the scene is rendered with
only the light transport it can show, and the summary line names every reduction. ``--full``
renders exactly what the scene file says.
"""
from __future__ import annotations

import os

from .. import imageio, memory, planner, render as pipeline, scenes, validate
from ..errors import ShadelabError
from .options import (UINT32_MAX, activate, add_plan_arguments, add_scene_arguments, bounded_int,
                      parse_defines, parse_resolution, positive_int, run_interruptible, seed_int)

NAME = "render"
HELP = "render a scene (XML, Python or shipped name) to EXR and PNG"


def add_arguments(parser) -> None:
    add_scene_arguments(parser)
    parser.add_argument("-o", "--output", help="output path without extension "
                        "(default out/<scene name>); writes .exr and .png; a folder (existing, "
                        "or ending in /) gets <scene name>.exr/.png inside it")
    parser.add_argument("--spp", type=bounded_int(1, UINT32_MAX),
                        help="samples per pixel, 1 to 2^32-1 (default: the scene's)")
    parser.add_argument("--res", help="film resolution WIDTHxHEIGHT (default: the scene's)")
    parser.add_argument("--seed", type=seed_int, default=0, help="random seed, 0 to 2^32-1 (default 0)")
    parser.add_argument("--full", action="store_true",
                        help="render exactly what the scene file says (no effects plan)")
    add_plan_arguments(parser)
    parser.add_argument("--deferred", action="store_true",
                        help="deferred shading: a G-buffer pass, then local lighting per pixel; "
                             "also writes the G-buffer layers (OUT_gbuffer.exr and pictures)")
    sweep = parser.add_argument_group("sweep (shadelab.sweep): every combination, on Dask, -o is a folder")
    sweep.add_argument("--sweep", action="append", metavar="NAME=V1,V2,...",
                       help="render each value of a scene parameter (as -D sets it); repeat to combine")
    sweep.add_argument("--workers", type=positive_int, help="local Dask worker processes (default: the cores)")
    sweep.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786")


def scene_name(scene_spec: str) -> str:
    return os.path.splitext(os.path.basename(scene_spec.rstrip("/" + os.sep)))[0]


def default_output(scene_spec: str) -> str:
    return os.path.join("out", scene_name(scene_spec))


def output_stem(args) -> str:
    """The outputs' path without extension: -o (a folder gets the scene's name), or out/<name>."""
    path = imageio.output_in_folder(args.output, scene_name(args.scene)) if args.output else None
    return imageio.output_stem(path or default_output(args.scene))


def render_size(scene, args, defines) -> tuple[int, int, int]:
    """(width, height, spp) of the render; a scene whose parameters leave none is refused."""
    sensor = scene.sensors()[0]
    width, height = sensor.film().crop_size()
    spp = args.spp or sensor.sampler().sample_count()
    given = " ".join(f"-D {k}={v}" for k, v in defines.items())
    after = f" (after {given})" if given else ""
    if spp < 1:
        raise ShadelabError(f"{args.scene}: the scene's sampler takes {spp} samples per pixel{after}; "
                            "give a positive sample count (e.g. --spp 16)")
    if width < 1 or height < 1:
        raise ShadelabError(f"{args.scene}: the scene's film is {width}x{height}{after}; "
                            "give a positive size (e.g. --res 320x240)")
    return int(width), int(height), int(spp)


def load_for_render(args, defines) -> tuple[object, object, str, str]:
    """(scene, integrator to render it with or None for its own, variant, note for the
    summary line): planned unless --full. The planned integrator is loaded alone, so the
    scene is loaded once."""
    with imageio.signals_deferred():           # never interrupt Dr.Jit's native imports
        variant = activate(args)
    imageio.check_interrupted()
    if args.full or args.deferred:        # deferred shading replaces the integrator anyway
        import mitsuba as mi
        scene = scenes.load_scene(args.scene, defines)
        # A dict scene without one: Mitsuba's XML default.
        integrator = mi.load_dict({"type": "path"}) if scene.integrator() is None else None
        return scene, integrator, variant, "full (no plan)"
    planned = planner.plan_scene(args.scene, defines, args.variant, upgrade=not args.no_upgrade)
    return planned.scene, planned.integrator(), planned.plan.variant, planner.summary_suffix(planned.plan)


def _render_deferred(scene, stem, args, spp):
    """Deferred shading (shadelab/deferred.py); spp 1 means one sample at each pixel centre."""
    import time
    from .. import deferred
    start = time.perf_counter()
    layers = deferred.render_deferred(scene, spp=spp, seed=args.seed)
    seconds = time.perf_counter() - start
    outputs = deferred.write_gbuffer(stem, layers)
    h, w = layers["image"].shape[:2]
    return pipeline.RenderResult(layers["image"], spp, seconds, 1, w, h), outputs


def run(args) -> int:
    return run_interruptible(_run, args)


def _run(args) -> int:
    defines = parse_defines(args.defines)
    resolution = parse_resolution(args.res)
    if args.sweep:
        from .. import sweep
        return sweep.run_command(args, defines, resolution)
    stem = output_stem(args)
    from ..deferred import output_suffixes
    imageio.check_writable(stem, output_suffixes() if args.deferred else (".exr", ".png"))
    if resolution:                 # a film that cannot fit is refused before anything loads
        memory.passes_that_fit(*resolution, args.spp or 1, what=f"--res {args.res}", deferred=args.deferred)
    outputs = []
    try:
        scene, integrator, variant, note = load_for_render(args, defines)
        imageio.check_interrupted()
        validate.check_scene(scene)               # built-in plugins' NaN / negative light
        if resolution:
            scenes.set_resolution(scene, *resolution)
        width, height, spp = render_size(scene, args, defines)
        what = f"--res {args.res}" if resolution else f"{args.scene} ({width}x{height}, {spp} spp)"
        if args.deferred:
            spp = args.spp or 1
            memory.passes_that_fit(width, height, spp, what=what, deferred=True)
            result, outputs = _render_deferred(scene, stem, args, spp)
            note = "deferred: " + note
        else:
            pass_spp = memory.passes_that_fit(width, height, spp, what=what)
            result = pipeline.render(scene, spp=spp, seed=args.seed, pass_spp=pass_spp,
                                     integrator=integrator)
            outputs = imageio.write_image(stem, result.image)
        print(pipeline.summary_line(os.path.basename(stem), result, variant, outputs) + "; " + note)
    except imageio.Interrupted as e:
        e.written = e.written or list(outputs)
        raise
    return 0
