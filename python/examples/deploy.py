#!/usr/bin/env python3
"""Deploy a design with the Python bindings and plot it.

    python3 python/examples/deploy.py [DESIGN.json [OUTDIR]]

Loads the design (default designs/disk-cross.json), solves for the deployed equilibrium with a
progress printout, writes OUTDIR/<name>.obj and .svg (OUTDIR defaults to build/), and — when
matplotlib is installed — OUTDIR/<name>.png: the flat print layout next to the deployed 3D
shape. Without matplotlib the plot is skipped. Works with or without NumPy.
Library lookup as in kps.py (KPS_LIB, next to the module, target/release, the loader).
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))  # python/ (for kps.py) when run from a checkout

import kps  # noqa: E402


def plot(scene, closed, title, path):
    """Layout and deployed shape side by side; ``closed[r]`` tells whether rod r is a loop."""
    try:
        import matplotlib
        if not os.environ.get("MPLBACKEND"):
            matplotlib.use("Agg")  # files only, no display needed
        import matplotlib.pyplot as plt
        from matplotlib.tri import Triangulation
    except ImportError:
        print("matplotlib is not installed: skipping the plot")
        return False
    xy = [list(p) for p in scene.layout_positions()]
    xyz = [list(p) for p in scene.positions()]
    tri = [list(map(int, t)) for t in scene.triangles()]
    info = scene.info()

    def chain(r):
        idx = [int(v) for v in scene.rod_vertices(r)]
        return idx + idx[:1] if idx and closed[r] else idx  # closed rods do not repeat vertex 0

    fig = plt.figure(figsize=(11, 5))
    ax = fig.add_subplot(1, 2, 1)
    ax.set_title("print layout (mm)")
    ax.set_aspect("equal")
    if tri:
        ax.triplot(Triangulation([p[0] for p in xy], [p[1] for p in xy], tri), lw=0.2, color="0.7")
    for r in range(info.rods):
        idx = chain(r)
        if idx:
            ax.plot([xy[v][0] for v in idx], [xy[v][1] for v in idx], lw=1.5)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    ax3.set_title("deployed (mm)")
    if tri:
        ax3.plot_trisurf([p[0] for p in xyz], [p[1] for p in xyz], [p[2] for p in xyz], triangles=tri,
                         cmap="viridis", linewidth=0.05, edgecolor="0.3", alpha=0.9)
    for r in range(info.rods):
        idx = chain(r)
        if idx:
            ax3.plot([xyz[v][0] for v in idx], [xyz[v][1] for v in idx], [xyz[v][2] for v in idx], lw=2, color="k")
    extent = [max(p[k] for p in xyz) - min(p[k] for p in xyz) for k in range(3)]
    zbox = max(extent[2], 0.3 * max(extent[0], extent[1]), 1e-9)  # flat shapes: exaggerate z
    if zbox > extent[2] * 1.01:
        ax3.set_title("deployed (mm; z exaggerated %.1f×)" % (zbox / max(extent[2], 1e-9)))
    try:
        ax3.set_box_aspect([extent[0], extent[1], zbox])
    except AttributeError:  # matplotlib < 3.3
        pass
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("wrote %s" % path)
    return True


def main(argv):
    root = os.path.dirname(os.path.dirname(HERE))
    design_path = argv[1] if len(argv) > 1 else os.path.join(root, "designs", "disk-cross.json")
    out_dir = argv[2] if len(argv) > 2 else os.path.join(root, "build")
    os.makedirs(out_dir, exist_ok=True)
    print("kps %s from %s (arrays: %s)" % (kps.version_string(), kps.library_path(),
                                          "NumPy" if kps.HAVE_NUMPY else "lists"))

    def progress(iteration, residual, energy):
        if iteration % 20 == 0:
            print("  iteration %3d: residual %.3e, energy %.6g N mm" % (iteration, residual, energy))
        return False  # True would cancel

    try:
        with kps.Design.from_file(design_path) as design, kps.Scene(design) as scene:
            info = scene.info()
            print("%s: %d vertices (%d on rods), %d triangles, %d rods, %d junctions"
                  % (design.name, info.vertices, info.rod_vertices, info.triangles, info.rods, info.junctions))
            r = scene.solve(progress=progress)
            zs = [p[2] for p in scene.positions()]
            print("solve: %s after %d iterations in %.3f s, residual %.2e, energy %.6g N mm, height %.2f mm, %s"
                  % (r.status.name, r.iterations, r.seconds, r.residual, r.energy, max(zs) - min(zs),
                     "stable" if r.stable else "NOT stable"))
            base = os.path.join(out_dir, design.name or "design")
            scene.write_obj(base + ".obj")
            scene.write_svg_layout(base + ".svg")
            print("wrote %s.obj, %s.svg" % (base, base))
            closed = [bool(r.get("closed")) for r in design.to_dict()["rods"]]
            plot(scene, closed, "%s: deployed, %d iterations" % (design.name, r.iterations), base + ".png")
    except kps.KpsError as e:
        print("error: %s" % e, file=sys.stderr)
        if e.report is not None:
            print("  report: %s" % (e.report,), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
