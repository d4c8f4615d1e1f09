"""Writes the hand-made LM-63 files of this folder: one per edition, layout and syntax feature
that no redistributable real file shows (see README.md). Each tabulates a formula whose flux
is known in closed form; the file's lumens (or its [_LUMENS] keyword for absolute photometry)
is that flux.

    .venv/bin/python tests/data/ies/make_handmade.py
"""
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
PI = math.pi
FLUX_COS = 1000 * PI                 # int 1000 cos(theta) over the lower hemisphere
FLUX_B = 1000 * 4 / 3 * PI / 2       # int 1000 cos^2 H cos^2 V (1 + odd terms) dOmega


def rows(values, per_line=7, sep=" "):
    """Numbers wrapped `per_line` to a line, as exporters do."""
    text = [f"{v:.6g}" for v in np.ravel(values)]
    return [sep.join(text[k:k + per_line]) for k in range(0, len(text), per_line)]


def table(theta, phi, intensity):
    """candela[h, v] of intensity(theta_deg, phi_deg)."""
    t, p = np.meshgrid(np.radians(theta), np.radians(phi))
    return intensity(t, p)


def write(name, head, lamp_line, ballast_line, vertical, horizontal, candela, newline="\n",
          sep=" ", tail=""):
    lines = head + [lamp_line, ballast_line] + rows(vertical, 10, sep) + rows(horizontal, 10, sep)
    lines += rows(candela, 7, sep)
    with open(os.path.join(HERE, name), "w", newline="") as f:
        f.write(newline.join(lines) + newline + tail)


def main():
    theta = np.arange(0, 91, 5.0)
    cos_c = table(theta, [0.0], lambda t, p: 1000 * np.cos(t))
    # 1986: free text until TILT=, commas as separators.
    write("handmade_1986_commas.ies",
          ["SHADELAB TEST LAB   REPORT 1986-1", "A DOWNLIGHT, I = 1000 COS(THETA)", "TILT=NONE"],
          f"1,{FLUX_COS:.2f},1,{len(theta)},1,1,2,0,0,0", "1,1,60", theta, [0], cos_c, sep=",")
    # 1991: the ballast factor (0.9) and the ballast-lamp photometric factor (0.8) scale candela.
    write("handmade_1991_ballast.ies",
          ["IESNA91", "[TEST] shadelab 1991", "[MANUFAC] shadelab", "TILT=NONE"],
          f"1 {FLUX_COS:.2f} 2 {len(theta)} 1 1 2 0 0 0", "0.9 0.8 60", theta, [0], cos_c / 2)
    # 2019: keywords with spaces and punctuation, [MORE], the file generation type 1.10000
    # in the place older editions keep the ballast-lamp factor (it must not scale candela).
    phi_q = np.arange(0, 91, 15.0)
    quad = table(theta, phi_q, lambda t, p: 800 * np.cos(t) * (1 + 0.3 * np.cos(2 * p)))
    write("handmade_2019_keywords.ies",
          ["IES:LM-63-2019", "[TEST] shadelab 2019-1", "[TESTLAB] shadelab", "[ISSUEDATE] 2026-12-15",
           "[MANUFAC] shadelab", "[LUMINAIRE] quadrant LED panel, 800 cos(theta) (1 + 0.3 cos 2 phi)",
           "[MORE] second line of the luminaire text", "[_LED DRIVER] constant current, 350 mA",
           "[_TOTAL INPUT ] 24 W", "[FILEGENINFO] computed, not measured", f"[_LUMENS] {800 * PI:.2f}",
           "[OTHER]: text after the bracket, (punctuation) & more", "TILT=NONE"],
          f"1 -1 1 {len(theta)} {len(phi_q)} 1 2 0.3 0.3 0", "1 1.10000 24", theta, phi_q, quad)
    # TILT=INCLUDE (lamp vertical: geometry 1), bilateral about the 0-180 plane.
    phi_b = np.arange(0, 181, 22.5)
    bil = table(theta, phi_b, lambda t, p: 1000 * np.cos(t) * (1 + 0.4 * np.cos(p)))
    write("handmade_tilt_include.ies",
          ["IESNA:LM-63-2002", "[TEST] shadelab tilt", "[MANUFAC] shadelab", "[LAMP] metal halide",
           "TILT=INCLUDE", "1", "7", "0 15 30 45 60 75 90", "1 0.98 0.95 0.9 0.85 0.8 0.75"],
          f"1 {FLUX_COS:.2f} 1 {len(theta)} {len(phi_b)} 1 2 0 0 0", "1 1 150", theta, phi_b, bil)
    # TILT=<file> (geometry 3), no symmetry.
    phi_n = np.arange(0, 361, 22.5)
    none = table(theta, phi_n, lambda t, p: 1000 * np.cos(t) * (1 + 0.4 * np.cos(p) + 0.2 * np.sin(p)))
    write("handmade_tilt_file.ies",
          ["IESNA:LM-63-1995", "[TEST] shadelab tilt file", "[MANUFAC] shadelab",
           "TILT=handmade_tilt_file.tlt"],
          f"1 {FLUX_COS:.2f} 1 {len(theta)} {len(phi_n)} 1 2 0 0 0", "1 1 150", theta, phi_n, none)
    with open(os.path.join(HERE, "handmade_tilt_file.tlt"), "w") as f:
        f.write("3\n4\n0 30 60 90\n1 0.9 0.7 0.6\n")
    # Bilateral about the 90-270 plane: I(phi) = I(180 - phi).
    phi_9 = np.arange(90, 271, 22.5)
    b90 = table(theta, phi_9, lambda t, p: 1000 * np.cos(t) * (1 + 0.4 * np.sin(p)))
    write("handmade_90_270.ies", ["IESNA:LM-63-2002", "[TEST] shadelab 90-270", "TILT=NONE"],
          f"1 {FLUX_COS:.2f} 1 {len(theta)} {len(phi_9)} 1 2 0 0 0", "1 1 10", theta, phi_9, b90)
    # Type B floodlights: H (rows) and V (columns) from -90 to 90, and H from 0 (lateral symmetry).
    hv = np.arange(-90, 91, 5.0)

    def flood(h, v):
        return 1000 * np.cos(h) ** 2 * np.cos(v) ** 2 * (1 + 0.5 * np.sin(h)) * (1 + 0.25 * np.sin(v))

    h_grid, v_grid = np.meshgrid(np.radians(hv), np.radians(hv), indexing="ij")
    write("handmade_type_b.ies", ["IESNA:LM-63-2002", "[TEST] shadelab type B", "TILT=NONE"],
          f"1 {FLUX_B:.2f} 1 {len(hv)} {len(hv)} 2 2 0 0 0", "1 1 50", hv, hv, flood(h_grid, v_grid))
    h0 = np.arange(0, 91, 5.0)
    h_grid, v_grid = np.meshgrid(np.radians(h0), np.radians(hv), indexing="ij")
    lateral = 1000 * np.cos(h_grid) ** 2 * np.cos(v_grid) ** 2 * (1 + 0.25 * np.sin(v_grid))
    write("handmade_type_b_lateral.ies", ["IESNA:LM-63-2002", "[TEST] shadelab type B lateral", "TILT=NONE"],
          f"1 {FLUX_B:.2f} 1 {len(hv)} {len(h0)} 2 2 0 0 0", "1 1 50", hv, h0, lateral)
    # Type A: V is the elevation (dOmega = cos V dV dH); the same formula with H and V swapped.
    h_grid, v_grid = np.meshgrid(np.radians(hv), np.radians(hv), indexing="ij")
    write("handmade_type_a.ies", ["IESNA:LM-63-2002", "[TEST] shadelab type A", "TILT=NONE"],
          f"1 {FLUX_B:.2f} 1 {len(hv)} {len(hv)} 3 2 0 0 0", "1 1 50", hv, hv, flood(v_grid, h_grid))
    # CRLF line ends, an END line and blank lines after the table; and a DOS ^Z.
    write("handmade_end_crlf.ies", ["IESNA:LM-63-2002", "[TEST] shadelab END", "TILT=NONE"],
          f"1 {FLUX_COS:.2f} 1 {len(theta)} 1 1 2 0 0 0", "1 1 60", theta, [0], cos_c,
          newline="\r\n", tail="END\r\n\r\n\r\n")
    write("handmade_ctrl_z.ies", ["IESNA:LM-63-1995", "[TEST] shadelab ^Z", "TILT=NONE"],
          f"1 {FLUX_COS:.2f} 1 {len(theta)} 1 1 2 0 0 0", "1 1 60", theta, [0], cos_c,
          newline="\r\n", tail="\x1a")


if __name__ == "__main__":
    main()
