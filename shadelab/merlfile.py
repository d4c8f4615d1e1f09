"""The MERL BRDF file's layout (Matusik et al. 2003), checked before anything is read.

A ``.binary`` file holds three int32 dimensions (90, 90, 180), then 3 x 1,458,000 float64
values (planar R, G, B). Its size is fixed by the header, so the header and the size are
checked against each other before a byte of the table is read or a buffer allocated.
What the values mean (bins, scales, missing entries) is :mod:`shadelab.fit.merl`'s; this
module knows only the layout, so that the asset checks (core) and the fitter share it.
Hand-written: the format is a 12-byte header, and no library reads it.
"""
from __future__ import annotations

import os
import struct

RES_THETA_H, RES_THETA_D, RES_PHI_D = 90, 90, 180
SHAPE = (RES_THETA_H, RES_THETA_D, RES_PHI_D)
COUNT = RES_THETA_H * RES_THETA_D * RES_PHI_D
HEADER = struct.pack("<3i", *SHAPE)
FILE_SIZE = len(HEADER) + 3 * COUNT * 8


class MerlFileError(ValueError):
    """What is wrong with a MERL file, in a few words (the caller names the file)."""


def check_merl(path: str) -> None:
    """Raise MerlFileError unless ``path`` has the MERL header and exactly its size."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        head = f.read(len(HEADER))
    if len(head) < len(HEADER):
        raise MerlFileError(f"{size} bytes, too short for a MERL header; is this a MERL .binary BRDF?")
    if head != HEADER:
        dims = " x ".join(str(v) for v in struct.unpack("<3i", head))
        raise MerlFileError(f"MERL header gives {dims}, expected 90 x 90 x 180; "
                            "is this a MERL .binary BRDF?")
    if size != FILE_SIZE:
        raise MerlFileError(f"{size} bytes, a MERL file has {FILE_SIZE} (12-byte header + "
                            "3 x 1,458,000 float64); the file is truncated or padded")
