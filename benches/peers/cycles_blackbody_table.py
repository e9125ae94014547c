#!/usr/bin/env python3
# Turns Cycles' measured blackbody pixels (cycles_blackbody.csv, written by cycles_swatches.py
# from cycles_blackbody_temps.csv) into src/emission/cycles_blackbody_table.rs: the colour
# c(T) = pixel / (5.670373e-8 · 1e-6 / π · T⁴) at each of the 1024 ladder temperatures, and the
# constant colours Cycles uses below 800 K and above 12000 K (measured at 700 K and 15000 K).
#
#   python3 benches/peers/cycles_blackbody_table.py benches/peers/cycles_blackbody.csv \
#       > src/emission/cycles_blackbody_table.rs
import math
import sys

K = 5.670373e-8 * 1e-6 / math.pi
rows = []
for line in open(sys.argv[1]):
    if line.startswith("kelvin"):
        continue
    t, r, g, b = map(float, line.split(","))
    rows.append((t, [v / (K * t ** 4) for v in (r, g, b)]))
ladder = [row for row in rows if 800.0 <= row[0] <= 12000.0 * (1 + 1e-9)]
below = [row for row in rows if row[0] < 800.0]
above = [row for row in rows if row[0] > 12000.0 * (1 + 1e-9)]
assert len(ladder) == 1024 and len(below) == 1 and len(above) == 1, (len(ladder), len(below), len(above))
for i, (t, _) in enumerate(ladder):
    assert abs(t / (800.0 * 15.0 ** (i / 1023)) - 1) < 1e-9, (i, t)


def rgb(c):
    return "[" + ", ".join(f"{v:.7e}" for v in c) + "]"


print("//! Blender Cycles' blackbody colour as measured from Blender 3.4.1's own renders (no code of")
print("//! Blender's): `tests/data/cycles/cycles_swatches.py` renders one emissive Principled Volume cube")
print("//! per temperature; `benches/peers/cycles_blackbody_table.py` wrote this file from the pixels")
print("//! divided by 5.670373e-8 · 1e-6 / π · T⁴. Linear Rec.709, luminance ≈ 1. Generated: do not edit.")
print()
print("/// Table temperatures: `CYCLES_T_LOW · (CYCLES_T_HIGH / CYCLES_T_LOW)^(i / 1023)`, i = 0 … 1023.")
print("pub const CYCLES_T_LOW: f32 = 800.0;")
print("pub const CYCLES_T_HIGH: f32 = 12000.0;")
print(f"/// The colour Cycles holds below 800 K (measured at {below[0][0]:g} K).")
print(f"pub const CYCLES_BELOW: [f32; 3] = {rgb(below[0][1])};")
print(f"/// The colour Cycles holds above 12000 K (measured at {above[0][0]:g} K).")
print(f"pub const CYCLES_ABOVE: [f32; 3] = {rgb(above[0][1])};")
print("/// c(T) on the geometric ladder.")
print("#[rustfmt::skip]")
print("pub const CYCLES_COLOUR: [[f32; 3]; 1024] = [")
for t, c in ladder:
    print(f"    {rgb(c)},")
print("];")
