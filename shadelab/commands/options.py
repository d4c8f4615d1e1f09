"""Arguments shared by the commands that load a scene (render, plan, ...), and what the
commands that write files share: output checks and interrupt handling.

Every value is checked here, before a scene is loaded: argparse ``type=`` functions give
a one-line usage error (exit status 2) naming the option and the allowed values.
"""
from __future__ import annotations

import argparse
import os

from .. import imageio
from ..errors import ShadelabError

UINT32_MAX = 2**32 - 1        # mi.render(seed=) and a sampler's sample_count are uint32
# Dr.Jit starts every thread at once: far beyond the cores it only costs memory, and at
# 100000 the OS refuses ("Resource temporarily unavailable").
MAX_THREADS = max(256, 16 * (os.cpu_count() or 1))


def parse_defines(items: list[str] | None) -> dict[str, str]:
    """-D name=value pairs to a dict; a malformed pair is a usage error."""
    defines = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ShadelabError(f"-D {item}: expected name=value, for example -D roughness=0.2")
        defines[name.strip()] = value
    return defines


def parse_resolution(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    w, sep, h = text.lower().partition("x")
    try:
        width, height = int(w), int(h)
    except ValueError:
        width = height = 0
    if not sep or width <= 0 or height <= 0:
        raise ShadelabError(f"--res {text}: expected WIDTHxHEIGHT with positive integers, e.g. 320x240")
    return width, height


def bounded_int(low: int, high: int | None = None):
    """An argparse type: an integer in [low, high] (no upper bound when high is None)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
        upper = "" if high is None else f" to {high}"
        if value < low and low == 1:
            raise argparse.ArgumentTypeError(f"'{text}' must be positive" + (f" (1{upper})" if upper else ""))
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"'{text}' is out of range: give {low}{upper}")
        return value
    parse.__name__ = "integer"
    return parse


positive_int = bounded_int(1)
seed_int = bounded_int(0, UINT32_MAX)
threads_int = bounded_int(1, MAX_THREADS)


def add_scene_arguments(parser, default_scene: str | None = "default") -> None:
    parser.add_argument("scene", nargs="?" if default_scene else None, default=default_scene,
                        help="Mitsuba XML file, Python file with scene(), or a shipped scene name "
                             "(`shadelab scenes`)")
    parser.add_argument("-D", dest="defines", action="append", metavar="NAME=VALUE",
                        help="set a scene parameter ($NAME in XML, a scene() argument in Python)")
    parser.add_argument("--variant", help="Mitsuba variant (default llvm_ad_rgb)")
    parser.add_argument("--threads", type=threads_int,
                        help=f"number of render threads, 1 to {MAX_THREADS} (default: one per core)")


def add_plan_arguments(parser) -> None:
    """What the effects planner may do (render and plan)."""
    parser.add_argument("--no-upgrade", action="store_true",
                        help="keep RGB for spectral inputs (the plan's variant upgrade changes the "
                             "image: more accurate colour, more time and noise per sample)")


def usable_variants() -> list[str]:
    """The variants of this Mitsuba build whose Dr.Jit backend can start on this machine."""
    import drjit as dr
    import mitsuba as mi
    from .. import llvm
    usable = {"scalar": True,
              "llvm": llvm.llvm_usable(dr.detail.llvm_version()) and dr.has_backend(dr.JitBackend.LLVM),
              "cuda": dr.has_backend(dr.JitBackend.CUDA)}
    return [v for v in mi.variants() if usable.get(v.split("_")[0], False)]


def check_variant(variant: str | None) -> None:
    """An unknown variant, or one whose backend cannot start here (cuda_* without a GPU),
    is one line naming the variants that can."""
    if variant is None:
        return
    import mitsuba as mi
    usable = usable_variants()
    if variant in usable:
        return
    names = ", ".join(usable)
    if variant not in mi.variants():
        raise ShadelabError(f"--variant {variant}: unknown variant; this Mitsuba build can run {names}")
    backend = {"cuda": "a CUDA GPU and driver", "llvm": "Dr.Jit's LLVM backend (libLLVM)"}.get(
        variant.split("_")[0], "its backend")
    raise ShadelabError(f"--variant {variant} needs {backend}, which this machine lacks; "
                        f"available here: {names}")


def activate(args, variant: bool = True) -> str | None:
    """Apply --threads and --variant; returns the active variant. ``variant=False`` checks
    --variant but leaves setting it to the effects planner, which picks the scene's."""
    import shadelab
    check_variant(args.variant)
    if args.threads:
        import drjit as dr
        dr.set_thread_count(args.threads)
    return shadelab.set_variant(args.variant) if variant else None


def check_output(path: str) -> None:
    """Fail before the work, not after it, when the file ``path`` cannot be written: its
    folder must exist (it is not created) and be writable, and ``path`` is not a folder."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ShadelabError(f"output folder {folder} does not exist; create it or choose another path")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ShadelabError(f"output folder {folder} is not writable; choose another path")
    if os.path.isdir(path):
        raise ShadelabError(f"output path {path} is a folder; give a file name")


def run_interruptible(run, args) -> int:
    """``run(args)`` with SIGINT and SIGTERM raising imageio.Interrupted (cli.py turns it into
    exit status 128 + signal and one line), also where Mitsuba, an import or a loader wrapped
    the interrupt in an exception of its own. Outputs written with imageio.commit are then
    all there or none."""
    with imageio.interrupts_raise():
        try:
            return run(args)
        except Exception as e:
            interrupt = imageio.interrupt_cause(e)
            if interrupt is None:
                raise
            raise interrupt from None
