"""Render target.exr, the "photograph" of the fit-image example: sphere.xml with a known
Disney material (base colour 0.7, 0.3, 0.15; roughness 0.35; metallic 0.6), 256 spp.

    .venv/bin/python scenes/examples/fit_image/make_target.py

A fit of sphere.xml's `material` to it should find those values again (the README's
example command; tests/fit/test_fit_image_example.py runs it).
"""
import os

import mitsuba as mi

import shadelab

HERE = os.path.dirname(os.path.abspath(__file__))
TRUTH = {"base_color": "0.7, 0.3, 0.15", "roughness": "0.35", "metallic": "0.6"}

if __name__ == "__main__":
    shadelab.set_variant("llvm_ad_rgb")
    scene = mi.load_file(os.path.join(HERE, "sphere.xml"), **TRUTH)
    image = mi.render(scene, spp=256, seed=7)
    mi.util.write_bitmap(os.path.join(HERE, "target.exr"), image, write_async=False)
