"""Choosing the Mitsuba variant and registering shadelab's plugins for it."""
from __future__ import annotations

import sys
import warnings

from . import llvm
from .errors import ShadelabError

DEFAULT_VARIANT = "llvm_ad_rgb"
FALLBACK_VARIANT = "scalar_rgb"


def choose_variant(requested: str | None, llvm_version: tuple[int, int, int]) -> tuple[str, str | None]:
    """Decide the variant to use: returns (variant, warning or None).

    Pure, so that the decision can be tested with any LLVM version. An llvm variant that
    the user asked for and cannot have is an error; the default falls back to scalar_rgb
    with a warning naming the fix.
    """
    variant = requested or DEFAULT_VARIANT
    if not variant.startswith("llvm_"):
        return variant, None
    if llvm.llvm_usable(llvm_version):
        return variant, None
    reason = llvm.describe(llvm_version)
    if requested is not None:
        raise ShadelabError(f"variant {variant} needs Dr.Jit's LLVM backend, but {reason}: {llvm.FIX}")
    fallback = FALLBACK_VARIANT
    return fallback, (f"{reason}; rendering with {fallback} (about 200x slower): {llvm.FIX}")


def set_variant(variant: str | None = None) -> str:
    """Activate a Mitsuba variant (default ``llvm_ad_rgb``) and register every shadelab plugin.

    Checks Dr.Jit's LLVM version before any kernel runs. Calling it again with another
    variant re-imports the plugin modules, since their classes are bound to the variant
    that was active at import. Returns the variant now active.
    """
    import drjit as dr
    import mitsuba as mi

    chosen, warning = choose_variant(variant, dr.detail.llvm_version())
    if chosen not in mi.variants():
        raise ShadelabError(f"unknown variant '{chosen}': choose one of {', '.join(mi.variants())}")
    if warning:
        print(f"shadelab: warning: {warning}", file=sys.stderr)
    mi.set_variant(chosen)
    from . import plugins
    plugins.register_all()
    return chosen
