"""``shadelab fit-image``: fit a BSDF to photographs (renders) of a known scene; writes JSON,
XML and a plot.

    shadelab fit-image sphere.xml --target photo.exr --bsdf mat --model disney -o fit.json

The k-th ``--target IMG.exr`` is seen by the scene's sensor k; ``--target OTHER.xml=IMG.exr``
is seen by sensor 0 of another scene (the same object under other lights). Fitted bitmap
textures are written next to the JSON, as the params name them. All the outputs are committed
as a unit (shadelab/imageio.py): a failure while writing them, SIGINT or SIGTERM leaves all
of them or none, and no temporary file.
"""
from __future__ import annotations

import json
import os

from .. import imageio
from ..errors import ShadelabError
from .options import check_output, parse_defines, positive_int, run_interruptible

NAME = "fit-image"
HELP = "fit a BSDF to target images of a scene by differentiable rendering (prb)"
MODELS = ("phong", "blinnphong", "lafortune", "disney", "principled")
LOSSES = ("l2", "relative_l2", "l1")


def add_arguments(parser) -> None:
    parser.add_argument("scene", help="Mitsuba XML file, Python file with scene(), or a shipped scene name")
    parser.add_argument("--target", action="append", required=True, metavar="[SCENE=]IMG.exr",
                        help="a target image; the k-th is seen by sensor k, SCENE=IMG by sensor 0 "
                             "of another scene file (repeat for several views or lightings)")
    parser.add_argument("--bsdf", required=True, metavar="ID", help="the id of the BSDF to fit")
    parser.add_argument("--model", choices=MODELS,
                        help="replace the BSDF by this model (default: fit the scene's BSDF itself)")
    parser.add_argument("--lobes", type=positive_int, default=2, help="Lafortune lobes (default 2)")
    parser.add_argument("--params", help="comma-separated parameters to fit (default: all)")
    parser.add_argument("--loss", default="l2", choices=LOSSES)
    parser.add_argument("--iterations", type=positive_int, default=200)
    parser.add_argument("--spp", type=positive_int, default=16, help="samples per pixel per step")
    parser.add_argument("--restarts", type=positive_int, default=1)
    parser.add_argument("--lr", type=float, default=0.05, help="Adam learning rate (default 0.05)")
    parser.add_argument("--no-mask", action="store_true",
                        help="count every pixel (default: only those where the BSDF is seen)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-D", dest="defines", action="append", metavar="NAME=VALUE",
                        help="set a scene parameter ($NAME in XML)")
    parser.add_argument("-o", "--output", default="fitted.json", help="result JSON (default fitted.json)")
    parser.add_argument("--xml", help="also write the fitted <bsdf> element here")
    parser.add_argument("--plot", help="also write target | fitted | difference | loss (PNG) here")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _targets(scene, items, defines):
    from shadelab import scenes
    pairs = []
    for k, item in enumerate(items):
        where, sep, image = item.rpartition("=")
        pairs.append((scenes.load_scene(where, defines), image) if sep else (k, item))
    return pairs


def run(args) -> int:
    return run_interruptible(_run, args)


def _run(args) -> int:
    import shadelab
    with imageio.signals_deferred():           # never interrupt Dr.Jit's native imports
        shadelab.set_variant("llvm_ad_rgb")
    imageio.check_interrupted()
    import mitsuba as mi
    import numpy as np

    from shadelab import scenes
    from shadelab.fit.image import fit_image

    for path in (args.output, args.xml, args.plot):
        if path:
            check_output(path)
    if not args.lr > 0:
        raise ShadelabError(f"--lr {args.lr}: give a positive learning rate, e.g. 0.05")
    defines = parse_defines(args.defines)
    scene = scenes.load_scene(args.scene, defines)
    targets = _targets(scene, args.target, defines)
    params = [p.strip() for p in args.params.split(",") if p.strip()] if args.params else None
    result = fit_image(scene, targets, args.bsdf, model=args.model, params=params, lobes=args.lobes,
                       spp=args.spp, iterations=args.iterations, loss=args.loss, seed=args.seed,
                       progress=not args.quiet, restarts=args.restarts, lr=args.lr,
                       mask=None if args.no_mask else "object")
    writers = result.texture_writers(os.path.dirname(os.path.abspath(args.output)))
    writers.append(imageio.text_writer(args.output, result.to_json()))
    if args.xml:
        writers.append(imageio.text_writer(args.xml, result.to_xml()))
    if args.plot:
        from shadelab.fit.image_plots import plot_image_fit
        where, image = targets[0]
        view_scene, sensor = (scene, where) if isinstance(where, int) else (where, 0)
        from shadelab.fit.image_scene import load_target
        fitted = np.array(mi.render(view_scene, sensor=sensor, spp=max(64, 4 * args.spp), seed=args.seed))
        title = f"{args.bsdf}: {result.model} ({args.loss} loss {result.loss:.4g})"
        writers.append((args.plot, lambda tmp: plot_image_fit(tmp, load_target(image)[0], fitted, result.history,
                                                              title)))
    written = imageio.commit(writers)          # textures, JSON, XML and plot: all of them or none
    try:
        print(f"{args.bsdf}: {result.model} {args.loss} loss {result.loss:.6g} after {result.iterations} "
              f"iterations on {result.views} view(s) ({result.seconds:.1f} s); wrote {', '.join(written)}")
        print(json.dumps(result.params))
    except imageio.Interrupted as e:           # written all the same: say so
        e.written = e.written or written
        raise
    return 0
