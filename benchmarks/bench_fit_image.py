"""Fitting from images: per-iteration cost of shadelab's disney against Mitsuba's principled.

    .venv/bin/python benchmarks/bench_fit_image.py [--quick] [--out DIR]

One Adam step of ``shadelab.fit.fit_image`` (a ``prb`` render with its backward pass and the
update) on the image_demo sphere, fitting base colour, roughness and metallic, with the
BSDF replaced by ``disney`` (ours, a Python/Dr.Jit plugin) or by the built-in
``principled`` (reference, C++): the same scene, target, spp, seed and optimiser. Prints
`name  ours  reference  ratio`; writes summary.md to benchmarks/results/fit_image/ (or --out).
"""
from __future__ import annotations

import shadelab
from _common import Bench, best_times   # benchmarks/ is on sys.path as a script

PARAMS = ("base_color", "roughness", "metallic")
SPP = 8


def main():
    bench = Bench("fit_image", __doc__, quick_help="smaller image, fewer steps")
    shadelab.set_variant("llvm_ad_rgb")
    from shadelab.fit import fit_image
    from shadelab.fit.image_demo import render_views, sphere_scene
    from shadelab.report.image_fitting import TRUTH

    res, iterations, repeats = (48, 5, 2) if bench.quick else (96, 20, 3)
    target = render_views(sphere_scene(TRUTH, res=res), spp=64)[0]
    seconds = {}

    def step_time(model):
        def run():
            result = fit_image(sphere_scene({"type": "diffuse"}, res=res), target, "material", model=model,
                               params=PARAMS, spp=SPP, iterations=iterations)
            # The fit's own clock (Adam steps and the final loss), least of the runs.
            seconds[model] = min(seconds.get(model, float("inf")), result.seconds / result.iterations)
        return run

    best_times([step_time("disney"), step_time("principled")], repeats)
    ours, ref = seconds["disney"], seconds["principled"]
    ratio = bench.line(f"prb step {res}x{res} {SPP} spp (s)", ours, ref)
    bench.write_summary("\n".join([
        "# Fitting from images: cost per Adam step", "",
        f"`{bench.command}`: {res}x{res} pixels, {iterations} steps per fit, the best of {repeats} "
        "fits after an untimed one (compilation). One step = prb render + backward pass + Adam update.",
        "", bench.raw_lines(), "",
        f"disney (ours) costs {ratio:.2f}x principled (the built-in) per step."]))


if __name__ == "__main__":
    main()
