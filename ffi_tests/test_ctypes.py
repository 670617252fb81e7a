#!/usr/bin/env python3
"""ctypes (dlopen) test of the kps C ABI.

Usage: python3 ffi_tests/test_ctypes.py <path/to/libkps.so> <repo-root> [unittest args]
       (or set KPS_LIB and KPS_ROOT instead of the two positional arguments)

Loads libkps.so with ctypes.CDLL, declares argtypes/restype for every function it uses, and
checks: version, status names, loading each bundled design from memory, the JSON round trip,
an error message naming the JSON path, scene info, positions/layout/triangles buffers, rod
vertices, that freed, foreign and garbage handles return KPS_ERROR_INVALID_HANDLE (2), and a
solve of disk-cross (KPS_OK, stable) plus a Python progress callback (ctypes CFUNCTYPE) that
cancels the solve (KPS_ERROR_CANCELLED, 10).
No NumPy needed. Exits non-zero on any failure.
"""

import ctypes
import glob
import json
import math
import os
import re
import sys
import tempfile
import unittest
from ctypes import (CFUNCTYPE, POINTER, byref, c_bool, c_char, c_char_p, c_double, c_int32, c_size_t, c_uint32,
                    c_void_p)

# Status codes (include/kps.h).
KPS_OK = 0
KPS_ERROR_NULL_ARGUMENT = 1
KPS_ERROR_INVALID_HANDLE = 2
KPS_ERROR_INVALID_ARGUMENT = 3
KPS_ERROR_PARSE = 4
KPS_ERROR_INVALID_DESIGN = 5
KPS_ERROR_IO = 6
KPS_ERROR_BUFFER_TOO_SMALL = 7
KPS_ERROR_NOT_CONVERGED = 8
KPS_ERROR_CANCELLED = 10
STATUS_NAMES = [
    "KPS_OK", "KPS_ERROR_NULL_ARGUMENT", "KPS_ERROR_INVALID_HANDLE", "KPS_ERROR_INVALID_ARGUMENT",
    "KPS_ERROR_PARSE", "KPS_ERROR_INVALID_DESIGN", "KPS_ERROR_IO", "KPS_ERROR_BUFFER_TOO_SMALL",
    "KPS_ERROR_NOT_CONVERGED", "KPS_ERROR_NUMERICAL", "KPS_ERROR_CANCELLED", "KPS_ERROR_BUSY",
    "KPS_ERROR_PANIC",
]


class KpsSceneInfo(ctypes.Structure):
    _fields_ = [
        ("vertices", c_size_t),
        ("triangles", c_size_t),
        ("rods", c_size_t),
        ("rod_vertices", c_size_t),
        ("junctions", c_size_t),
        ("dofs", c_size_t),
        ("parameters", c_size_t),
    ]


# int32_t (*KpsProgressFn)(uint32_t iteration, double residual, double energy, void *user_data)
KpsProgressFn = CFUNCTYPE(c_int32, c_uint32, c_double, c_double, c_void_p)


class KpsSolveOptions(ctypes.Structure):
    _fields_ = [
        ("tolerance", c_double),
        ("max_iterations", c_uint32),
        ("progress", KpsProgressFn),
        ("user_data", c_void_p),
        ("coarse_start_vertices", c_uint32),
    ]


class KpsSolveReport(ctypes.Structure):
    _fields_ = [
        ("iterations", c_uint32),
        ("residual", c_double),
        ("energy", c_double),
        ("min_eigenvalue", c_double),
        ("seconds", c_double),
        ("stable", c_bool),
        ("status", c_int32),
    ]


def _args():
    argv = [a for a in sys.argv[1:] if not a.startswith("-")]
    lib = argv[0] if len(argv) > 0 else os.environ.get("KPS_LIB")
    root = argv[1] if len(argv) > 1 else os.environ.get("KPS_ROOT")
    if root is None:
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if lib is None:
        lib = os.path.join(root, "target", "release", "libkps.so")
    return lib, root


LIB_PATH, ROOT = _args()
Design = c_void_p  # opaque handles: the API only passes them around
Scene = c_void_p


def load_library(path):
    lib = ctypes.CDLL(path)
    st = c_int32  # enum KpsStatus is an int-sized C enum

    def decl(name, restype, *argtypes):
        f = getattr(lib, name)
        f.restype = restype
        f.argtypes = list(argtypes)

    decl("kps_version", c_uint32)
    decl("kps_version_string", c_char_p)
    decl("kps_status_name", c_char_p, c_int32)
    decl("kps_last_error_message", c_size_t, POINTER(c_char), c_size_t)
    decl("kps_design_from_json", st, c_char_p, c_size_t, POINTER(Design))
    decl("kps_design_from_file", st, c_char_p, POINTER(Design))
    decl("kps_design_to_json", st, Design, POINTER(c_char), c_size_t, POINTER(c_size_t))
    decl("kps_design_free", st, Design)
    decl("kps_design_clone", st, Design, POINTER(Design))
    decl("kps_design_parameter_count", st, Design, POINTER(c_size_t))
    decl("kps_design_get_parameters", st, Design, POINTER(c_double), c_size_t)
    decl("kps_design_set_parameters", st, Design, POINTER(c_double), c_size_t)
    decl("kps_scene_new", st, Design, POINTER(Scene))
    decl("kps_scene_free", st, Scene)
    decl("kps_scene_info", st, Scene, POINTER(KpsSceneInfo))
    decl("kps_scene_get_design", st, Scene, POINTER(Design))
    decl("kps_scene_layout_positions", st, Scene, POINTER(c_double), c_size_t)
    decl("kps_scene_positions", st, Scene, POINTER(c_double), c_size_t)
    decl("kps_scene_triangles", st, Scene, POINTER(c_uint32), c_size_t)
    decl("kps_scene_control_point_vertex", st, Scene, c_size_t, POINTER(c_uint32))
    decl("kps_scene_rod_vertices", st, Scene, c_size_t, POINTER(c_uint32), c_size_t, POINTER(c_size_t))
    decl("kps_scene_write_svg_layout", st, Scene, c_char_p)
    decl("kps_solve_options_default", st, POINTER(KpsSolveOptions))
    decl("kps_scene_solve", st, Scene, POINTER(KpsSolveOptions), POINTER(KpsSolveReport))
    decl("kps_scene_step", st, Scene, POINTER(KpsSolveReport))
    return lib


kps = None  # loaded in setUpModule


def setUpModule():
    global kps
    kps = load_library(LIB_PATH)


def read_bytes(path):
    with open(path, "rb") as fh:
        return fh.read()


def last_error():
    n = kps.kps_last_error_message(None, 0)
    buf = ctypes.create_string_buffer(n)
    kps.kps_last_error_message(buf, n)
    return buf.value.decode("utf-8", "replace")


def bundled_designs():
    paths = sorted(glob.glob(os.path.join(ROOT, "designs", "*.json")))
    return [(os.path.basename(p), read_bytes(p)) for p in paths]


class KpsTestCase(unittest.TestCase):
    def assertStatus(self, got, want, what=""):
        if got != want:
            self.fail("%s returned %s (%d), expected %s (%d); last error: %s" % (
                what, STATUS_NAMES[got] if 0 <= got < len(STATUS_NAMES) else "?", got,
                STATUS_NAMES[want], want, last_error()))

    def assertOk(self, got, what=""):
        self.assertStatus(got, KPS_OK, what)

    def load(self, data):
        d = Design()
        self.assertOk(kps.kps_design_from_json(data, len(data), byref(d)), "kps_design_from_json")
        self.assertTrue(d.value)
        self.addCleanup(kps.kps_design_free, d)
        return d

    def scene(self, d):
        s = Scene()
        self.assertOk(kps.kps_scene_new(d, byref(s)), "kps_scene_new")
        self.assertTrue(s.value)
        self.addCleanup(kps.kps_scene_free, s)
        return s

    def to_json(self, d):
        n = c_size_t(0)
        self.assertOk(kps.kps_design_to_json(d, None, 0, byref(n)), "to_json size query")
        self.assertGreater(n.value, 2)
        short = ctypes.create_string_buffer(n.value - 1)
        n2 = c_size_t(0)
        self.assertStatus(kps.kps_design_to_json(d, short, n.value - 1, byref(n2)),
                          KPS_ERROR_BUFFER_TOO_SMALL, "to_json short buffer")
        self.assertEqual(n2.value, n.value)
        buf = ctypes.create_string_buffer(n.value)
        n3 = c_size_t(0)
        self.assertOk(kps.kps_design_to_json(d, buf, n.value, byref(n3)), "to_json")
        self.assertEqual(n3.value, n.value)
        self.assertEqual(len(buf.value) + 1, n.value)
        return buf.value

    def params(self, d):
        n = c_size_t(0)
        self.assertOk(kps.kps_design_parameter_count(d, byref(n)))
        p = (c_double * n.value)()
        self.assertOk(kps.kps_design_get_parameters(d, p, n.value))
        return list(p)


class VersionTest(KpsTestCase):
    def test_version_matches_header(self):
        header = read_bytes(os.path.join(ROOT, "include", "kps.h")).decode()
        ver = [int(re.search(r"#define KPS_VERSION_%s (\d+)" % k, header).group(1))
               for k in ("MAJOR", "MINOR", "PATCH")]
        self.assertEqual(kps.kps_version(), ver[0] * 10000 + ver[1] * 100 + ver[2])
        self.assertEqual(kps.kps_version_string().decode(), "%d.%d.%d" % tuple(ver))

    def test_status_names(self):
        for i, name in enumerate(STATUS_NAMES):
            self.assertEqual(kps.kps_status_name(i).decode(), name)
        for bad in (-1, 13, 1000, -(2 ** 31), 2 ** 31 - 1):
            self.assertEqual(kps.kps_status_name(bad).decode(), "KPS_UNKNOWN_STATUS")

    def test_last_error_truncation(self):
        d = Design(0)
        self.assertStatus(kps.kps_design_from_json(b"{oops", 5, byref(d)), KPS_ERROR_PARSE)
        self.assertIsNone(d.value)  # out-parameter untouched
        need = kps.kps_last_error_message(None, 0)
        full = last_error()
        self.assertEqual(need, len(full.encode()) + 1)
        self.assertIn("line", full)
        small = ctypes.create_string_buffer(b"X" * 8, 8)
        self.assertEqual(kps.kps_last_error_message(small, 8), need)
        self.assertEqual(small.raw[7:8], b"\0")
        self.assertEqual(small.value, full.encode()[:7])


class BundledDesignsTest(KpsTestCase):
    def test_designs_present(self):
        names = [n for n, _ in bundled_designs()]
        self.assertGreaterEqual(len(names), 8, names)
        self.assertIn("elastica.json", names)

    def test_load_from_memory_and_round_trip(self):
        for name, data in bundled_designs():
            with self.subTest(design=name):
                d = self.load(data)
                text = self.to_json(d)
                doc = json.loads(text.decode("utf-8"))
                src = json.loads(data.decode("utf-8"))
                self.assertEqual(doc["kps"], 1)
                self.assertEqual(len(doc["control_points"]), len(src["control_points"]))
                self.assertEqual(len(doc["rods"]), len(src["rods"]))
                # reload and write again: identical text
                d2 = self.load(text)
                self.assertEqual(self.to_json(d2), text)
                # also from the file
                f = Design()
                self.assertOk(kps.kps_design_from_file(os.path.join(ROOT, "designs", name).encode(), byref(f)))
                self.addCleanup(kps.kps_design_free, f)
                self.assertEqual(self.to_json(f), text)
                # parameters: positions exactly the file's numbers
                p = self.params(d)
                q = len(src["control_points"])
                self.assertEqual(len(p), 4 * q)
                for i, (x, y) in enumerate(src["control_points"]):
                    self.assertEqual((p[2 * i], p[2 * i + 1]), (float(x), float(y)))

    def test_scenes(self):
        tmp = tempfile.mkdtemp(prefix="kps-ctypes-")
        self.addCleanup(os.rmdir, tmp)
        for name, data in bundled_designs():
            with self.subTest(design=name):
                src = json.loads(data.decode("utf-8"))
                d = self.load(data)
                s = self.scene(d)
                info = KpsSceneInfo()
                self.assertOk(kps.kps_scene_info(s, byref(info)))
                q = len(src["control_points"])
                V, T = info.vertices, info.triangles
                self.assertEqual(info.parameters, 4 * q)
                self.assertEqual(info.rods, len(src["rods"]))
                self.assertLessEqual(info.rod_vertices, V)
                self.assertGreaterEqual(info.dofs, 3 * V)
                self.assertEqual(T == 0, src.get("membrane") is None)
                # layout and positions
                xy = (c_double * (2 * V))()
                self.assertStatus(kps.kps_scene_layout_positions(s, xy, 2 * V - 1), KPS_ERROR_BUFFER_TOO_SMALL)
                self.assertOk(kps.kps_scene_layout_positions(s, xy, 2 * V))
                xyz = (c_double * (3 * V))()
                self.assertStatus(kps.kps_scene_positions(s, xyz, 3 * V - 1), KPS_ERROR_BUFFER_TOO_SMALL)
                self.assertOk(kps.kps_scene_positions(s, xyz, 3 * V))
                # before any solve: the flat layout at z = 0 (kps.h; anchor offsets are applied by the
                # solve, initial.z offsets would lift z but no bundled design has them)
                has_initial_z = (src.get("initial") or {}).get("z") is not None
                for i in range(V):
                    self.assertEqual((xyz[3 * i], xyz[3 * i + 1]), (xy[2 * i], xy[2 * i + 1]), "vertex %d" % i)
                    if not has_initial_z:
                        self.assertEqual(xyz[3 * i + 2], 0.0, "vertex %d z before any solve" % i)
                # control points on their vertices
                p = self.params(d)
                for i in range(q):
                    v = c_uint32(0)
                    self.assertOk(kps.kps_scene_control_point_vertex(s, i, byref(v)))
                    self.assertEqual((xy[2 * v.value], xy[2 * v.value + 1]), (p[2 * i], p[2 * i + 1]))
                v = c_uint32(77)
                self.assertStatus(kps.kps_scene_control_point_vertex(s, q, byref(v)), KPS_ERROR_INVALID_ARGUMENT)
                self.assertEqual(v.value, 77)
                # triangles: valid indices, counter-clockwise
                if T:
                    tri = (c_uint32 * (3 * T))()
                    self.assertStatus(kps.kps_scene_triangles(s, tri, 3 * T - 1), KPS_ERROR_BUFFER_TOO_SMALL)
                    self.assertOk(kps.kps_scene_triangles(s, tri, 3 * T))
                    self.assertLess(max(tri), V)
                    for t in range(T):
                        a, b, c = tri[3 * t:3 * t + 3]
                        area2 = ((xy[2 * b] - xy[2 * a]) * (xy[2 * c + 1] - xy[2 * a + 1])
                                 - (xy[2 * b + 1] - xy[2 * a + 1]) * (xy[2 * c] - xy[2 * a]))
                        self.assertGreater(area2, 0.0, "triangle %d of %s is not counter-clockwise" % (t, name))
                # rod vertices (count query, short buffer, fill)
                for r in range(info.rods):
                    count = c_size_t(0)
                    self.assertOk(kps.kps_scene_rod_vertices(s, r, None, 0, byref(count)))
                    self.assertGreaterEqual(count.value, 2)
                    idx = (c_uint32 * count.value)()
                    c2 = c_size_t(0)
                    self.assertStatus(kps.kps_scene_rod_vertices(s, r, idx, count.value - 1, byref(c2)),
                                      KPS_ERROR_BUFFER_TOO_SMALL)
                    self.assertEqual(c2.value, count.value)
                    self.assertOk(kps.kps_scene_rod_vertices(s, r, idx, count.value, byref(c2)))
                    self.assertLess(max(idx), info.rod_vertices)
                    self.assertEqual(len(set(idx)), count.value)
                count = c_size_t(5)
                self.assertStatus(kps.kps_scene_rod_vertices(s, info.rods, None, 0, byref(count)),
                                  KPS_ERROR_INVALID_ARGUMENT)
                self.assertEqual(count.value, 5)
                # scene design equals the original
                back = Design()
                self.assertOk(kps.kps_scene_get_design(s, byref(back)))
                self.addCleanup(kps.kps_design_free, back)
                self.assertEqual(self.to_json(back), self.to_json(d))
                # SVG
                path = os.path.join(tmp, name + ".svg")
                self.assertOk(kps.kps_scene_write_svg_layout(s, path.encode()))
                with open(path, "rb") as fh:
                    svg = fh.read()
                os.remove(path)
                self.assertTrue(svg.startswith(b"<?xml"))
                self.assertIn(b"<svg", svg)
                self.assertStatus(kps.kps_scene_write_svg_layout(s, os.path.join(tmp, "nope", "x.svg").encode()),
                                  KPS_ERROR_IO)


class ErrorsTest(KpsTestCase):
    BASE = {
        "kps": 1,
        "control_points": [[0, 0], [100, 0], [100, 100], [0, 100]],
        "widths": {"normal": 0.2, "binormal": 0.4},
        "rods": [{"points": [0, 1, 2, 3], "closed": True}],
        "rod_material": {"young": 3310.0, "poisson": 0.36},
        "membrane": {"stretch": 1.3, "material": {"model": "stvk", "young": 0.0472, "poisson": 0.3}},
        "resolution": {"rod_edge": 4.0, "membrane_edge": 8.0},
    }

    def expect_error(self, doc, status, *fragments):
        data = json.dumps(doc).encode() if not isinstance(doc, bytes) else doc
        d = Design(0)
        self.assertStatus(kps.kps_design_from_json(data, len(data), byref(d)), status)
        self.assertIsNone(d.value)
        msg = last_error()
        for f in fragments:
            self.assertIn(f, msg)
        return msg

    def test_base_is_valid(self):
        self.load(json.dumps(self.BASE).encode())

    def test_path_in_message(self):
        doc = json.loads(json.dumps(self.BASE))
        doc["rods"][0]["points"] = [0, 1, 2, 9]
        self.expect_error(doc, KPS_ERROR_INVALID_DESIGN, "rods[0].points[3]", "9")

    def test_unknown_key(self):
        doc = json.loads(json.dumps(self.BASE))
        doc["rodz"] = doc.pop("rods")
        self.expect_error(doc, KPS_ERROR_INVALID_DESIGN, "rodz")

    def test_negative_width(self):
        doc = json.loads(json.dumps(self.BASE))
        doc["widths"]["normal"] = -1.0
        self.expect_error(doc, KPS_ERROR_INVALID_DESIGN, "widths.normal")

    def test_syntax_and_utf8(self):
        self.expect_error(b'{"kps": 1,\n "x": ]', KPS_ERROR_PARSE, "line")
        self.expect_error(b'{"name": "\xc3\x28"}', KPS_ERROR_PARSE, "UTF-8")

    def test_set_parameters_rejects_nan_and_keeps_old_values(self):
        d = self.load(json.dumps(self.BASE).encode())
        old = self.params(d)
        p = (c_double * len(old))(*old)
        p[0] = math.nan
        self.assertStatus(kps.kps_design_set_parameters(d, p, len(old)), KPS_ERROR_INVALID_ARGUMENT)
        self.assertEqual(self.params(d), old)
        self.assertStatus(kps.kps_design_set_parameters(d, p, len(old) - 1), KPS_ERROR_INVALID_ARGUMENT)
        p[0] = old[0] + 1.0
        self.assertOk(kps.kps_design_set_parameters(d, p, len(old)))
        self.assertEqual(json.loads(self.to_json(d))["control_points"][0][0], old[0] + 1.0)


class HandlesTest(KpsTestCase):
    def square(self):
        return read_bytes(os.path.join(ROOT, "designs", "square-frame.json"))

    def test_free_null(self):
        self.assertOk(kps.kps_design_free(None))
        self.assertOk(kps.kps_scene_free(None))

    def test_freed_handles(self):
        data = self.square()
        d = Design()
        self.assertOk(kps.kps_design_from_json(data, len(data), byref(d)))
        s = Scene()
        self.assertOk(kps.kps_scene_new(d, byref(s)))
        self.assertOk(kps.kps_scene_free(s))
        self.assertStatus(kps.kps_scene_free(s), KPS_ERROR_INVALID_HANDLE)
        info = KpsSceneInfo()
        self.assertStatus(kps.kps_scene_info(s, byref(info)), KPS_ERROR_INVALID_HANDLE)
        self.assertOk(kps.kps_design_free(d))
        self.assertStatus(kps.kps_design_free(d), KPS_ERROR_INVALID_HANDLE)
        n = c_size_t(123)
        self.assertStatus(kps.kps_design_parameter_count(d, byref(n)), KPS_ERROR_INVALID_HANDLE)
        self.assertEqual(n.value, 123)
        self.assertIn("handle", last_error())

    def test_foreign_and_garbage_handles(self):
        d = self.load(self.square())
        s = self.scene(d)
        n = c_size_t(0)
        self.assertStatus(kps.kps_design_parameter_count(Design(s.value), byref(n)), KPS_ERROR_INVALID_HANDLE)
        info = KpsSceneInfo()
        self.assertStatus(kps.kps_scene_info(Scene(d.value), byref(info)), KPS_ERROR_INVALID_HANDLE)
        buf = ctypes.create_string_buffer(64)
        for garbage in (0x1234, ctypes.addressof(buf), ctypes.addressof(info), 2 ** 63 + 8):
            self.assertStatus(kps.kps_design_parameter_count(Design(garbage), byref(n)), KPS_ERROR_INVALID_HANDLE)
            self.assertStatus(kps.kps_design_free(Design(garbage)), KPS_ERROR_INVALID_HANDLE)
            self.assertStatus(kps.kps_scene_info(Scene(garbage), byref(info)), KPS_ERROR_INVALID_HANDLE)
            self.assertStatus(kps.kps_scene_free(Scene(garbage)), KPS_ERROR_INVALID_HANDLE)
        # still alive
        self.assertOk(kps.kps_design_parameter_count(d, byref(n)))
        self.assertEqual(n.value, 16)
        self.assertOk(kps.kps_scene_info(s, byref(info)))

    def test_null_out_parameters(self):
        d = self.load(self.square())
        self.assertStatus(kps.kps_design_parameter_count(d, None), KPS_ERROR_NULL_ARGUMENT)
        self.assertStatus(kps.kps_scene_new(d, None), KPS_ERROR_NULL_ARGUMENT)
        self.assertStatus(kps.kps_design_to_json(d, None, 0, None), KPS_ERROR_NULL_ARGUMENT)


class SolveTest(KpsTestCase):
    def disk_cross(self):
        return self.scene(self.load(read_bytes(os.path.join(ROOT, "designs", "disk-cross.json"))))

    def positions(self, s):
        info = KpsSceneInfo()
        self.assertOk(kps.kps_scene_info(s, byref(info)))
        xyz = (c_double * (3 * info.vertices))()
        self.assertOk(kps.kps_scene_positions(s, xyz, 3 * info.vertices))
        return list(xyz)

    def test_options_default(self):
        o = KpsSolveOptions()
        self.assertOk(kps.kps_solve_options_default(byref(o)))
        self.assertGreater(o.tolerance, 0.0)
        self.assertGreater(o.max_iterations, 0)
        self.assertEqual(o.coarse_start_vertices, 2000)
        self.assertFalse(o.progress)  # NULL function pointer
        self.assertIsNone(o.user_data)
        self.assertStatus(kps.kps_solve_options_default(None), KPS_ERROR_NULL_ARGUMENT)

    def test_solve_disk_cross(self):
        s = self.disk_cross()
        r = KpsSolveReport()
        self.assertOk(kps.kps_scene_solve(s, None, byref(r)), "kps_scene_solve")
        self.assertTrue(r.stable)
        self.assertEqual(r.status, KPS_OK)
        self.assertGreater(r.iterations, 0)
        self.assertLessEqual(r.residual, 1e-9)
        self.assertTrue(math.isfinite(r.energy))
        xyz = self.positions(s)
        self.assertTrue(all(math.isfinite(v) for v in xyz))
        self.assertTrue(any(xyz[k] != 0.0 for k in range(2, len(xyz), 3)))
        print("\n    disk-cross: %d iterations, residual %.3e, energy %.6f N*mm, %.3f s"
              % (r.iterations, r.residual, r.energy, r.seconds), file=sys.stderr)
        # from the equilibrium: nothing to do
        r2 = KpsSolveReport()
        self.assertOk(kps.kps_scene_solve(s, None, byref(r2)))
        self.assertEqual(r2.iterations, 0)
        self.assertEqual(self.positions(s), xyz)

    def test_python_progress_callback_cancels(self):
        s = self.disk_cross()
        seen = []
        token = ctypes.c_int(1234)

        def progress(iteration, residual, energy, user_data):
            seen.append((iteration, residual, energy, user_data))
            return 1 if len(seen) >= 3 else 0

        cb = KpsProgressFn(progress)  # keep a reference for the duration of the call
        o = KpsSolveOptions()
        self.assertOk(kps.kps_solve_options_default(byref(o)))
        o.progress = cb
        o.user_data = ctypes.cast(ctypes.pointer(token), c_void_p)
        r = KpsSolveReport()
        st = kps.kps_scene_solve(s, byref(o), byref(r))
        self.assertStatus(st, KPS_ERROR_CANCELLED, "kps_scene_solve with a cancelling callback")
        self.assertEqual(st, 10)
        self.assertEqual(r.status, KPS_ERROR_CANCELLED)
        self.assertEqual(r.iterations, 2)
        self.assertFalse(r.stable)
        self.assertIn("cancel", last_error().lower())
        self.assertEqual([it for it, _, _, _ in seen], [0, 1, 2])
        for _, res, en, ud in seen:
            self.assertTrue(math.isfinite(res) and math.isfinite(en))
            self.assertEqual(ud, ctypes.addressof(token))
        self.assertTrue(all(math.isfinite(v) for v in self.positions(s)))
        # the cancelled scene keeps working: one more step
        r2 = KpsSolveReport()
        self.assertOk(kps.kps_scene_step(s, byref(r2)))
        self.assertEqual(r2.iterations, 1)


def main():
    if not os.path.isfile(LIB_PATH):
        print("test_ctypes.py: library not found: %s (usage: test_ctypes.py <libkps.so> <repo-root>)" % LIB_PATH,
              file=sys.stderr)
        return 2
    if not os.path.isdir(os.path.join(ROOT, "designs")):
        print("test_ctypes.py: %s has no designs/ directory" % ROOT, file=sys.stderr)
        return 2
    print("libkps: %s\nrepo:   %s" % (LIB_PATH, ROOT))
    rest = [sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")]
    prog = unittest.main(module=__name__, argv=rest, exit=False, verbosity=2)
    r = prog.result
    if not r.wasSuccessful() or r.testsRun == 0:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
