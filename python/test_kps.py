#!/usr/bin/env python3
"""Tests of python/kps.py (unittest, standard library only; NumPy optional).

    KPS_LIB=target/release/libkps.so python3 python/test_kps.py [-v]
    KPS_NO_NUMPY=1 ...   # the same suite with plain lists instead of NumPy arrays

Run by tests/packaging.rs (cargo test --release) with and without NumPy. KPS_EXPECT_NUMPY=1
makes the suite fail unless NumPy is in use (so a broken NumPy install cannot pass silently).
"""

import copy
import gc
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import threading
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.environ.get("KPS_ROOT") or os.path.dirname(HERE)
sys.path.insert(0, HERE)

import kps  # noqa: E402
from kps import KpsError, Status  # noqa: E402

DESIGNS = os.path.join(ROOT, "designs")
DISK = os.path.join(DESIGNS, "disk-cross.json")

SQUARE = {
    "kps": 1,
    "control_points": [[0, 0], [100, 0], [100, 100], [0, 100]],
    "widths": {"normal": 0.6, "binormal": 3.0},
    "rods": [{"points": [0, 1, 2, 3], "closed": True}],
    "rod_material": {"young": 3310.0, "poisson": 0.36},
    "membrane": {"stretch": 1.3, "material": {"model": "stvk", "young": 0.0472, "poisson": 0.3}},
    "resolution": {"rod_edge": 4.0, "membrane_edge": 8.0},
}


def header_text():
    with open(os.path.join(ROOT, "include", "kps.h"), encoding="utf-8") as fh:
        return fh.read()


def rows(a):
    """Rows of an (N, k) result as lists (NumPy array or list of lists)."""
    return [list(r) for r in a]


class Base(unittest.TestCase):
    def assertKpsError(self, status, fn, *args, **kw):
        with self.assertRaises(KpsError) as cm:
            fn(*args, **kw)
        e = cm.exception
        self.assertEqual(e.status, status, str(e))
        self.assertEqual(e.name, "KPS_" + status.name)
        self.assertIsInstance(e.message, str)
        return e

    def assertArrayType(self, a, kind):
        if kps.HAVE_NUMPY:
            import numpy as np
            self.assertIsInstance(a, np.ndarray)
            self.assertEqual(a.dtype, np.float64 if kind == "f" else np.uint32)
        else:
            self.assertIsInstance(a, list)


class LibraryTest(Base):
    def test_numpy_mode(self):
        disabled = os.environ.get("KPS_NO_NUMPY", "") not in ("", "0")
        if disabled:
            self.assertFalse(kps.HAVE_NUMPY)
        if os.environ.get("KPS_EXPECT_NUMPY") == "1":
            self.assertTrue(kps.HAVE_NUMPY, "KPS_EXPECT_NUMPY=1 but kps does not use NumPy")
        print("\n    arrays: %s; library: %s" % ("NumPy" if kps.HAVE_NUMPY else "lists", kps.library_path()),
              file=sys.stderr)

    def test_version_matches_header(self):
        h = header_text()
        ver = tuple(int(re.search(r"#define KPS_VERSION_%s (\d+)" % k, h).group(1)) for k in ("MAJOR", "MINOR", "PATCH"))
        self.assertEqual(kps.version(), ver)
        self.assertEqual(kps.version_string(), "%d.%d.%d" % ver)
        self.assertEqual(kps.SONAME_MAJOR, ver[0])

    def test_status_enum_matches_header(self):
        h = header_text()
        codes = dict((n, int(v)) for n, v in re.findall(r"^\s+(KPS_(?:OK|ERROR_\w+)) = (\d+),", h, re.M))
        self.assertEqual(codes, {"KPS_" + s.name: int(s) for s in Status})
        for s in Status:
            self.assertEqual(kps.status_name(s), "KPS_" + s.name)
        self.assertEqual(kps.status_name(99), "KPS_UNKNOWN_STATUS")

    def test_load_is_idempotent(self):
        path = kps.library_path()
        self.assertEqual(kps.load(), path)
        self.assertEqual(kps.load(path), path)
        with self.assertRaises(RuntimeError):
            kps.load(os.path.join(HERE, "not-the-loaded-libkps.so"))

    def test_c_functions_covered(self):
        """Every function of include/kps.h is bound (or behind a placeholder)."""
        declared = set(re.findall(r"\b(kps_\w+)\(", header_text()))
        unbound = sorted(declared - set(kps.KNOWN_C_FUNCTIONS))
        if unbound:
            self.skipTest("python/kps.py does not bind %s yet (new in include/kps.h)" % ", ".join(unbound))

    def test_error_str(self):
        e = KpsError(5, "KPS_ERROR_INVALID_DESIGN", "rods: no rods", "kps_design_from_json")
        self.assertEqual(e.status, Status.ERROR_INVALID_DESIGN)
        self.assertEqual(str(e), "kps_design_from_json: KPS_ERROR_INVALID_DESIGN: rods: no rods")
        self.assertEqual(KpsError(77, "KPS_UNKNOWN_STATUS", "?").status, 77)


class DesignTest(Base):
    def test_from_file_and_round_trip(self):
        for name in sorted(os.listdir(DESIGNS)):
            if not name.endswith(".json"):
                continue
            with self.subTest(design=name):
                with kps.Design.from_file(os.path.join(DESIGNS, name)) as d:
                    text = d.to_json()
                    with open(os.path.join(DESIGNS, name), encoding="utf-8") as fh:
                        src = json.load(fh)
                    doc = json.loads(text)
                    self.assertEqual(doc["kps"], 1)
                    self.assertEqual(d.name, src["name"])
                    self.assertEqual(len(doc["control_points"]), len(src["control_points"]))
                    with kps.Design.from_json(text) as d2, kps.Design.from_json(text.encode()) as d3:
                        self.assertEqual(d2.to_json(), text)
                        self.assertEqual(d3.to_json(), text)
                    self.assertEqual(d.parameter_count, 4 * len(src["control_points"]))

    def test_constructors(self):
        with kps.Design(SQUARE) as a, kps.Design(json.dumps(SQUARE)) as b, kps.Design.from_dict(SQUARE) as c:
            self.assertEqual(a.to_json(), b.to_json())
            self.assertEqual(a.to_json(), c.to_json())
            with kps.Design(a) as copy_of_a:
                self.assertEqual(copy_of_a.to_json(), a.to_json())
                self.assertNotEqual(copy_of_a.handle, a.handle)
        with self.assertRaises(TypeError):
            kps.Design(42)
        # canonical output makes defaults explicit
        with kps.Design(SQUARE) as d:
            doc = d.to_dict()
        self.assertEqual(doc["membrane"]["thickness"], 0.5)
        self.assertEqual(doc["membrane"]["bending"], 1.0)
        self.assertEqual(doc["width_bounds"], [0.3, 6.0])
        self.assertEqual(doc["initial"], {"buckle": "up"})
        self.assertEqual(doc["rods"][0]["ghost"], False)

    def test_parameters_get_set(self):
        with kps.Design(SQUARE) as d:
            p = d.parameters
            self.assertArrayType(p, "f")
            self.assertEqual(len(p), 16)
            self.assertEqual(list(p[:8]), [0, 0, 100, 0, 100, 100, 0, 100])
            self.assertEqual(list(p[8:12]), [0.6] * 4)
            self.assertEqual(list(p[12:]), [3.0] * 4)
            q = list(p)
            q[2] = 110.0
            q[8] = 0.7
            d.parameters = q  # a list is accepted in both modes
            self.assertEqual(d.get_parameters()[2], 110.0)
            doc = d.to_dict()
            self.assertEqual(doc["control_points"][1], [110.0, 0.0])
            self.assertEqual(doc["widths"]["normal"], [0.7, 0.6, 0.6, 0.6])
            d.set_parameters(tuple(q))
            if kps.HAVE_NUMPY:
                import numpy as np
                d.set_parameters(np.asarray(q, dtype=np.float32).reshape(4, 4))  # converted, flattened
                self.assertAlmostEqual(float(d.parameters[8]), 0.7, places=6)

    def test_parameter_errors_leave_design_unchanged(self):
        with kps.Design(SQUARE) as d:
            before = d.to_json()
            q = list(d.parameters)
            bad = list(q)
            bad[0] = math.nan
            e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, d.set_parameters, bad)
            self.assertIn("parameters[0]", e.message)
            self.assertEqual(e.function, "kps_design_set_parameters")
            self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, d.set_parameters, q[:-1])
            bad = list(q)
            bad[8] = 100.0  # a width beyond width_bounds
            e = self.assertKpsError(Status.ERROR_INVALID_DESIGN, d.set_parameters, bad)
            self.assertIn("width_bounds", e.message)
            self.assertEqual(d.to_json(), before)

    def test_clone_is_independent(self):
        with kps.Design(SQUARE) as d:
            c = d.clone()
            q = list(c.parameters)
            q[0] = -5.0
            c.parameters = q
            self.assertEqual(d.parameters[0], 0.0)
            self.assertEqual(c.parameters[0], -5.0)
            self.assertEqual(copy.copy(d).to_json(), d.to_json())
            self.assertEqual(copy.deepcopy(d).to_json(), d.to_json())
            c.close()

    def test_errors(self):
        e = self.assertKpsError(Status.ERROR_PARSE, kps.Design.from_json, '{"kps": 1,\n "x": ]')
        self.assertIn("line 2", e.message)
        self.assertKpsError(Status.ERROR_PARSE, kps.Design.from_json, b'{"name": "\xc3\x28"}')
        doc = json.loads(json.dumps(SQUARE))
        doc["rods"][0]["points"] = [0, 1, 2, 9]
        e = self.assertKpsError(Status.ERROR_INVALID_DESIGN, kps.Design.from_dict, doc)
        self.assertIn("rods[0].points[3]", e.message)
        self.assertIn("control point 9 does not exist", e.message)
        self.assertIn("rods[0].points[3]", str(e))
        doc = json.loads(json.dumps(SQUARE))
        doc["membrane"]["strech"] = 1.2
        e = self.assertKpsError(Status.ERROR_INVALID_DESIGN, kps.Design, doc)
        self.assertIn("membrane.strech: unknown key", e.message)
        e = self.assertKpsError(Status.ERROR_IO, kps.Design.from_file, os.path.join(ROOT, "no", "such.json"))
        self.assertEqual(e.function, "kps_design_from_file")


class HandleTest(Base):
    def test_context_manager_and_close(self):
        with kps.Design(SQUARE) as d:
            self.assertFalse(d.closed)
            raw = d.handle
        self.assertTrue(d.closed)
        self.assertIsNone(d.handle)
        self.assertIn("closed", repr(d))
        e = self.assertKpsError(Status.ERROR_INVALID_HANDLE, d.to_json)
        self.assertIn("closed", e.message)
        self.assertKpsError(Status.ERROR_INVALID_HANDLE, lambda: d.parameters)
        self.assertKpsError(Status.ERROR_INVALID_HANDLE, kps.Scene, d)
        d.close()  # idempotent
        # the C handle really is gone: freeing it again is rejected by the registry
        self.assertEqual(kps._lib().kps_design_free(raw), Status.ERROR_INVALID_HANDLE)

    def test_each_handle_freed_exactly_once(self):
        gc.collect()
        freed0, failed0 = kps.free_stats["freed"], kps.free_stats["failed"]
        with kps.Design(SQUARE) as d:
            s = kps.Scene(d)
            d2 = s.get_design()
            d3 = d.clone()
        d.close()
        s_raw, d2_raw, d3_raw = s.handle, d2.handle, d3.handle
        self.assertEqual(kps.free_stats["freed"], freed0 + 1)
        s.close()
        s.close()
        self.assertEqual(kps.free_stats["freed"], freed0 + 2)
        del d2, d3  # finalizers on garbage collection
        gc.collect()
        self.assertEqual(kps.free_stats["freed"], freed0 + 4)
        self.assertEqual(kps.free_stats["failed"], failed0)
        lib = kps._lib()
        for raw, free in ((s_raw, lib.kps_scene_free), (d2_raw, lib.kps_design_free), (d3_raw, lib.kps_design_free)):
            self.assertEqual(free(raw), Status.ERROR_INVALID_HANDLE)
        del s
        gc.collect()
        self.assertEqual(kps.free_stats["freed"], freed0 + 4)
        self.assertEqual(kps.free_stats["failed"], failed0)

    def test_scene_outlives_its_design(self):
        d = kps.Design(SQUARE)
        s = kps.Scene(d)
        d.close()
        with s:
            self.assertEqual(s.info().parameters, 16)
            with s.get_design() as back, kps.Design(SQUARE) as again:
                self.assertEqual(back.to_json(), again.to_json())

    def test_type_errors(self):
        with self.assertRaises(TypeError):
            kps.Scene(SQUARE)
        with kps.Scene.from_file(DISK) as s:
            with self.assertRaises(TypeError):
                s.set_design("not a design")


class SceneQueryTest(Base):
    @classmethod
    def setUpClass(cls):
        cls.design = kps.Design.from_file(DISK)
        cls.scene = kps.Scene(cls.design)
        with open(DISK, encoding="utf-8") as fh:
            cls.src = json.load(fh)

    @classmethod
    def tearDownClass(cls):
        cls.scene.close()
        cls.design.close()

    def test_info(self):
        i = self.scene.info()
        self.assertIsInstance(i, kps.SceneInfo)
        self.assertEqual(i.rods, 3)
        self.assertEqual(i.parameters, 4 * len(self.src["control_points"]))
        self.assertGreater(i.triangles, 0)
        self.assertLess(i.rod_vertices, i.vertices)
        self.assertGreaterEqual(i.dofs, 3 * i.vertices)
        self.assertEqual(i.junctions, 5)

    def test_layout_and_positions(self):
        i = self.scene.info()
        xy = self.scene.layout_positions()
        xyz = self.scene.positions()
        self.assertArrayType(xy, "f")
        self.assertArrayType(xyz, "f")
        if kps.HAVE_NUMPY:
            self.assertEqual(xy.shape, (i.vertices, 2))
            self.assertEqual(xyz.shape, (i.vertices, 3))
        xy, xyz = rows(xy), rows(xyz)
        self.assertEqual(len(xy), i.vertices)
        for a, b in zip(xy, xyz):  # flat before any solve
            self.assertEqual(a, b[:2])
            self.assertEqual(b[2], 0.0)

    def test_triangles(self):
        i = self.scene.info()
        tri = self.scene.triangles()
        self.assertArrayType(tri, "u")
        tri = rows(tri)
        xy = rows(self.scene.layout_positions())
        self.assertEqual(len(tri), i.triangles)
        for a, b, c in tri:
            self.assertLess(max(a, b, c), i.vertices)
            area2 = ((xy[b][0] - xy[a][0]) * (xy[c][1] - xy[a][1]) - (xy[b][1] - xy[a][1]) * (xy[c][0] - xy[a][0]))
            self.assertGreater(area2, 0.0)

    def test_control_points_and_rods(self):
        xy = rows(self.scene.layout_positions())
        for k, (x, y) in enumerate(self.src["control_points"]):
            v = self.scene.control_point_vertex(k)
            self.assertIsInstance(v, int)
            self.assertAlmostEqual(xy[v][0], x, places=9)
            self.assertAlmostEqual(xy[v][1], y, places=9)
        q = len(self.src["control_points"])
        e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, self.scene.control_point_vertex, q)
        self.assertEqual(e.function, "kps_scene_control_point_vertex")
        self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, self.scene.control_point_vertex, -1)
        info = self.scene.info()
        seen = set()
        for r in range(info.rods):
            idx = self.scene.rod_vertices(r)
            self.assertArrayType(idx, "u")
            idx = [int(v) for v in idx]
            self.assertGreaterEqual(len(idx), 2)
            self.assertEqual(len(set(idx)), len(idx))
            self.assertLess(max(idx), info.rod_vertices)
            seen.update(idx)
        self.assertEqual(len(seen), info.rod_vertices)
        # the closed ring starts at control point 0 and the cross passes through the centre
        self.assertEqual(int(self.scene.rod_vertices(0)[0]), self.scene.control_point_vertex(0))
        self.assertIn(self.scene.control_point_vertex(16), [int(v) for v in self.scene.rod_vertices(1)])
        self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, self.scene.rod_vertices, info.rods)
        self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, self.scene.rod_vertices, -1)

    def test_get_design(self):
        with self.scene.get_design() as d:
            self.assertEqual(d.to_json(), self.design.to_json())
        with self.scene.design as d:
            self.assertEqual(d.name, "disk-cross")

    def test_control_points_by_index(self):
        with self.design.clone() as d:
            q = d.control_point_count
            self.assertEqual(4 * q, d.parameter_count)
            p = list(d.get_parameters())
            self.assertEqual(d.control_point(1), (p[2], p[3]))
            d.set_control_point(1, p[2] + 0.5, p[3])
            self.assertEqual(d.control_point(1), (p[2] + 0.5, p[3]))
            e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, d.control_point, q)
            self.assertIn("does not exist", e.message)

    def test_progress_info(self):
        with kps.Scene(self.design) as s:
            seen = []
            s.solve(progress_info=seen.append)
            self.assertTrue(seen)
            fr = [p.fraction for p in seen]
            self.assertTrue(all(b >= a for a, b in zip(fr, fr[1:])))
            self.assertEqual(fr[-1], 1.0)
            self.assertEqual(seen[-1].phase, "final")
            self.assertTrue(all(p.phase in kps.PHASES for p in seen))
            self.assertEqual(seen[-1].level, seen[-1].levels)

    def test_writers(self):
        with tempfile.TemporaryDirectory(prefix="kps-py-") as tmp:
            for method, name, magic in ((self.scene.write_obj, "a.obj", b"# kps"), (self.scene.write_ply, "a.ply", b"ply"),
                                        (self.scene.write_svg_layout, "a.svg", b"<?xml"),
                                        (self.scene.write_obj_solids, "s.obj", b"# kps"),
                                        (self.scene.write_stl, "a.stl", b"kps ")):
                path = os.path.join(tmp, name)
                method(path)
                with open(path, "rb") as fh:
                    self.assertTrue(fh.read().startswith(magic), name)
                e = self.assertKpsError(Status.ERROR_IO, method, os.path.join(tmp, "missing-dir", name))
                self.assertTrue(e.message)
            from pathlib import Path
            self.scene.write_obj(Path(tmp) / "pathlike.obj")
            # Any positions: the layout lifted by 1 mm, read back.
            lifted = [[p[0], p[1], 1.0] for p in self.scene.layout_positions()]
            self.scene.write_obj(os.path.join(tmp, "lifted.obj"), positions=lifted)
            with open(os.path.join(tmp, "lifted.obj"), encoding="utf-8") as fh:
                zs = [float(line.split()[3]) for line in fh if line.startswith("v ")]
            self.assertEqual(len(zs), self.scene.info().vertices)
            self.assertTrue(all(z == 1.0 for z in zs))
            self.assertKpsError(Status.ERROR_BUFFER_TOO_SMALL, self.scene.write_obj,
                                os.path.join(tmp, "short.obj"), positions=[[0.0, 0.0, 0.0]])
            with open(os.path.join(tmp, "a.obj"), encoding="utf-8") as fh:
                obj = fh.read()
            v = sum(1 for line in obj.splitlines() if line.startswith("v "))
            f = sum(1 for line in obj.splitlines() if line.startswith("f "))
            self.assertEqual(v, self.scene.info().vertices)
            self.assertEqual(f, self.scene.info().triangles)


class PrintPathsTest(Base):
    """kps_scene_write_print_paths through Scene.write_print_paths (disk-cross: w_n 0.6, w_b 3)."""

    @classmethod
    def setUpClass(cls):
        cls.design = kps.Design.from_file(DISK)
        cls.scene = kps.Scene(cls.design)

    @classmethod
    def tearDownClass(cls):
        cls.scene.close()
        cls.design.close()

    def test_gcode_and_polylines(self):
        with tempfile.TemporaryDirectory(prefix="kps-py-") as tmp:
            g = os.path.join(tmp, "a.gcode")
            self.scene.write_print_paths(g)
            with open(g, encoding="utf-8") as fh:
                text = fh.read()
            self.assertIn("\nG21\nG90\nM82\n", text)
            self.assertEqual(text.count("\nG92 E0\n"), 6)  # round(0.6 / 0.1) layers
            self.assertIn("; rod 0 pass 8/8 closed\n", text)  # ceil(3 / 0.4) passes
            p = os.path.join(tmp, "a.txt")
            self.scene.write_print_paths(p, format="polylines", max_line_width=3.0, layer_height=0.3,
                                         origin_x=50, home=False)
            with open(p, encoding="utf-8") as fh:
                lines = fh.read().splitlines()
            self.assertEqual(lines[0], "kps-print-paths 1")
            self.assertIn("layers 2", lines)
            self.assertEqual(lines[-1], "end")
            self.scene.write_print_paths(os.path.join(tmp, "b.gcode"), format=kps.PRINT_GCODE, home=False)
            with open(os.path.join(tmp, "b.gcode"), encoding="utf-8") as fh:
                self.assertNotIn("\nG28\n", fh.read())

    def test_errors(self):
        with tempfile.TemporaryDirectory(prefix="kps-py-") as tmp:
            path = os.path.join(tmp, "x.gcode")
            e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, self.scene.write_print_paths, path,
                                    layer_height=-1)
            self.assertIn("opts.layer_height", e.message)
            e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, self.scene.write_print_paths, path,
                                    format=5)
            self.assertIn("opts.format", e.message)
            self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, self.scene.write_print_paths, path,
                                format="stl")
            with self.assertRaises(TypeError):
                self.scene.write_print_paths(path, nozzle=0.4)
            self.assertFalse(os.path.exists(path))
            self.assertKpsError(Status.ERROR_IO, self.scene.write_print_paths,
                                os.path.join(tmp, "missing-dir", "x.gcode"))


class SolveTest(Base):
    """One disk-cross solve shared by the tests that need an equilibrium."""

    @classmethod
    def setUpClass(cls):
        cls.scene = kps.Scene.from_file(DISK)
        cls.calls = []
        cls.report = cls.scene.solve(progress=lambda it, res, en: cls.calls.append((it, res, en)))

    @classmethod
    def tearDownClass(cls):
        cls.scene.close()

    def test_report(self):
        r = self.report
        self.assertIsInstance(r, kps.SolveReport)
        self.assertEqual(r.status, Status.OK)
        self.assertTrue(r.stable)
        self.assertGreater(r.iterations, 0)
        self.assertLessEqual(r.residual, 1e-9)
        self.assertTrue(math.isfinite(r.energy))
        self.assertGreater(r.min_eigenvalue, 0.0)
        self.assertGreaterEqual(r.seconds, 0.0)
        print("\n    disk-cross: %d iterations, residual %.2e, energy %.6f N*mm, %.3f s"
              % (r.iterations, r.residual, r.energy, r.seconds), file=sys.stderr)

    def test_progress_arguments(self):
        its = [c[0] for c in self.calls]
        self.assertEqual(its[0], 0)
        self.assertEqual(its, sorted(its))
        self.assertGreaterEqual(len(its), self.report.iterations)
        for it, res, en in self.calls:
            self.assertIsInstance(it, int)
            self.assertTrue(math.isfinite(res) and math.isfinite(en))

    def test_deployed_shape(self):
        xyz = rows(self.scene.positions())
        zs = [p[2] for p in xyz]
        self.assertTrue(all(math.isfinite(c) for p in xyz for c in p))
        self.assertGreater(max(zs) - min(zs), 5.0)  # it buckled out of the plane

    def test_coarse_start_option(self):
        # disk-cross (about 1 400 vertices) is below the default threshold; from 1000 vertices
        # it first solves at twice the edge lengths and lands on the same equilibrium.
        with kps.Scene.from_file(DISK) as s:
            r = s.solve(coarse_start_vertices=1000)
            self.assertTrue(r.stable)
            self.assertLessEqual(abs(r.energy - self.report.energy), 1e-8 * abs(self.report.energy))
        with kps.Scene.from_file(DISK) as s:
            e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, s.solve, coarse_start_vertices=-1)
            self.assertIn("coarse_start_vertices", e.message)

    def test_resolve_is_a_no_op(self):
        before = rows(self.scene.positions())
        r = self.scene.solve()
        self.assertEqual(r.iterations, 0)
        self.assertEqual(rows(self.scene.positions()), before)
        s = self.scene.step()  # at an equilibrium there is nothing left to do
        self.assertLessEqual(s.iterations, 1)
        self.assertTrue(s.stable)

    def test_forward_edit_warm_start(self):
        with self.scene.get_design() as d, kps.Scene(d) as s:
            s.solve()
            cold = s.info()
            p = list(d.parameters)
            q = len(p) // 4
            for k in range(2 * q, 4 * q):  # widths × 1.05
                p[k] *= 1.05
            d.parameters = p
            s.set_design(d)
            self.assertEqual(s.info(), cold)  # same topology: mesh kept
            r = s.solve()
            self.assertTrue(r.stable)
            self.assertLess(r.iterations, self.report.iterations)
            with s.get_design() as back:
                self.assertAlmostEqual(float(back.parameters[2 * q]), 0.6 * 1.05, places=12)


class SolveControlTest(Base):
    """Cancel, failures and threads (partial solves only)."""

    def test_cancel(self):
        with kps.Scene.from_file(DISK) as s:
            seen = []
            e = self.assertKpsError(Status.ERROR_CANCELLED, s.solve,
                                    progress=lambda it, res, en: seen.append(it) or len(seen) >= 3)
            self.assertEqual(seen, [0, 1, 2])
            self.assertIn("cancel", e.message.lower())
            self.assertIsNotNone(e.report)
            self.assertEqual(e.report.status, Status.ERROR_CANCELLED)
            self.assertEqual(e.report.iterations, 2)
            self.assertFalse(e.report.stable)
            # check=False returns the report instead
            r = s.solve(progress=lambda *a: True, check=False)
            self.assertEqual(r.status, Status.ERROR_CANCELLED)
            self.assertEqual(r.iterations, 0)
            self.assertTrue(all(math.isfinite(c) for p in rows(s.positions()) for c in p))
            self.assertEqual(s.step().iterations, 1)  # still usable

    def test_exception_in_callback_propagates(self):
        class Stop(Exception):
            pass

        def progress(it, res, en):
            if it == 1:
                raise Stop("from the callback")

        with kps.Scene.from_file(DISK) as s:
            with self.assertRaises(Stop):
                s.solve(progress=progress)
            self.assertEqual(s.info().rods, 3)

    def test_not_converged(self):
        with kps.Scene.from_file(DISK) as s:
            e = self.assertKpsError(Status.ERROR_NOT_CONVERGED, s.solve, max_iterations=2)
            self.assertEqual(e.report.status, Status.ERROR_NOT_CONVERGED)
            self.assertLessEqual(e.report.iterations, 2)
            self.assertFalse(e.report.stable)
            r = s.solve(max_iterations=1, check=False)
            self.assertEqual(r.status, Status.ERROR_NOT_CONVERGED)
            self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, s.solve, max_iterations=-1)

    def test_busy_from_another_thread_and_from_the_callback(self):
        with kps.Scene.from_file(DISK) as s:
            inside = threading.Event()
            release = threading.Event()
            in_callback = []

            def progress(it, res, en):
                if it == 0:
                    try:
                        s.info()  # same scene from its own callback
                    except KpsError as e:
                        in_callback.append(e.status)
                    inside.set()
                    release.wait(30)
                return it >= 1

            result = []
            t = threading.Thread(target=lambda: result.append(s.solve(progress=progress, check=False)))
            t.start()
            try:
                self.assertTrue(inside.wait(30), "the solve never called back")
                e = self.assertKpsError(Status.ERROR_BUSY, s.info)  # concurrent use of one handle
                self.assertEqual(e.function, "kps_scene_info")
            finally:
                release.set()
                t.join(60)
            self.assertEqual(in_callback, [Status.ERROR_BUSY])
            self.assertEqual(result[0].status, Status.ERROR_CANCELLED)
            self.assertEqual(s.info().rods, 3)  # unharmed

    def test_parallel_scenes(self):
        reports = {}

        def work(name):
            with kps.Scene.from_file(os.path.join(DESIGNS, name)) as s:
                reports[name] = s.solve(max_iterations=5, check=False)

        threads = [threading.Thread(target=work, args=(n,)) for n in ("disk-cross.json", "disk-spokes.json")]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        self.assertEqual(sorted(reports), ["disk-cross.json", "disk-spokes.json"])
        for r in reports.values():
            self.assertIn(r.status, (Status.OK, Status.ERROR_NOT_CONVERGED))


class StatesTest(Base):
    """Other stable states (find_states) on the pinned elastica: one stable shape."""

    def test_find_states_and_errors(self):
        with kps.Scene.from_file(os.path.join(DESIGNS, "elastica.json")) as s:
            self.assertKpsError(Status.ERROR_NOT_CONVERGED, s.find_states, probes=1)
            s.solve()
            x0 = s.positions()
            seen = []
            r = s.find_states(probes=2, progress=lambda k, n: seen.append((k, n)))
            self.assertIsInstance(r, kps.StateSearchReport)
            self.assertEqual(seen, [(0, 2), (1, 2)])
            self.assertEqual((r.probes, r.solved, r.current, r.states), (2, 2, 2, 0))
            self.assertLess(r.current_spread, 0.1)
            self.assertEqual(s.found_states(), [])
            # The scene is left exactly where it was (bit for bit).
            self.assertEqual([float(v) for p in s.positions() for v in p],
                             [float(v) for p in x0 for v in p])
            self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, s.adopt_state, 0)
            e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, s.find_states, probes=0)
            self.assertIn("options.probes", e.message)
            e = self.assertKpsError(Status.ERROR_INVALID_ARGUMENT, s.find_states, distinct=-1)
            self.assertIn("options.distinct", e.message)
            self.assertKpsError(Status.ERROR_CANCELLED, s.find_states, probes=3,
                                progress=lambda k, n: k == 1)


class EditTest(Base):
    """Inverse design through the bindings (numerics: ffi_tests/test_inverse.c): a feasible
    goal — the scene's own equilibrium — gives a zero-change target; a drag reports a force."""

    def test_target_and_result(self):
        with kps.Scene.from_file(DISK) as s:
            s.solve()
            x0 = s.positions()
            n = len(x0)
            with kps.Edit(s) as e:
                e.set_goal(list(range(n)), x0, [1.0] * n)
                xs, rep = e.target()
                self.assertLessEqual(rep.predicted_error, 1e-9)
                self.assertEqual(len(xs), n)
                v = s.control_point_vertex(0)
                e.translate([v], [1.0], (0.0, 0.0, 2.0))
                xs, rep = e.target()
                self.assertGreater(rep.force_norm, 0.0)
                self.assertEqual(len(e.target_parameters()), s.info().parameters)
                with self.assertRaises(kps.KpsError) as cm:
                    e.set_goal([n], [0.0, 0.0, 0.0], [1.0])
                self.assertEqual(cm.exception.status, Status.ERROR_INVALID_ARGUMENT)
                r = e.result(max_iterations=1, check=False, progress=lambda it, f: it >= 1)
                self.assertIn(r.status, (Status.OK, Status.ERROR_NOT_CONVERGED, Status.ERROR_CANCELLED))
                self.assertLessEqual(r.objective, r.initial_objective)
                # The report's goal distances are the distances of the positions the scene
                # reports (the struct layout matches the header).
                x1 = s.positions()
                g = [x0[v][0], x0[v][1], x0[v][2] + 2.0]
                d1 = sum((g[k] - x1[v][k]) ** 2 for k in range(3)) ** 0.5
                self.assertAlmostEqual(r.goal_distance_before, 2.0, delta=1e-9)
                self.assertAlmostEqual(r.goal_distance_after, d1, delta=1e-9)
                self.assertLessEqual(r.goal_distance_after, r.goal_distance_before)

    def test_advance(self):
        with kps.Scene.from_file(DISK) as s:
            s.solve()
            x0 = s.positions()
            v = s.control_point_vertex(0)
            with kps.Edit(s) as e:
                e.translate([v], [1.0], (0.0, 0.0, 0.5))
                _, rep = e.target()
                self.assertEqual(rep.limits, 0)
                self.assertAlmostEqual(rep.initial_error, 0.5, delta=1e-9)
                a = e.advance(check=False)
                self.assertIn(a.status, (Status.OK, Status.ERROR_NOT_CONVERGED))
                x1 = s.positions()
                d1 = sum(((x0[v][k] + (0.5 if k == 2 else 0.0)) - x1[v][k]) ** 2
                         for k in range(3)) ** 0.5
                self.assertAlmostEqual(a.goal_distance_after, d1, delta=1e-9)
                if a.status == Status.OK:
                    self.assertLess(a.goal_distance_after, a.goal_distance_before)


class ForwardEditTest(Base):
    """Forward design tools through the bindings (numerics: tests/forward_edit.rs,
    ffi_tests/test_edit.c): edits and their inverses, rejected edits, guidance, compensation."""

    def test_edits_round_trip_and_errors(self):
        with kps.Design.from_file(DISK) as d:
            orig = d.to_json()
            i = d.insert_control_point(0, 2.5)
            self.assertEqual(i, 17)
            d.remove_control_point(i)
            self.assertEqual(d.to_json(), orig)
            r = d.add_rod([16, (30.0, 30.0)])
            self.assertEqual(r, 3)
            d.remove_rod(r)
            self.assertEqual(d.to_json(), orig)
            d.set_rod_ghost(1)
            self.assertTrue(d.to_dict()["rods"][1]["ghost"])
            d.set_rod_ghost(1, False)
            self.assertEqual(d.to_json(), orig)
            with self.assertRaises(kps.KpsError) as cm:
                d.set_stretch(-1.0)
            self.assertEqual(cm.exception.status, Status.ERROR_INVALID_ARGUMENT)
            self.assertIn("stretch", str(cm.exception))
            self.assertEqual(d.to_json(), orig)
            k = d.split_rod(0, 0.25)
            self.assertIn(k, d.to_dict()["splits"])

    def test_guidance_and_compensation(self):
        with kps.Scene.from_file(DISK) as s:
            s.solve()
            n = s.info().vertices
            strain = s.field("rod_strain")
            self.assertEqual(len(strain), n)
            self.assertLess(min(strain), 0.0)
            self.assertEqual(len(s.field("min_stretch")), n)
            with self.assertRaises(ValueError):
                s.field("nope")
            rs = s.rod_strain(0)
            self.assertLessEqual(rs.min, rs.mean)
            self.assertLessEqual(rs.mean, rs.max)
            rep = s.design_report()
            self.assertIn("most_compressed_rods", rep)
            self.assertIn("sagging_regions", rep)
            d, r = s.compensate_stretch(1.36)
            with d:
                self.assertEqual(d.to_dict()["membrane"]["stretch"], 1.36)
                self.assertLess(r.predicted_compensated, r.predicted_uncompensated)
                self.assertLessEqual(r.resolved_compensated, r.resolved_uncompensated)
                self.assertEqual(r.status, 0)


class SensitivityTest(Base):
    """S and modes through the bindings; the numerics are checked by ffi_tests/test_sensitivity.c,
    here: shapes, errors, and the first-order relation shape(i) = S · parameters(i)."""

    def test_sensitivity_and_modes(self):
        with kps.Scene.from_file(DISK) as s:
            with self.assertRaises(kps.KpsError) as cm:
                s.sensitivity()
            self.assertEqual(cm.exception.status, Status.ERROR_NOT_CONVERGED)
            s.solve()
            info = s.info()
            S = s.sensitivity()
            with s.modes(3) as m:
                self.assertEqual(len(m), 3)
                sig = list(m.singular_values())
                self.assertEqual(sig, sorted(sig, reverse=True))
                for i in range(len(m)):
                    x = m.shape(i)
                    p = m.parameters(i)
                    self.assertEqual(len(x), info.vertices)
                    self.assertEqual(len(p), info.parameters)
                    # S p against the shape, row by row (works with and without numpy).
                    col = lambda j: S[:, j] if kps.HAVE_NUMPY else S[j]
                    err = big = 0.0
                    for r in range(0, 3 * info.vertices, 97):
                        sp = sum(col(j)[r] * p[j] for j in range(info.parameters))
                        want = x[r // 3][r % 3]
                        err = max(err, abs(sp - want))
                        big = max(big, abs(want))
                    self.assertLessEqual(err, 1e-9 * max(big, 1e-300))
                with self.assertRaises(kps.KpsError):
                    m.shape(3)
            with self.assertRaises(kps.KpsError):
                s.modes(0)


class DesignFormatDocTest(Base):
    """Every complete example (```json block) of docs/DESIGN_FORMAT.md loads and meshes."""

    def test_examples(self):
        path = os.path.join(ROOT, "docs", "DESIGN_FORMAT.md")
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        blocks = re.findall(r"```json\n(.*?)```", text, re.S)
        self.assertGreaterEqual(len(blocks), 8)
        for k, block in enumerate(blocks):
            with self.subTest(example=k, start=block[:60]):
                with kps.Design.from_json(block) as d, kps.Scene(d) as s:
                    self.assertGreater(s.info().vertices, 0)
        # the error examples (```text blocks starting with "error:") are what the library says
        for k, (doc, expect) in enumerate(re.findall(r"```jsonc\n(.*?)```\n+```text\nerror: (.*?)\n```", text, re.S)):
            with self.subTest(error_example=k):
                with self.assertRaises(KpsError) as cm:
                    kps.Design.from_json(doc)
                self.assertIn(expect.strip(), cm.exception.message)


class ExampleScriptTest(Base):
    def test_deploy_example(self):
        with tempfile.TemporaryDirectory(prefix="kps-py-example-") as tmp:
            env = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
            out = subprocess.run([sys.executable, os.path.join(HERE, "examples", "deploy.py"),
                                  os.path.join(DESIGNS, "disk-cross.json"), tmp],
                                 env=env, capture_output=True, text=True, timeout=120)
            self.assertEqual(out.returncode, 0, out.stdout + out.stderr)
            self.assertIn("stable", out.stdout)
            self.assertTrue(os.path.isfile(os.path.join(tmp, "disk-cross.obj")))
            try:
                import matplotlib  # noqa: F401
                have_mpl = True
            except ImportError:
                have_mpl = False
            self.assertEqual(os.path.isfile(os.path.join(tmp, "disk-cross.png")), have_mpl, out.stdout)


def main():
    prog = unittest.main(module=__name__, exit=False, verbosity=2)
    r = prog.result
    sys.exit(0 if r.wasSuccessful() and r.testsRun > 0 else 1)


if __name__ == "__main__":
    main()
