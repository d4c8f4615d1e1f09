"""Accuracy on request: what the error estimate costs, how honest it is, and adaptive vs
uniform sampling to the same measured error.

1. ``estimate cost``: shadelab.render.render (even and odd passes kept apart for the
   estimate) against the same passes of mi.render summed into one buffer.
2. ``calibration``: measured relative RMSE (against a reference of 16x the spp, its own noise
   removed) / the printed estimate, after ``render --error`` at each target, uniform and
   adaptive. Issue 24 asks for 0.75-1.33.
3. ``adaptive/uniform``: the time adaptive sampling takes to the uniform render's measured
   error (its time scaled by (its measured error / uniform's)^2, as variance ~ 1/time), on
   scenes of uneven noise and on an evenly noisy one. Targets: median <= 0.6 on the uneven
   ones, <= 1.1 on the even one.
"""
import numpy as np

from _common import Bench, best_times

import mitsuba as mi
import shadelab
from shadelab import data, render, scenes
from shadelab.accuracy.target import Target, render_to_error
from shadelab.report.measure import Reference

bench = Bench("error", __doc__)
shadelab.set_variant("llvm_ad_rgb")
W, H = (48, 36) if bench.quick else (128, 96)


def shipped(name):
    scene = scenes.load_scene(name)
    scenes.set_resolution(scene, W, H)
    return scene


def matpreview_disney():
    scene, _ = data.load_matpreview({"type": "disney", "roughness": 0.1, "metallic": 1.0,
                                     "base_color": {"type": "rgb", "value": [0.9, 0.6, 0.3]}},
                                    width=W, height=H)
    return scene


def caustic():
    d = mi.cornell_box()
    d["sensor"]["film"]["width"], d["sensor"]["film"]["height"] = W, H
    d["glass"] = {"type": "sphere", "center": [0.3, -0.6, 0.2], "radius": 0.35,
                  "bsdf": {"type": "dielectric"}}
    return mi.load_dict(d)


def diffuse_sphere_envmap():
    return mi.load_dict({
        "type": "scene", "integrator": {"type": "path"},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 4], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": W, "height": H},
                   "sampler": {"type": "independent"}},
        "sphere": {"type": "sphere", "bsdf": {"type": "diffuse"}},
        "env": {"type": "envmap", "filename": scenes.resolve("scenes/probes/studio.exr")
                if False else data.shared_path("probes", "museum.exr")}})


# 1. the estimate's cost
scene = shipped("lights_area")
spp, pass_spp = (64, 8) if bench.quick else (256, 16)


def plain():
    total = None
    for i, n in enumerate(render.pass_sizes(spp, pass_spp)):
        img = np.array(mi.render(scene, spp=n, seed=i), dtype=np.float64) * n
        total = img if total is None else total + img
    return total / spp


ours, reference = best_times([lambda: render.render(scene, spp=spp, pass_spp=pass_spp), plain],
                             repeats=3 if bench.quick else 5)
bench.line(f"estimate cost lights_area {spp} spp (s)", ours, reference)

# 2 and 3
UNEVEN = {"lobes_cornell (phong)": lambda: shipped("lobes_cornell"),
          "lights_spot_grid": lambda: shipped("lights_spot_grid"),
          "matpreview disney glossy": matpreview_disney,
          "cornell glass caustic": caustic}
EVEN = {"diffuse sphere envmap": diffuse_sphere_envmap}
targets = (0.1, 0.03) if bench.quick else (0.1, 0.03, 0.01)
rows, ratios = [], {"uneven": [], "even": []}
for kind, table in (("uneven", UNEVEN), ("even", EVEN)):
    for name, make in table.items():
        scene = make()
        render_to_error(scene, Target(0.2, adaptive=True))       # compile both kernels, untimed
        for target in targets:
            runs = {}
            for adaptive in (False, True):
                result = render_to_error(scene, Target(target, max_time=300, adaptive=adaptive), seed=11)
                runs[adaptive] = result
            ref = Reference(scene, 16 * max(r.spp for r in runs.values()), pass_spp=256)
            measured = {a: ref.error(r.image.astype(np.float64)) for a, r in runs.items()}
            for a, r in runs.items():
                bench.line(f"calibration {name} {target:.0%} {'adaptive' if a else 'uniform'}",
                           measured[a], r.error)
            scaled = runs[True].seconds * (measured[True] / measured[False]) ** 2
            ratio = bench.line(f"adaptive/uniform {name} {target:.0%} (s)", scaled, runs[False].seconds)
            ratios[kind].append(ratio)
            rows.append((name, kind, target, runs[False].seconds, measured[False], scaled, measured[True], ratio))
for kind, limit in (("uneven", 0.6), ("even", 1.1)):
    median = float(np.median(ratios[kind]))
    bench.line(f"median adaptive/uniform {kind} (target {limit})", median, limit)

table = "\n".join(f"| {n} | {k} | {t:.0%} | {tu:.2f} | {eu:.4f} | {ta:.2f} | {ea:.4f} | {r:.2f} |"
                  for n, k, t, tu, eu, ta, ea, r in rows)
bench.write_summary(f"""# Accuracy on request: `{bench.command}`

{W}x{H} films, llvm_ad_rgb, measured in one run. Adaptive time is scaled to the uniform
render's measured error (variance ~ 1/time).

| scene | noise | target | uniform s | uniform measured | adaptive s (scaled) | adaptive measured | ratio |
|---|---|---|---|---|---|---|---|
{table}

{bench.raw_lines()}
""")
