#!/usr/bin/env python3
"""Writes the bundled example designs (JSON, format v1). Run: python3 designs/generate.py"""
import json, math, os

HERE = os.path.dirname(os.path.abspath(__file__))
FABRIC = {"stretch": 1.3, "thickness": 0.5,
          "material": {"model": "stvk", "young": 0.0472, "poisson": 0.30},
          "bending": 1.0, "holes": []}
PLA = {"young": 3310.0, "poisson": 0.36}


def base(name, pts, rods, **kw):
    d = {"kps": 1, "name": name,
         "control_points": [[round(x, 6), round(y, 6)] for x, y in pts],
         "widths": {"normal": 0.6, "binormal": 3.0}, "width_bounds": [0.1, 5.0],
         "rods": rods, "splits": [], "rod_material": PLA, "membrane": dict(FABRIC),
         "resolution": {"rod_edge": 2.0, "membrane_edge": 4.0},
         "anchors": [], "constraints": [], "initial": {"buckle": "up"}}
    d.update(kw)
    return d


def circle(n, r, cx=0.0, cy=0.0, phase=0.0):
    return [(cx + r * math.cos(phase + 2 * math.pi * k / n), cy + r * math.sin(phase + 2 * math.pi * k / n)) for k in range(n)]


def write(d):
    with open(os.path.join(HERE, d["name"] + ".json"), "w") as f:
        json.dump(d, f, indent=2)
        f.write("\n")


# Fig. 2: 120 x 120 mm square frame, four straight rods meeting in rigid corner junctions.
write(base("square-frame", [(0, 0), (120, 0), (120, 120), (0, 120)],
           [{"points": [0, 1]}, {"points": [1, 2]}, {"points": [2, 3]}, {"points": [3, 0]}]))

# The same frame with the paper's Fig. 2 widths (w_n 0.2, w_b 0.4 mm). With the DESIGN.md
# material presets the fabric overpowers these rods and goes slack (sagging, Fig. 2-iii-like):
# a hard case for the solver.
d = base("square-frame-fig2", [(0, 0), (120, 0), (120, 120), (0, 120)],
         [{"points": [0, 1]}, {"points": [1, 2]}, {"points": [2, 3]}, {"points": [3, 0]}])
d["widths"] = {"normal": 0.2, "binormal": 0.4}
write(d)

# Fig. 3 style disks: a circular boundary rod (16 control points, radius 60 mm) and inner rods.
ring = circle(16, 60.0)
write(base("disk-cross", ring + [(0, 0)],
           [{"points": list(range(16)), "closed": True},
            {"points": [0, 16, 8]}, {"points": [4, 16, 12]}]))
ring12 = circle(12, 60.0)
write(base("disk-spokes", ring12 + [(0, 0)],
           [{"points": list(range(12)), "closed": True}] +
           [{"points": [12, k]} for k in range(0, 12, 2)]))

# Ghost rod and split pin: a square with a ghost diagonal and a pinned (moment-free) corner.
write(base("square-ghost-split", [(0, 0), (120, 0), (120, 120), (0, 120)],
           [{"points": [0, 1]}, {"points": [1, 2]}, {"points": [2, 3]}, {"points": [3, 0]},
            {"points": [0, 2], "ghost": True}], splits=[1]))

# A frame with a hole, and a two-part composite.
outer = [(0, 0), (100, 0), (100, 100), (0, 100)]
inner = [(35, 35), (65, 35), (65, 65), (35, 65)]
d = base("square-with-hole", outer + inner,
         [{"points": [0, 1]}, {"points": [1, 2]}, {"points": [2, 3]}, {"points": [3, 0]},
          {"points": [4, 5]}, {"points": [5, 6]}, {"points": [6, 7]}, {"points": [7, 4]}])
d["membrane"]["holes"] = [[50, 50]]
write(d)
write(base("two-disks", circle(12, 40.0, -50, 0) + circle(12, 40.0, 50, 0),
           [{"points": list(range(12)), "closed": True},
            {"points": list(range(12, 24)), "closed": True}]))

# Rod-only scene: a pinned-pinned strip of length 100 mm (elastica benchmark).
write(base("elastica", [(0, 0), (50, 0), (100, 0)], [{"points": [0, 1, 2]}], membrane=None,
           anchors=[{"points": [0]}, {"points": [2], "offset": [-50.0, 0.0, 0.0]}],
           resolution={"rod_edge": 1.0, "membrane_edge": 2.0}))

# Catenoid: a tension film between two circular rods (radii 60 and 100 mm), both anchored.
d = base("catenoid", circle(24, 100.0) + circle(16, 60.0),
         [{"points": list(range(24)), "closed": True},
          {"points": list(range(24, 40)), "closed": True}],
         anchors=[{"rods": [0]}, {"rods": [1], "offset": [0.0, 0.0, 30.0]}])
d["membrane"] = {"stretch": 1.0, "thickness": 0.5, "material": {"model": "tension", "tension": 0.01},
                 "bending": 0.0, "holes": [[0.0, 0.0]]}
write(d)
