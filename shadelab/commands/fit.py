"""``shadelab fit``: fit a lighting model to measured BRDF data; writes JSON, XML and a plot."""
from __future__ import annotations

import json
import os

from ..errors import ShadelabError
from ._common import positive_int

NAME = "fit"
HELP = "fit a BRDF model (lafortune, phong, blinnphong, disney) to MERL/RGL/sample/XML data"


def add_arguments(parser) -> None:
    parser.add_argument("source", nargs="+", help="MERL .binary, RGL .bsdf, samples .npz/.csv, or a Mitsuba "
                        "XML file holding one <bsdf>; several, or folders of them, fit a batch")
    parser.add_argument("--model", default="lafortune", choices=["lafortune", "phong", "blinnphong", "disney"])
    parser.add_argument("--lobes", type=positive_int, default=2, help="Lafortune lobes (default 2)")
    parser.add_argument("--matrix", default="diagonal", choices=["diagonal", "full"],
                        help="Lafortune C: per-channel diagonal or one full 3x3 (default diagonal)")
    parser.add_argument("--loss", default="log", choices=["log", "cosine_l2"])
    parser.add_argument("--samples", type=positive_int, default=100_000,
                        help="samples drawn from a .bsdf/.xml/.binary source (default 100000)")
    parser.add_argument("--iterations", type=positive_int, default=3000)
    parser.add_argument("--restarts", type=positive_int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-theta", type=float, default=80.0,
                        help="exclude samples beyond this angle from the normal (default 80 deg)")
    parser.add_argument("-o", "--output", default="fitted.json", help="result JSON (default fitted.json)")
    parser.add_argument("--xml", help="also write the fitted <bsdf> element here")
    parser.add_argument("--plot", help="also write measured-vs-fitted plots (PNG) here")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    batch = parser.add_argument_group("batch (several sources or --models; see shadelab.batch)")
    batch.add_argument("--models", help="comma-separated, e.g. phong,blinnphong,lafortune:1,lafortune:2,disney; "
                       "-o is then a folder")
    batch.add_argument("--workers", type=positive_int, help="local Dask worker processes (default: the cores)")
    batch.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786")


def _check_output(path):
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ShadelabError(f"output folder {folder} does not exist; create it or choose another path")


def run(args) -> int:
    import shadelab
    shadelab.set_variant("llvm_ad_rgb")
    from shadelab.fit import fit
    from shadelab.fit.sources import load_source

    if not 0 < args.max_theta <= 90:
        raise ShadelabError(f"--max-theta {args.max_theta}: give an angle in (0, 90] degrees")
    from shadelab import batch
    if batch.wanted(args):
        return batch.run_command(args)
    args.source = args.source[0]
    for path in (args.output, args.xml, args.plot):
        if path:
            _check_output(path)
    source = load_source(args.source, args.samples, args.seed)
    result = fit(source.samples, args.model, args.lobes, args.matrix, args.loss, args.iterations,
                 args.restarts, args.seed, max_theta_deg=args.max_theta, progress=not args.quiet)
    with open(args.output, "w") as f:
        f.write(result.to_json())
    written = [args.output]
    if args.xml:
        with open(args.xml, "w") as f:
            f.write(result.to_xml())
        written.append(args.xml)
    if args.plot:
        from shadelab.fit.plots import plot_fit
        from shadelab.fit import bsdf_function
        plot_fit(args.plot, bsdf_function(result.bsdf()), source.reference, source.samples,
                 f"{source.name}: {result.model} ({args.loss} loss {result.loss:.4g})")
        written.append(args.plot)
    print(f"{source.name}: {result.model} {args.loss} loss {result.loss:.6g} after {result.iterations} "
          f"iterations ({result.seconds:.1f} s); wrote {', '.join(written)}")
    print(json.dumps(result.params))
    return 0
