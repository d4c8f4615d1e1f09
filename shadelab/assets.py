"""Checking the files a scene reads (meshes, textures, environment maps) before Mitsuba does.

    check_scene("scene.xml", {"probe": "studio.exr"})      # XML: every <string name="filename">
    check_scene("scene.py", {}, scene_dict)                 # dict: every "filename" entry

Mitsuba reports some broken files badly: a corrupt PLY header surfaces as a UTF-8 error
attributed to the XML file, a truncated JPEG renders grey with exit 0, and a truncated EXR
makes OpenEXR throw on one of Mitsuba's worker threads, which aborts the whole process in
some runs. So every file a scene names is checked first, by its extension, and a broken
one is a ShadelabError naming the file, the scene and what is wrong:

- EXR: decoded in full with the OpenEXR library (a shadelab dependency), which reports a
  truncated or corrupt chunk as an ordinary exception. Its C library also prints the
  problem on stderr, so the check runs with the process's stdout/stderr silenced. A NaN
  or infinite pixel is refused too (in every variant: a spectral one upsamples a NaN
  texel into a finite colour at load, where the plugins' validator cannot see it).
- PNG: the signature, then every chunk's length up to IEND (a truncated file has none).
- JPEG: the SOI marker at the start and the EOI marker at the end (libjpeg pads a
  truncated file with grey instead of failing).
- Radiance HDR: the ``#?`` header, its blank line, the resolution line, then the run-length
  encoded scanlines are walked to the last one.
- PLY: the header (magic, format, elements, properties, end_header); a binary body's size
  is computed from it (fixed-size elements exactly, faces from their first count), an ASCII
  body must have a line per element.
- OBJ: text (no NUL bytes, UTF-8) with at least one vertex.
- Mitsuba .serialized: its magic number.
Files that do not exist are left to Mitsuba, whose message names them.
"""
from __future__ import annotations

import contextlib
import os
import re
import struct
import xml.etree.ElementTree as ET

from .errors import ShadelabError


class CorruptAsset(Exception):
    """What is wrong with a file, in a few words (the caller adds the file and the scene)."""


# -- the scene's files -------------------------------------------------------------------

def _substitute(value: str, params: dict) -> str:
    return re.sub(r"\$([A-Za-z_][A-Za-z0-9_]*)", lambda m: str(params.get(m.group(1), m.group(0))), value)


def xml_filenames(text: str, defines: dict) -> list[tuple[str, str]]:
    """(kind, filename) of every ``<string name="filename">`` in a Mitsuba XML scene, with
    $parameters taken from ``defines`` and the scene's <default>s. [] if the XML is malformed
    (the loader reports that with its line)."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return []
    params = {el.get("name"): el.get("value", "") for el in root.iter("default")}
    params.update(defines)
    found = []
    for parent in root.iter():
        for child in parent:
            if child.tag == "string" and child.get("name") == "filename" and child.get("value"):
                kind = f"{parent.tag} {parent.get('type', '')}".strip()
                found.append((kind, _substitute(child.get("value"), params)))
    return found


def dict_filenames(d, kind: str = "scene") -> list[tuple[str, str]]:
    """(kind, filename) of every ``"filename"`` entry in a Mitsuba scene dict."""
    found = []
    if isinstance(d, dict):
        here = f"{kind} {d.get('type', '')}".strip() if "type" in d else kind
        for key, value in d.items():
            if key == "filename" and isinstance(value, (str, os.PathLike)):
                found.append((here, os.fspath(value)))
            else:
                found += dict_filenames(value, str(key))
    elif isinstance(d, (list, tuple)):
        for item in d:
            found += dict_filenames(item, kind)
    return found


def scene_files(path: str, defines: dict | None = None) -> list[str]:
    """The existing files an XML scene names (textures, meshes, maps), as found beside it."""
    with open(path, encoding="utf-8", errors="replace") as f:
        names = xml_filenames(f.read(), dict(defines or {}))
    folder = os.path.dirname(os.path.abspath(path))
    return sorted({found for _, name in names if (found := _locate(name, folder)) is not None})


def dict_scene_files(scene_dict: dict, path: str) -> list[str]:
    """The existing files a Python scene's dict names, as found beside its file ``path``."""
    folder = os.path.dirname(os.path.abspath(path))
    return sorted({found for _, name in dict_filenames(scene_dict)
                   if (found := _locate(name, folder)) is not None})


def _locate(filename: str, folder: str) -> str | None:
    """Where Mitsuba will find ``filename``: the scene's folder first, then as given."""
    for candidate in (os.path.join(folder, filename), filename):
        if os.path.isfile(candidate):
            return candidate
    return None


def check_scene(path: str, defines: dict | None = None, scene_dict: dict | None = None) -> None:
    """Check every file the scene at ``path`` names (its dict, for a Python scene)."""
    folder = os.path.dirname(os.path.abspath(path))
    if scene_dict is not None:
        names = dict_filenames(scene_dict)
    else:
        with open(path, encoding="utf-8", errors="replace") as f:
            names = xml_filenames(f.read(), dict(defines or {}))
    for kind, filename in names:
        found = _locate(filename, folder)
        if found is None:
            continue
        try:
            check_file(found)
        except CorruptAsset as e:
            raise ShadelabError(f"{found}: {e} (the {kind} of {path}); replace or re-export the "
                                "file") from None


def check_file(path: str) -> None:
    """Raise CorruptAsset when the file (known by its extension) is empty, truncated or corrupt."""
    ext = os.path.splitext(path)[1].lower()
    checker = CHECKS.get(ext)
    if checker is None:
        return
    if os.path.getsize(path) == 0:
        raise CorruptAsset(f"empty {ext[1:].upper()} file")
    checker(path)


# -- images ------------------------------------------------------------------------------

@contextlib.contextmanager
def _silenced_stdio():
    """OpenEXR's C library prints a corrupt file's problem itself: keep fd 1 and 2 quiet."""
    import sys
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved + [devnull]:
            os.close(fd)


def check_exr(path: str) -> None:
    import OpenEXR
    try:
        with _silenced_stdio():
            f = OpenEXR.File(path)
            parts = f.parts                          # a truncated file reads as no part
            for part in parts:
                for channel in part.channels.values():
                    channel.pixels                   # noqa: B018 (decodes the pixels)
    except Exception as e:
        reason = str(e).split("\n")[0]
        if "Unable to open" in reason:
            reason = "not an OpenEXR file (bad magic number or header)"
        elif "0 parts" in reason:
            reason = "truncated or corrupt pixel data"
        raise CorruptAsset(f"unreadable EXR image: {reason}") from None
    if not parts:
        raise CorruptAsset("truncated or corrupt EXR image (OpenEXR reads no image part)")
    _check_finite(parts)


def _check_finite(parts) -> None:
    """Refuse NaN or infinite pixels: as a texture or an environment map they poison every
    path that meets them, and a spectral variant's RGB upsampling turns a NaN texel into a
    finite colour at load, where no later check can see it."""
    import numpy as np
    for part in parts:
        for name, channel in part.channels.items():
            pixels = np.asarray(channel.pixels)
            if pixels.dtype.kind != "f":
                continue
            bad = ~np.isfinite(pixels)
            if bad.any():
                # OpenEXR groups channels ("RGB": H x W x 3); a pixel is bad in any of them.
                per_pixel = bad.any(axis=tuple(range(2, bad.ndim))) if bad.ndim > 2 else bad
                y, x = (int(v[0]) for v in np.nonzero(per_pixel))
                raise CorruptAsset(f"{int(per_pixel.sum())} pixel(s) with NaN or infinite values in "
                                   f"channel '{name}' of the EXR image, the first at x={x}, y={y}")


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def check_png(path: str) -> None:
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        if f.read(8) != PNG_SIGNATURE:
            raise CorruptAsset("not a PNG file (bad signature)")
        first = True
        while True:
            head = f.read(8)
            if len(head) < 8:
                raise CorruptAsset("truncated PNG file (no IEND chunk)")
            length, kind = struct.unpack(">I4s", head)
            if first and kind != b"IHDR":
                raise CorruptAsset("corrupt PNG file (the first chunk is not IHDR)")
            first = False
            if f.tell() + length + 4 > size:
                raise CorruptAsset(f"truncated PNG file (chunk {kind.decode('latin-1')} runs past the end)")
            if kind == b"IEND":
                return
            f.seek(length + 4, os.SEEK_CUR)          # data and CRC


def check_jpeg(path: str) -> None:
    with open(path, "rb") as f:
        start = f.read(3)
        f.seek(max(0, os.path.getsize(path) - 1024))
        tail = f.read()
    if start != b"\xff\xd8\xff":
        raise CorruptAsset("not a JPEG file (no SOI marker)")
    if b"\xff\xd9" not in tail:
        raise CorruptAsset("truncated JPEG file (no EOI marker at the end)")


_HDR_RESOLUTION = re.compile(rb"^([-+])([XY]) (\d+) ([-+])([XY]) (\d+)$")


def check_hdr(path: str) -> None:
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(b"#?"):
        raise CorruptAsset("not a Radiance HDR file (no #? header)")
    end = data.find(b"\n\n")
    if end < 0:
        raise CorruptAsset("truncated Radiance HDR file (the header does not end)")
    line_end = data.find(b"\n", end + 2)
    m = _HDR_RESOLUTION.match(data[end + 2:line_end if line_end >= 0 else len(data)].strip())
    if line_end < 0 or not m:
        raise CorruptAsset("corrupt Radiance HDR file (no resolution line after the header)")
    height, width = (int(m.group(3)), int(m.group(6))) if m.group(2) == b"Y" else (int(m.group(6)), int(m.group(3)))
    _walk_rgbe(data, line_end + 1, width, height)


def _walk_rgbe(data: bytes, pos: int, width: int, height: int) -> None:
    """Follow the scanlines (flat or new-style run-length encoded) to the end of the last."""
    n = len(data)
    for _ in range(height):
        rle = 8 <= width < 32768 and data[pos:pos + 2] == b"\x02\x02" and pos + 4 <= n
        if not rle:                                  # flat (or old-style) scanline: 4 bytes a pixel
            pos += 4 * width
            if pos > n:
                break
            continue
        pos += 4
        for _channel in range(4):
            x = 0
            while x < width:
                if pos >= n:
                    raise CorruptAsset("truncated Radiance HDR file (scanlines end early)")
                count = data[pos]
                if count > 128:                      # a run: one value repeated
                    x, pos = x + count - 128, pos + 2
                else:                                # literal values
                    x, pos = x + count, pos + 1 + count
                if count == 0:
                    raise CorruptAsset("corrupt Radiance HDR file (bad run length)")
    if pos > n:
        raise CorruptAsset("truncated Radiance HDR file (scanlines end early)")


# -- meshes ------------------------------------------------------------------------------

_PLY_TYPES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
              "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4,
              "double": 8, "float64": 8}


def _ply_header(f) -> tuple[str, list, int]:
    """(format, [(element, count, [(type, count type or None)])], header length) of a PLY."""
    if f.readline().rstrip(b"\r\n") != b"ply":
        raise CorruptAsset("not a PLY file (bad magic number)")
    fmt, elements = None, []
    for _ in range(10_000):
        raw = f.readline()
        if not raw.endswith(b"\n"):
            raise CorruptAsset("truncated PLY header (no end_header)")
        try:
            words = raw.decode("ascii").split()
        except UnicodeDecodeError:
            raise CorruptAsset("corrupt PLY header (not ASCII text)") from None
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "end_header":
            if fmt is None:
                raise CorruptAsset("corrupt PLY header (no format line)")
            return fmt, elements, f.tell()
        if words[0] == "format" and len(words) == 3 and words[1] in (
                "ascii", "binary_little_endian", "binary_big_endian"):
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements and len(words) == 3 and words[1] in _PLY_TYPES:
            elements[-1][2].append((words[1], None))
        elif (words[0] == "property" and elements and len(words) == 5 and words[1] == "list"
              and words[2] in _PLY_TYPES and words[3] in _PLY_TYPES):
            elements[-1][2].append((words[3], words[2]))
        else:
            raise CorruptAsset(f"corrupt PLY header (unexpected line '{' '.join(words)[:40]}')")
    raise CorruptAsset("corrupt PLY header (no end_header)")


def check_ply(path: str) -> None:
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        fmt, elements, start = _ply_header(f)
        if fmt == "ascii":
            lines = f.read().count(b"\n") + 1
            needed = sum(count for _, count, _ in elements)
            if lines < needed:
                raise CorruptAsset(f"truncated PLY file ({lines} data lines for {needed} elements)")
            return
        endian = "<" if fmt == "binary_little_endian" else ">"
        pos = start
        for name, count, props in elements:
            if all(c is None for _, c in props):
                pos += count * sum(_PLY_TYPES[t] for t, _ in props)
                continue
            if count == 0:
                continue
            # Faces: every list is taken to have the length of the first element's (triangles
            # or quads throughout, as exporters write them); a shorter file is truncated.
            f.seek(pos)
            per = 0
            for item_type, count_type in props:
                if count_type is None:
                    per += _PLY_TYPES[item_type]
                    f.seek(_PLY_TYPES[item_type], os.SEEK_CUR)
                    continue
                head = f.read(_PLY_TYPES[count_type])
                if len(head) < _PLY_TYPES[count_type]:
                    raise CorruptAsset(f"truncated PLY file (element {name} is cut short)")
                n = int.from_bytes(head, "little" if endian == "<" else "big")
                per += _PLY_TYPES[count_type] + n * _PLY_TYPES[item_type]
                f.seek(n * _PLY_TYPES[item_type], os.SEEK_CUR)
            pos += count * per
        if pos > size:
            raise CorruptAsset(f"truncated PLY file ({size} bytes, the header describes {pos})")


def check_obj(path: str) -> None:
    with open(path, "rb") as f:
        data = f.read()
    if b"\0" in data:
        raise CorruptAsset("not an OBJ file (binary data in a text format)")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise CorruptAsset(f"not an OBJ file (not text: byte {e.start})") from None
    if not re.search(rb"(?m)^\s*v\s", data):
        raise CorruptAsset("OBJ file without vertices (no 'v x y z' line)")


def check_serialized(path: str) -> None:
    with open(path, "rb") as f:
        if f.read(2) != b"\x1c\x04":
            raise CorruptAsset("not a Mitsuba serialized mesh (bad magic number)")


CHECKS = {".exr": check_exr, ".png": check_png, ".jpg": check_jpeg, ".jpeg": check_jpeg,
          ".hdr": check_hdr, ".rgbe": check_hdr, ".pic": check_hdr, ".ply": check_ply,
          ".obj": check_obj, ".serialized": check_serialized}
