"""Parameter validation: what it costs a valid render (load + render of shipped scenes).

    .venv/bin/python benchmarks/bench_validate.py [--quick] [--out DIR]

For the default scene (every lighting model, an environment map) and the textured Disney
scene (three bitmaps checked texel by texel), times loading the scene, and loading plus
rendering it, as `shadelab render` does: with the validation of shadelab.plugins.params and
shadelab.validate (ours) and with both bypassed (reference), in this run, taking turns,
fastest of several (shadelab.report.measure.best_times). Prints

    <scene> load              validated_s   bypassed_s   ratio
    <scene> load + render     validated_s   bypassed_s   ratio

A ratio near 1 means validation costs nothing measurable. Writes benchmarks/results/validate/
(or --out): summary.md.
"""
from __future__ import annotations

import contextlib

import shadelab
from _common import Bench, best_times   # benchmarks/ is on sys.path when run as a script


@contextlib.contextmanager
def validation_bypassed():
    """Every property read as if valid and no scene check: the renderer as it was before."""
    from shadelab import validate
    from shadelab.plugins import params
    saved = params.Reader.check, validate.check_scene
    params.Reader.check = lambda self, name, **override: None
    validate.check_scene = lambda scene: None
    try:
        yield
    finally:
        params.Reader.check, validate.check_scene = saved


def main() -> int:
    bench = Bench("validate", __doc__)
    shadelab.set_variant("llvm_ad_rgb")
    import drjit as dr
    import mitsuba as mi
    from shadelab import scenes, validate
    repeats = 3 if bench.quick else 5
    sizes = {"default": {"width": "240", "height": "60", "spp": "4"} if bench.quick else {},
             "disney_textured": {"width": "80", "height": "60", "spp": "4"} if bench.quick else {}}
    for name, defines in sizes.items():
        def load():
            scene = scenes.load_scene(name, defines)
            validate.check_scene(scene)     # the one line shadelab render adds after loading
            return scene

        def load_render():
            dr.eval(mi.render(load(), seed=1))

        def bypassed(fn):
            def run():
                with validation_bypassed():
                    fn()
            return run

        t_load, t_load_ref = best_times([load, bypassed(load)], repeats)
        t_all, t_all_ref = best_times([load_render, bypassed(load_render)], repeats)
        bench.line(f"{name} load", t_load, t_load_ref)
        bench.line(f"{name} load + render", t_all, t_all_ref)
    bench.write_summary(f"""# Validation cost

`{bench.command}`: load, and load + render, of shipped scenes with the parameter validation
(ours) and with it bypassed (reference), same run, fastest of {repeats}, taking turns.

{bench.raw_lines()}
""")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
