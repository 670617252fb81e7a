"""kps — Python bindings for the kps C API (Kirchhoff-Plateau Surfaces), with ctypes only.

No compiled extension: the module loads ``libkps.so`` with :mod:`ctypes` and wraps the opaque
handles of ``include/kps.h`` in classes that own them::

    import kps
    with kps.Design.from_file("designs/disk-cross.json") as design, kps.Scene(design) as scene:
        report = scene.solve(tolerance=1e-9)          # raises kps.KpsError unless KPS_OK
        xyz = scene.positions()                       # (V, 3) float64 array in mm (NumPy) or lists
        tri = scene.triangles()                       # (T, 3) uint32 array
        scene.write_obj("deployed.obj")

Units are those of the C API: millimetre, newton, megapascal; energies in N·mm.

Library lookup (first match): the environment variable ``KPS_LIB`` (a path), ``libkps.so`` /
``libkps.so.MAJOR`` next to this file, ``../target/release/libkps.so`` relative to this file (a
source checkout), ``../../../lib/libkps.so.MAJOR`` (the module as ``make install`` puts it, in
PREFIX/share/kps/python), then ``libkps.so.MAJOR`` through the dynamic loader (an installed prefix
known to ld.so). :func:`load` picks a library explicitly.

Arrays: when NumPy can be imported (and ``KPS_NO_NUMPY`` is not set to a non-empty value other
than ``0``), outputs are ``numpy.ndarray`` (float64 positions, uint32 indices) and inputs may be
any array-like; otherwise outputs are plain (nested) lists and inputs any sequence of numbers.
``HAVE_NUMPY`` tells which.

Ownership: :class:`Design` and :class:`Scene` own one C handle each and free it exactly once —
on :meth:`~_Handle.close`, at the end of a ``with`` block, or by a finalizer when the object is
garbage collected. Using a closed object raises :class:`KpsError` with ``KPS_ERROR_INVALID_HANDLE``.

Errors: every failing C call raises :class:`KpsError` carrying ``status`` (a :class:`Status`),
``name`` (``"KPS_ERROR_…"``) and ``message`` (the library's message for this thread).

Threads: ctypes releases the GIL during C calls, so different scenes can be solved in parallel
threads. One object must be used by one thread at a time; a concurrent call on the same object
raises ``KPS_ERROR_BUSY`` (the C API never corrupts a handle).

Inverse design: :class:`Edit` (first-order target, eq. 7; nonlinear result, eq. 8).
"""

import collections
import ctypes
import enum
import json as _json
import os
import threading
import weakref
from ctypes import (CFUNCTYPE, POINTER, byref, c_bool, c_char, c_char_p, c_double, c_int32, c_size_t,
                    c_uint32, c_void_p)

__all__ = [
    "Design", "Scene", "Modes", "Edit", "KpsError", "Status", "SceneInfo", "SolveReport",
    "TargetReport", "ResultReport", "Progress", "PHASES", "PRINT_GCODE", "PRINT_POLYLINES", "RESULT_LIMIT_MESH",
    "RESULT_LIMIT_INVALID_DESIGN", "RESULT_LIMIT_WIDTH_BOUNDS", "RESULT_LIMIT_ITERATIONS",
    "RESULT_LIMIT_CONSTRAINTS",
    "load", "library_path", "version", "version_string", "status_name", "HAVE_NUMPY",
]


def _numpy_disabled():
    v = os.environ.get("KPS_NO_NUMPY", "")
    return v not in ("", "0")


if _numpy_disabled():
    np = None
else:
    try:
        import numpy as np
    except ImportError:  # plain lists then
        np = None

#: True when arrays are NumPy arrays, False when they are lists.
HAVE_NUMPY = np is not None

#: The soname major version these bindings are written for (kps.h KPS_VERSION_MAJOR).
SONAME_MAJOR = 0


# ---------------------------------------------------------------------------------------------
# Status codes and errors
# ---------------------------------------------------------------------------------------------

class Status(enum.IntEnum):
    """``KpsStatus`` of include/kps.h (the names without the ``KPS_`` prefix)."""
    OK = 0
    ERROR_NULL_ARGUMENT = 1
    ERROR_INVALID_HANDLE = 2
    ERROR_INVALID_ARGUMENT = 3
    ERROR_PARSE = 4
    ERROR_INVALID_DESIGN = 5
    ERROR_IO = 6
    ERROR_BUFFER_TOO_SMALL = 7
    ERROR_NOT_CONVERGED = 8
    ERROR_NUMERICAL = 9
    ERROR_CANCELLED = 10
    ERROR_BUSY = 11
    ERROR_PANIC = 12


# Statuses with which a solve or step still wrote its report.
_SOLVER_STATUSES = (Status.ERROR_NOT_CONVERGED, Status.ERROR_CANCELLED, Status.ERROR_NUMERICAL)


class KpsError(Exception):
    """A kps call failed.

    Attributes: ``status`` (:class:`Status`, or the raw int for an unknown code), ``name`` (the
    C name, e.g. ``"KPS_ERROR_INVALID_DESIGN"``), ``message`` (the library's message, e.g.
    ``"rods[0].points[3]: control point 9 does not exist (4 control points)"``), ``function``
    (the C function that failed, or None) and ``report`` (a :class:`SolveReport` when a solve
    or step failed after running; (design, :data:`StretchReport`) when a stretch compensation
    stopped at its iteration limit or found no width change that helps; else None).
    """

    def __init__(self, status, name, message, function=None, report=None):
        try:
            status = Status(status)
        except ValueError:
            pass
        self.status = status
        self.name = name
        self.message = message
        self.function = function
        self.report = report
        super().__init__(status, name, message)

    def __str__(self):
        # libkps messages usually start with the failing function already.
        where = self.function and not self.message.startswith(self.function + ":")
        return "%s%s: %s" % (self.function + ": " if where else "", self.name, self.message)


# ---------------------------------------------------------------------------------------------
# C declarations
# ---------------------------------------------------------------------------------------------

class _SceneInfo(ctypes.Structure):
    _fields_ = [
        ("vertices", c_size_t),
        ("triangles", c_size_t),
        ("rods", c_size_t),
        ("rod_vertices", c_size_t),
        ("junctions", c_size_t),
        ("dofs", c_size_t),
        ("parameters", c_size_t),
    ]


_ProgressFn = CFUNCTYPE(c_int32, c_uint32, c_double, c_double, c_void_p)


class _Progress(ctypes.Structure):
    _fields_ = [
        ("iteration", c_uint32),
        ("residual", c_double),
        ("energy", c_double),
        ("phase", c_uint32),
        ("level", c_uint32),
        ("levels", c_uint32),
        ("stage", c_uint32),
        ("stages", c_uint32),
        ("fraction", c_double),
    ]


_ProgressInfoFn = CFUNCTYPE(c_int32, POINTER(_Progress), c_void_p)
#: ``Progress.phase`` names (``KPS_PHASE_*``).
PHASES = ("coarse", "stage", "final")
#: What a ``progress_info`` callback of :meth:`Scene.solve` gets (``KpsProgress``; ``phase`` is
#: a name of :data:`PHASES`).
Progress = collections.namedtuple(
    "Progress", "iteration residual energy phase level levels stage stages fraction")


class _SolveOptions(ctypes.Structure):
    _fields_ = [
        ("tolerance", c_double),
        ("max_iterations", c_uint32),
        ("progress", _ProgressFn),
        ("user_data", c_void_p),
        ("coarse_start_vertices", c_uint32),
        ("progress_info", _ProgressInfoFn),
    ]


class _SolveReport(ctypes.Structure):
    _fields_ = [
        ("iterations", c_uint32),
        ("residual", c_double),
        ("energy", c_double),
        ("min_eigenvalue", c_double),
        ("seconds", c_double),
        ("stable", c_bool),
        ("status", c_int32),
    ]


class _TargetReport(ctypes.Structure):
    _fields_ = [
        ("predicted_error", c_double),
        ("force_norm", c_double),
        ("force_residual", c_double),
        ("seconds", c_double),
        ("force_seconds", c_double),
        ("initial_error", c_double),
        ("goal_fraction", c_double),
        ("step_fraction", c_double),
        ("limits", c_uint32),
    ]


_ResultProgressFn = CFUNCTYPE(c_int32, c_uint32, c_double, c_void_p)


class _ResultOptions(ctypes.Structure):
    _fields_ = [
        ("tolerance", c_double),
        ("max_iterations", c_uint32),
        ("constraint_weight", c_double),
        ("goal_blend", c_double),
        ("rest_weight", c_double),
        ("progress", _ResultProgressFn),
        ("user_data", c_void_p),
    ]


class _ResultReport(ctypes.Structure):
    _fields_ = [
        ("iterations", c_uint32),
        ("initial_objective", c_double),
        ("objective", c_double),
        ("solves", c_uint32),
        ("seconds", c_double),
        ("stable", c_bool),
        ("status", c_int32),
        ("goal_distance_before", c_double),
        ("goal_distance_after", c_double),
        ("goal_fraction", c_double),
        ("limits", c_uint32),
    ]


class _AdvanceReport(ctypes.Structure):
    _fields_ = [
        ("goal_distance_before", c_double),
        ("goal_distance_after", c_double),
        ("step_fraction", c_double),
        ("solves", c_uint32),
        ("iterations", c_uint32),
        ("seconds", c_double),
        ("status", c_int32),
    ]


class _PrintOptions(ctypes.Structure):
    _fields_ = [
        ("max_line_width", c_double),
        ("layer_height", c_double),
        ("filament_diameter", c_double),
        ("print_speed", c_double),
        ("travel_speed", c_double),
        ("nozzle_temperature", c_double),
        ("bed_temperature", c_double),
        ("z_offset", c_double),
        ("origin_x", c_double),
        ("origin_y", c_double),
        ("z_hop", c_double),
        ("fan_speed", c_double),
        ("on_fabric", c_bool),
        ("home", c_bool),
        ("format", c_uint32),
    ]


class _RodPoint(ctypes.Structure):
    _fields_ = [("control_point", ctypes.c_int64), ("xy", c_double * 2)]


class _RodStrain(ctypes.Structure):
    _fields_ = [("min", c_double), ("mean", c_double), ("max", c_double), ("min_vertex", c_uint32)]


class _StretchReport(ctypes.Structure):
    _fields_ = [
        ("predicted_uncompensated", c_double),
        ("predicted_compensated", c_double),
        ("resolved_uncompensated", c_double),
        ("resolved_compensated", c_double),
        ("max_relative_width_change", c_double),
        ("clamped", c_size_t),
        ("iterations", c_uint32),
        ("solves", c_uint32),
        ("seconds", c_double),
        ("status", c_int32),
    ]


_StateSearchProgressFn = CFUNCTYPE(c_int32, c_uint32, c_uint32, c_void_p)


class _StateSearchOptions(ctypes.Structure):
    _fields_ = [
        ("probes", c_uint32),
        ("perturbation", c_double),
        ("distinct", c_double),
        ("same_energy", c_double),
        ("solve", POINTER(_SolveOptions)),
        ("progress", _StateSearchProgressFn),
        ("user_data", c_void_p),
    ]


class _StateSearchReport(ctypes.Structure):
    _fields_ = [
        ("probes", c_uint32),
        ("solved", c_uint32),
        ("current", c_uint32),
        ("current_spread", c_double),
        ("states", c_uint32),
        ("current_energy", c_double),
        ("lowest_energy", c_double),
        ("seconds", c_double),
    ]


class _FoundState(ctypes.Structure):
    _fields_ = [
        ("energy", c_double),
        ("min_eigenvalue", c_double),
        ("rms", c_double),
        ("max", c_double),
        ("probe", c_uint32),
        ("hits", c_uint32),
        ("spread", c_double),
    ]


#: What :meth:`Scene.find_states` reports (``KpsStateSearchReport``).
StateSearchReport = collections.namedtuple(
    "StateSearchReport", "probes solved current current_spread states current_energy "
    "lowest_energy seconds")
#: One other stable state (``KpsFoundState``).
FoundState = collections.namedtuple(
    "FoundState", "energy min_eigenvalue rms max probe hits spread")

#: What :meth:`Scene.rod_strain` reports (``KpsRodStrain``).
RodStrain = collections.namedtuple("RodStrain", "min mean max min_vertex")
#: What :meth:`Scene.compensate_stretch` reports (``KpsStretchReport``).
StretchReport = collections.namedtuple(
    "StretchReport", "predicted_uncompensated predicted_compensated resolved_uncompensated "
    "resolved_compensated max_relative_width_change clamped iterations solves seconds status")
#: ``kps_scene_field`` fields by name.
FIELDS = {"rod_strain": 0, "min_stretch": 1, "max_stretch": 2}

#: ``KpsPrintOptions.format`` values (``KPS_PRINT_GCODE``, ``KPS_PRINT_POLYLINES``).
#: :data:`ResultReport` ``limits`` bits (``KPS_RESULT_LIMIT_*``): what kept a result from its goal.
RESULT_LIMIT_MESH = 1
RESULT_LIMIT_INVALID_DESIGN = 2
RESULT_LIMIT_WIDTH_BOUNDS = 4
RESULT_LIMIT_ITERATIONS = 8
RESULT_LIMIT_CONSTRAINTS = 16
PRINT_GCODE = 0
PRINT_POLYLINES = 1
_PRINT_FORMATS = {"gcode": PRINT_GCODE, "polylines": PRINT_POLYLINES}


#: What :meth:`Edit.target` reports (``KpsTargetReport``).
TargetReport = collections.namedtuple(
    "TargetReport", "predicted_error force_norm force_residual seconds force_seconds "
    "initial_error goal_fraction step_fraction limits")
#: What :meth:`Edit.result` reports (``KpsResultReport``).
ResultReport = collections.namedtuple(
    "ResultReport", "iterations initial_objective objective solves seconds stable status "
    "goal_distance_before goal_distance_after goal_fraction limits")

#: What :meth:`Edit.advance` reports (``KpsAdvanceReport``).
AdvanceReport = collections.namedtuple(
    "AdvanceReport", "goal_distance_before goal_distance_after step_fraction solves iterations "
    "seconds status")

#: Sizes of a scene (``KpsSceneInfo``).
SceneInfo = collections.namedtuple(
    "SceneInfo", "vertices triangles rods rod_vertices junctions dofs parameters")

#: What a step or solve did (``KpsSolveReport``); ``status`` is a :class:`Status`.
SolveReport = collections.namedtuple(
    "SolveReport", "iterations residual energy min_eigenvalue seconds stable status")

_st = c_int32  # enum KpsStatus: an int-sized C enum
_H = c_void_p  # opaque handles

# name -> (restype, argtypes). Every function of include/kps.h these bindings use.
_DECLS = {
    "kps_version": (c_uint32, []),
    "kps_version_string": (c_char_p, []),
    "kps_status_name": (c_char_p, [c_int32]),
    "kps_last_error_message": (c_size_t, [POINTER(c_char), c_size_t]),
    "kps_design_from_json": (_st, [c_char_p, c_size_t, POINTER(_H)]),
    "kps_design_from_file": (_st, [c_char_p, POINTER(_H)]),
    "kps_design_to_json": (_st, [_H, POINTER(c_char), c_size_t, POINTER(c_size_t)]),
    "kps_design_free": (_st, [_H]),
    "kps_design_clone": (_st, [_H, POINTER(_H)]),
    "kps_design_parameter_count": (_st, [_H, POINTER(c_size_t)]),
    "kps_design_control_point_count": (_st, [_H, POINTER(c_size_t)]),
    "kps_design_get_control_point": (_st, [_H, c_size_t, POINTER(c_double)]),
    "kps_design_set_control_point": (_st, [_H, c_size_t, c_double, c_double]),
    "kps_design_get_parameters": (_st, [_H, POINTER(c_double), c_size_t]),
    "kps_design_set_parameters": (_st, [_H, POINTER(c_double), c_size_t]),
    "kps_design_set_stretch": (_st, [_H, c_double]),
    "kps_design_set_rod_ghost": (_st, [_H, c_size_t, c_bool]),
    "kps_design_set_split": (_st, [_H, c_size_t, c_bool]),
    "kps_design_insert_control_point": (_st, [_H, c_size_t, c_double, POINTER(c_size_t)]),
    "kps_design_split_rod": (_st, [_H, c_size_t, c_double, POINTER(c_size_t)]),
    "kps_design_remove_control_point": (_st, [_H, c_size_t]),
    "kps_design_add_rod": (_st, [_H, POINTER(_RodPoint), c_size_t, c_bool, POINTER(c_size_t)]),
    "kps_design_remove_rod": (_st, [_H, c_size_t]),
    "kps_scene_field": (_st, [_H, c_uint32, POINTER(c_double), c_size_t]),
    "kps_scene_rod_strain": (_st, [_H, c_size_t, POINTER(_RodStrain)]),
    "kps_scene_design_report": (_st, [_H, POINTER(c_char), c_size_t, POINTER(c_size_t)]),
    "kps_scene_compensate_stretch": (_st, [_H, c_double, POINTER(_H), POINTER(_StretchReport)]),
    "kps_scene_new": (_st, [_H, POINTER(_H)]),
    "kps_scene_free": (_st, [_H]),
    "kps_scene_info": (_st, [_H, POINTER(_SceneInfo)]),
    "kps_scene_get_design": (_st, [_H, POINTER(_H)]),
    "kps_scene_layout_positions": (_st, [_H, POINTER(c_double), c_size_t]),
    "kps_scene_positions": (_st, [_H, POINTER(c_double), c_size_t]),
    "kps_scene_triangles": (_st, [_H, POINTER(c_uint32), c_size_t]),
    "kps_scene_control_point_vertex": (_st, [_H, c_size_t, POINTER(c_uint32)]),
    "kps_scene_rod_vertices": (_st, [_H, c_size_t, POINTER(c_uint32), c_size_t, POINTER(c_size_t)]),
    "kps_scene_write_svg_layout": (_st, [_H, c_char_p]),
    "kps_scene_write_obj": (_st, [_H, c_char_p]),
    "kps_scene_write_obj_positions": (_st, [_H, POINTER(c_double), c_size_t, c_char_p]),
    "kps_scene_write_ply": (_st, [_H, c_char_p]),
    "kps_scene_write_obj_solids": (_st, [_H, c_char_p]),
    "kps_scene_write_stl": (_st, [_H, c_char_p]),
    "kps_print_options_default": (_st, [POINTER(_PrintOptions)]),
    "kps_scene_write_print_paths": (_st, [_H, POINTER(_PrintOptions), c_char_p]),
    "kps_solve_options_default": (_st, [POINTER(_SolveOptions)]),
    "kps_scene_solve": (_st, [_H, POINTER(_SolveOptions), POINTER(_SolveReport)]),
    "kps_scene_step": (_st, [_H, POINTER(_SolveReport)]),
    "kps_scene_set_design": (_st, [_H, _H]),
    "kps_state_search_options_default": (_st, [POINTER(_StateSearchOptions)]),
    "kps_scene_find_states": (_st, [_H, POINTER(_StateSearchOptions), POINTER(_StateSearchReport)]),
    "kps_scene_found_state": (_st, [_H, c_uint32, POINTER(_FoundState)]),
    "kps_scene_adopt_state": (_st, [_H, c_uint32]),
    "kps_scene_remesh": (_st, [_H]),
    "kps_scene_sensitivity": (_st, [_H, POINTER(c_double), c_size_t, c_size_t]),
    "kps_scene_modes": (_st, [_H, c_size_t, POINTER(_H)]),
    "kps_modes_count": (_st, [_H, POINTER(c_size_t)]),
    "kps_modes_singular_values": (_st, [_H, POINTER(c_double), c_size_t]),
    "kps_modes_shape": (_st, [_H, c_size_t, POINTER(c_double), c_size_t]),
    "kps_modes_parameters": (_st, [_H, c_size_t, POINTER(c_double), c_size_t]),
    "kps_modes_free": (_st, [_H]),
    "kps_edit_new": (_st, [_H, POINTER(_H)]),
    "kps_edit_free": (_st, [_H]),
    "kps_edit_set_goal": (_st, [_H, POINTER(c_uint32), POINTER(c_double), POINTER(c_double), c_size_t]),
    "kps_edit_goal_translate": (_st, [_H, POINTER(c_uint32), POINTER(c_double), c_size_t, POINTER(c_double)]),
    "kps_edit_goal_rotate": (_st, [_H, POINTER(c_uint32), POINTER(c_double), c_size_t, POINTER(c_double),
                                   POINTER(c_double), c_double]),
    "kps_edit_goal_scale": (_st, [_H, POINTER(c_uint32), POINTER(c_double), c_size_t, POINTER(c_double),
                                  c_double]),
    "kps_edit_target": (_st, [_H, POINTER(c_double), c_size_t, POINTER(_TargetReport)]),
    "kps_edit_target_parameters": (_st, [_H, POINTER(c_double), c_size_t]),
    "kps_result_options_default": (_st, [POINTER(_ResultOptions)]),
    "kps_edit_result": (_st, [_H, POINTER(_ResultOptions), POINTER(_ResultReport)]),
    "kps_edit_advance": (_st, [_H, POINTER(_SolveOptions), POINTER(_AdvanceReport)]),
}

#: Every C function these bindings know of.
KNOWN_C_FUNCTIONS = tuple(_DECLS)

_lock = threading.Lock()
_loaded = None  # (path, CDLL)


def _candidates():
    here = os.path.dirname(os.path.abspath(__file__))
    soname = "libkps.so.%d" % SONAME_MAJOR
    return [
        os.path.join(here, "libkps.so"),
        os.path.join(here, soname),
        os.path.join(os.path.dirname(here), "target", "release", "libkps.so"),
        # installed by `make install`: PREFIX/share/kps/python next to PREFIX/lib
        os.path.join(here, os.pardir, os.pardir, os.pardir, "lib", soname),
    ], soname


def load(path=None):
    """Load libkps (once per process) and return the path it was loaded from.

    ``path`` defaults to the lookup described in the module documentation. Calling it again with
    another path raises :class:`RuntimeError`: ctypes cannot unload a library safely while
    handles may be alive.
    """
    global _loaded
    with _lock:
        if _loaded is not None:
            if path is not None and os.path.realpath(path) != os.path.realpath(_loaded[0]):
                raise RuntimeError("kps: %s is already loaded; cannot switch to %s" % (_loaded[0], path))
            return _loaded[0]
        tried = []
        if path is None:
            path = os.environ.get("KPS_LIB") or None
            if path is not None and not os.path.exists(path):
                raise OSError("kps: KPS_LIB=%s does not exist" % path)
        if path is None:
            files, soname = _candidates()
            for f in files:
                tried.append(f)
                if os.path.exists(f):
                    path = f
                    break
            else:
                path = soname  # through the dynamic loader's search path
                tried.append(soname + " (dynamic loader)")
        try:
            lib = ctypes.CDLL(path)
        except OSError as e:
            raise OSError("kps: cannot load libkps (tried %s): %s; set KPS_LIB to the path of libkps.so"
                          % (", ".join(tried) or path, e)) from e
        missing = []
        for name, (restype, argtypes) in _DECLS.items():
            try:
                f = getattr(lib, name)
            except AttributeError:
                missing.append(name)
                continue
            f.restype = restype
            f.argtypes = argtypes
        if missing:
            raise OSError("kps: %s lacks %s (too old a libkps?)" % (path, ", ".join(missing)))
        major = lib.kps_version() // 10000
        if major != SONAME_MAJOR:
            raise OSError("kps: %s is version %s; these bindings need major version %d"
                          % (path, lib.kps_version_string().decode(), SONAME_MAJOR))
        _loaded = (path, lib)
        return path


def _lib():
    if _loaded is None:
        load()
    return _loaded[1]


def library_path():
    """Path (or soname) of the loaded libkps."""
    _lib()
    return _loaded[0]


def has_c_function(name):
    """Whether the loaded libkps exports the C function ``name``."""
    try:
        getattr(_lib(), name)
        return True
    except AttributeError:
        return False


def version():
    """The library's version as a tuple (major, minor, patch)."""
    v = _lib().kps_version()
    return (v // 10000, v // 100 % 100, v % 100)


def version_string():
    """The library's version string, e.g. ``"0.1.0"``."""
    return _lib().kps_version_string().decode()


def status_name(status):
    """The C name of a status code (``"KPS_UNKNOWN_STATUS"`` for a value that is none)."""
    return _lib().kps_status_name(int(status)).decode()


def last_error_message():
    """This thread's last error message from libkps."""
    lib = _lib()
    n = lib.kps_last_error_message(None, 0)
    buf = ctypes.create_string_buffer(n)
    lib.kps_last_error_message(buf, n)
    return buf.value.decode("utf-8", "replace")


def _error(status, function, report=None):
    return KpsError(status, status_name(status), last_error_message(), function, report)


def _call(name, *args):
    st = getattr(_lib(), name)(*args)
    if st != Status.OK:
        raise _error(st, name)


def _path_arg(path):
    return os.fsencode(os.fspath(path))


# ---------------------------------------------------------------------------------------------
# Arrays (NumPy or lists)
# ---------------------------------------------------------------------------------------------

def _out_array(ctype, n):
    """A writable buffer of n elements and the pointer to pass to C."""
    if np is not None:
        a = np.empty(n, dtype=np.float64 if ctype is c_double else np.uint32)
        return a, a.ctypes.data_as(POINTER(ctype))
    a = (ctype * n)()
    return a, a


def _result(buf, width):
    """The buffer as an (N, width) array / list of lists, or 1-D for width None."""
    if np is not None:
        return buf if width is None else buf.reshape(-1, width)
    flat = list(buf)
    if width is None:
        return flat
    return [flat[k:k + width] for k in range(0, len(flat), width)]


def _in_doubles(values):
    """A contiguous float64 buffer from an array-like (flattened), its pointer and length."""
    if np is not None:
        a = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
        return a, a.ctypes.data_as(POINTER(c_double)), a.size
    flat = []

    def walk(v):
        if isinstance(v, (list, tuple)):
            for x in v:
                walk(x)
        else:
            flat.append(float(v))

    walk(list(values))
    buf = (c_double * len(flat))(*flat)
    return buf, buf, len(flat)


# ---------------------------------------------------------------------------------------------
# Handles
# ---------------------------------------------------------------------------------------------

#: Counters of the finalizers (for tests and leak checks): handles freed, and frees that failed.
free_stats = {"freed": 0, "failed": 0}


def _two_argument_callback(fntype, progress, raised):
    """A C callback of ``fntype`` (two arguments and ``user_data``) that calls
    ``progress(a, b)``: a true return cancels; an exception cancels too and is kept in
    ``raised`` for the caller to re-raise after the C call returns. Keep the returned object
    referenced until then."""
    def trampoline(a, b, _user_data):
        try:
            return 1 if progress(a, b) else 0
        except BaseException as e:  # re-raised after the C call returns
            raised.append(e)
            return 1

    return fntype(trampoline)


def _release(lib, free_name, ptr):
    """Free one C handle. Runs exactly once per handle (weakref.finalize guarantees it)."""
    st = getattr(lib, free_name)(c_void_p(ptr))
    if st == Status.OK:
        free_stats["freed"] += 1
    else:
        free_stats["failed"] += 1
    return st


class _Handle:
    """Owns one C handle; frees it exactly once (close, ``with``, or garbage collection)."""

    _free_name = None
    _kind = "handle"

    def __init__(self, ptr):
        if not ptr:
            raise ValueError("kps: a NULL %s handle" % self._kind)
        self._ptr = ptr
        self._finalizer = weakref.finalize(self, _release, _lib(), self._free_name, ptr)

    def _c(self):
        """The handle to pass to C; KpsError (ERROR_INVALID_HANDLE) when closed."""
        if self._ptr is None:
            raise KpsError(Status.ERROR_INVALID_HANDLE, "KPS_ERROR_INVALID_HANDLE",
                           "this %s is closed" % self._kind)
        return c_void_p(self._ptr)

    @property
    def closed(self):
        """True once the handle was freed."""
        return self._ptr is None

    @property
    def handle(self):
        """The raw C handle as an int (None when closed); still owned by this object."""
        return self._ptr

    def close(self):
        """Free the C handle now (idempotent)."""
        if self._ptr is None:
            return
        self._ptr = None
        st = self._finalizer()
        if st is not None and st != Status.OK:
            raise _error(st, self._free_name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        state = "closed" if self._ptr is None else "0x%x" % self._ptr
        return "<kps.%s %s>" % (type(self).__name__, state)


class Design(_Handle):
    """A validated design (``KpsDesign``): control points, rods, widths, fabric, materials.

    Create with :meth:`from_json`, :meth:`from_file`, :meth:`from_dict` or :meth:`clone`.
    The format is documented in docs/DESIGN_FORMAT.md.
    """

    _free_name = "kps_design_free"
    _kind = "design"

    @classmethod
    def _adopt(cls, ptr):
        obj = cls.__new__(cls)
        _Handle.__init__(obj, ptr)
        return obj

    def __init__(self, source):
        """``Design(x)``: from a dict (JSON document), JSON text (str/bytes) or another Design (a copy)."""
        if isinstance(source, Design):
            ptr = source._clone_ptr()
        elif isinstance(source, dict):
            ptr = Design._parse(_json.dumps(source).encode("utf-8"))
        elif isinstance(source, (str, bytes, bytearray)):
            ptr = Design._parse(source)
        else:
            raise TypeError("Design(): expected a dict, JSON text or a Design, got %s" % type(source).__name__)
        _Handle.__init__(self, ptr)

    @staticmethod
    def _parse(text):
        data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
        h = c_void_p()
        _call("kps_design_from_json", data, len(data), byref(h))
        return h.value

    @classmethod
    def from_json(cls, text):
        """Parse and validate JSON text (str or UTF-8 bytes). Raises KpsError (ERROR_PARSE,
        ERROR_INVALID_DESIGN with the JSON path in the message)."""
        return cls._adopt(cls._parse(text))

    @classmethod
    def from_dict(cls, doc):
        """From a JSON document as Python objects (dicts, lists, numbers)."""
        return cls._adopt(cls._parse(_json.dumps(doc)))

    @classmethod
    def from_file(cls, path):
        """Load a design file (str or os.PathLike). Raises KpsError (ERROR_IO, ERROR_PARSE, ...)."""
        h = c_void_p()
        _call("kps_design_from_file", _path_arg(path), byref(h))
        return cls._adopt(h.value)

    def to_json(self):
        """Canonical JSON text (every field explicit); loading it gives an equal design."""
        lib = _lib()
        n = c_size_t(0)
        st = lib.kps_design_to_json(self._c(), None, 0, byref(n))
        if st != Status.OK:
            raise _error(st, "kps_design_to_json")
        buf = ctypes.create_string_buffer(n.value)
        st = lib.kps_design_to_json(self._c(), buf, n.value, byref(n))
        if st != Status.OK:
            raise _error(st, "kps_design_to_json")
        return buf.value.decode("utf-8")

    def to_dict(self):
        """The canonical JSON document as Python objects."""
        return _json.loads(self.to_json())

    def _clone_ptr(self):
        h = c_void_p()
        _call("kps_design_clone", self._c(), byref(h))
        return h.value

    def clone(self):
        """A new, independent copy (its own handle)."""
        return Design._adopt(self._clone_ptr())

    __copy__ = clone

    def __deepcopy__(self, memo):
        return self.clone()

    @property
    def parameter_count(self):
        """n = 4 Q for Q control points."""
        n = c_size_t(0)
        _call("kps_design_parameter_count", self._c(), byref(n))
        return n.value

    @property
    def control_point_count(self):
        """Q, the number of control points."""
        n = c_size_t(0)
        _call("kps_design_control_point_count", self._c(), byref(n))
        return n.value

    def control_point(self, i):
        """Control point ``i``'s layout position (x, y) in mm."""
        xy = (c_double * 2)()
        _call("kps_design_get_control_point", self._c(), int(i), xy)
        return (xy[0], xy[1])

    def set_control_point(self, i, x, y):
        """Move control point ``i`` to (x, y) mm; the design is validated (unchanged on error)."""
        _call("kps_design_set_control_point", self._c(), int(i), float(x), float(y))

    def get_parameters(self):
        """p = (q₁x, q₁y, …, q_Qx, q_Qy, w_n₁ … w_nQ, w_b₁ … w_bQ) in mm: float64 array or list."""
        n = self.parameter_count
        buf, ptr = _out_array(c_double, n)
        _call("kps_design_get_parameters", self._c(), ptr, n)
        return _result(buf, None)

    def set_parameters(self, p):
        """Replace all parameters (length 4 Q, any array-like). The result is fully validated; on
        error (KpsError ERROR_INVALID_ARGUMENT / ERROR_INVALID_DESIGN) the design is unchanged.
        Widths become per-control-point arrays."""
        buf, ptr, n = _in_doubles(p)
        _call("kps_design_set_parameters", self._c(), ptr, n)
        del buf

    parameters = property(get_parameters, set_parameters, doc="The parameter vector (get/set).")

    # Forward edits (paper §5.1). Each is validated before it applies; on error (KpsError) the
    # design is unchanged. Apply to a scene with Scene.set_design, then solve.
    def set_stretch(self, stretch):
        """Membrane pre-stretch s > 0 (StVK fabric)."""
        _call("kps_design_set_stretch", self._c(), float(stretch))

    def set_rod_ghost(self, rod, ghost=True):
        """Make a rod a ghost rod (membrane boundary only, no rod mechanics) or simulated again."""
        _call("kps_design_set_rod_ghost", self._c(), rod, bool(ghost))

    def set_split(self, point, split=True):
        """Add or remove a split pin (position shared, no moment) at a control point."""
        _call("kps_design_set_split", self._c(), point, bool(split))

    def insert_control_point(self, rod, t):
        """Insert a control point into a rod at spline parameter t; returns its index."""
        i = c_size_t(0)
        _call("kps_design_insert_control_point", self._c(), rod, float(t), byref(i))
        return i.value

    def split_rod(self, rod, t):
        """Split a rod at spline parameter t (new control point + pin); returns the point."""
        i = c_size_t(0)
        _call("kps_design_split_rod", self._c(), rod, float(t), byref(i))
        return i.value

    def remove_control_point(self, point):
        """Remove a control point from every rod through it; later indices shift down."""
        _call("kps_design_remove_control_point", self._c(), point)

    def add_rod(self, points, closed=False):
        """Add a rod through ``points``: each an existing control-point index or an (x, y) pair
        for a new point. Returns the rod index."""
        arr = (_RodPoint * len(points))()
        for k, p in enumerate(points):
            if isinstance(p, int):
                arr[k].control_point = p
            else:
                arr[k].control_point = -1
                arr[k].xy[0], arr[k].xy[1] = float(p[0]), float(p[1])
        r = c_size_t(0)
        _call("kps_design_add_rod", self._c(), arr, len(points), bool(closed), byref(r))
        return r.value

    def remove_rod(self, rod):
        """Remove a rod (and the control points only it used); later rods shift down."""
        _call("kps_design_remove_rod", self._c(), rod)

    @property
    def name(self):
        """The design's ``name`` field."""
        return self.to_dict().get("name", "")


class Scene(_Handle):
    """A design sampled and meshed with its current state (``KpsScene``).

    ``Scene(design)`` builds it (the scene keeps its own copy of the design, which may be closed
    afterwards). Positions are in mm, vertex i is row i; rod vertices come first.
    """

    _free_name = "kps_scene_free"
    _kind = "scene"

    def __init__(self, design):
        if not isinstance(design, Design):
            raise TypeError("Scene(): expected a kps.Design, got %s" % type(design).__name__)
        h = c_void_p()
        _call("kps_scene_new", design._c(), byref(h))
        _Handle.__init__(self, h.value)

    @classmethod
    def from_file(cls, path):
        """Load a design file and build its scene."""
        with Design.from_file(path) as d:
            return cls(d)

    def info(self):
        """Sizes of the scene as a :data:`SceneInfo` named tuple."""
        i = _SceneInfo()
        _call("kps_scene_info", self._c(), byref(i))
        return SceneInfo(*(getattr(i, f) for f, _ in _SceneInfo._fields_))

    def _vertex_array(self, width, fn):
        v = self.info().vertices
        buf, ptr = _out_array(c_double, width * v)
        _call(fn, self._c(), ptr, width * v)
        return _result(buf, width)

    def layout_positions(self):
        """Flat layout (print) positions, mm: (V, 2)."""
        return self._vertex_array(2, "kps_scene_layout_positions")

    def positions(self):
        """Current deformed positions, mm: (V, 3). Output frame: a part without anchors sits
        where its rod network best overlays its flat layout (upright, centred over it at z = 0),
        a part with anchors in the anchors' frame (``kps_scene_positions``)."""
        return self._vertex_array(3, "kps_scene_positions")

    def triangles(self):
        """Fabric triangles, counter-clockwise in the layout: (T, 3) vertex indices (uint32)."""
        t = self.info().triangles
        buf, ptr = _out_array(c_uint32, 3 * t)
        if t:
            _call("kps_scene_triangles", self._c(), ptr, 3 * t)
        return _result(buf, 3)

    def control_point_vertex(self, i):
        """The mesh vertex at control point ``i`` (KpsError ERROR_INVALID_ARGUMENT if none)."""
        if i < 0:
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "control point index %d is negative" % i, "kps_scene_control_point_vertex")
        v = c_uint32(0)
        _call("kps_scene_control_point_vertex", self._c(), i, byref(v))
        return v.value

    def rod_vertices(self, rod):
        """Mesh vertices of design rod ``rod`` in order along it (uint32 array / list of ints)."""
        if rod < 0:
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "rod index %d is negative" % rod, "kps_scene_rod_vertices")
        count = c_size_t(0)
        _call("kps_scene_rod_vertices", self._c(), rod, None, 0, byref(count))
        buf, ptr = _out_array(c_uint32, count.value)
        _call("kps_scene_rod_vertices", self._c(), rod, ptr, count.value, byref(count))
        return _result(buf, None)

    def get_design(self):
        """A new :class:`Design` holding the scene's current design."""
        h = c_void_p()
        _call("kps_scene_get_design", self._c(), byref(h))
        return Design._adopt(h.value)

    def set_design(self, design):
        """Forward edit: with the same topology the mesh is kept and the next solve starts warm;
        otherwise the scene is rebuilt. On error the scene is unchanged."""
        if not isinstance(design, Design):
            raise TypeError("set_design(): expected a kps.Design, got %s" % type(design).__name__)
        _call("kps_scene_set_design", self._c(), design._c())

    design = property(get_design, set_design, doc="The scene's design (a new Design on get).")

    def remesh(self):
        """Rebuild the fabric mesh at the current design, starting from the current deployed
        shape (solve next). Vertex indices and edit sessions of the old mesh no longer apply."""
        _call("kps_scene_remesh", self._c())

    @staticmethod
    def _report(r):
        try:
            status = Status(r.status)
        except ValueError:
            status = r.status
        return SolveReport(r.iterations, r.residual, r.energy, r.min_eigenvalue, r.seconds, bool(r.stable), status)

    def solve(self, tolerance=None, max_iterations=None, progress=None, check=True,
              coarse_start_vertices=None, progress_info=None):
        """Newton to static equilibrium from the current state; returns a :data:`SolveReport`.

        ``tolerance`` (dimensionless residual, default 1e-9) and ``max_iterations`` (default 500)
        override the library defaults; ``coarse_start_vertices`` (default 2000, 0 = never) is
        the scene size from which a solve from the flat layout starts from a coarser solve. ``progress(iteration, residual, energy)`` is called before
        every iteration on this thread; a true return value cancels the solve. An exception
        raised by ``progress`` cancels the solve and is re-raised here. It must not use this
        scene (that raises ERROR_BUSY). ``progress_info(p)`` is the same with a :data:`Progress`:
        the phase (coarse level k of n, anchor stage, final), and ``fraction``, an estimate of
        the fraction done in [0, 1] that never decreases, for a progress bar.

        With ``check`` (default) a solve that does not end converged and stable raises
        :class:`KpsError` (ERROR_NOT_CONVERGED, ERROR_CANCELLED, ERROR_NUMERICAL) with the report
        in ``.report``; with ``check=False`` the report is returned and its ``status`` tells.
        The scene keeps the last accepted iterate either way.
        """
        lib = _lib()
        opts = _SolveOptions()
        st = lib.kps_solve_options_default(byref(opts))
        if st != Status.OK:
            raise _error(st, "kps_solve_options_default")
        if tolerance is not None:
            opts.tolerance = float(tolerance)
        if max_iterations is not None:
            if max_iterations < 0:
                raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                               "max_iterations %d is negative" % max_iterations, "kps_scene_solve")
            opts.max_iterations = int(max_iterations)
        if coarse_start_vertices is not None:
            if coarse_start_vertices < 0:
                raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                               "coarse_start_vertices %d is negative" % coarse_start_vertices,
                               "kps_scene_solve")
            opts.coarse_start_vertices = int(coarse_start_vertices)
        raised = []
        cb = None
        if progress is not None:
            def trampoline(iteration, residual, energy, _user_data):
                try:
                    return 1 if progress(iteration, residual, energy) else 0
                except BaseException as e:  # re-raised after the C call returns
                    raised.append(e)
                    return 1

            cb = _ProgressFn(trampoline)  # referenced until the call returns
            opts.progress = cb
        cb_info = None
        if progress_info is not None:
            def trampoline_info(info, _user_data):
                try:
                    p = info.contents
                    return 1 if progress_info(Progress(
                        p.iteration, p.residual, p.energy, PHASES[p.phase] if p.phase < 3 else p.phase,
                        p.level, p.levels, p.stage, p.stages, p.fraction)) else 0
                except BaseException as e:
                    raised.append(e)
                    return 1

            cb_info = _ProgressInfoFn(trampoline_info)
            opts.progress_info = cb_info
        rep = _SolveReport()
        st = lib.kps_scene_solve(self._c(), byref(opts), byref(rep))
        if raised:
            raise raised[0]
        if st == Status.OK:
            return self._report(rep)
        if st in _SOLVER_STATUSES:
            report = self._report(rep)
            if not check:
                return report
            raise _error(st, "kps_scene_solve", report)
        raise _error(st, "kps_scene_solve")

    def find_states(self, probes=None, perturbation=None, distinct=None, same_energy=None,
                    progress=None):
        """Look for other stable states of this design; returns a :data:`StateSearchReport`.

        Each of ``probes`` (default 6) probes deploys a copy of the design with one control
        point moved by ``perturbation`` mm (default 1e-6; first, where the problem is not
        symmetric about the layout plane, the opposite ``initial``), carries that shape onto
        this scene's mesh and re-solves it here, so each state found is a stable equilibrium of
        exactly this design and mesh. States within ``distinct`` mm RMS at the control points
        (default 0.5, after the best rigid alignment of each part) or with energies equal to ``same_energy``
        relative (default 1e-7: a drift along a near-zero-energy mode) count as one. Needs a
        converged, stable state (else ERROR_NOT_CONVERGED) and leaves the scene there.
        ``progress(probe, probes)`` is called before each probe; a true return cancels
        (ERROR_CANCELLED, the states found so far are kept). Read the states with
        :meth:`found_states`, switch with :meth:`adopt_state`."""
        lib = _lib()
        opts = _StateSearchOptions()
        st = lib.kps_state_search_options_default(byref(opts))
        if st != Status.OK:
            raise _error(st, "kps_state_search_options_default")
        if probes is not None:
            if probes < 0:
                raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                               "probes %d is negative" % probes, "kps_scene_find_states")
            opts.probes = int(probes)
        for name, value in (("perturbation", perturbation), ("distinct", distinct),
                            ("same_energy", same_energy)):
            if value is not None:
                setattr(opts, name, float(value))
        raised = []
        cb = None
        if progress is not None:
            cb = _two_argument_callback(_StateSearchProgressFn, progress, raised)
            opts.progress = cb
        r = _StateSearchReport()
        st = lib.kps_scene_find_states(self._c(), byref(opts), byref(r))
        if raised:
            raise raised[0]
        if st != Status.OK:
            raise _error(st, "kps_scene_find_states")
        return StateSearchReport(*(getattr(r, f) for f, _ in _StateSearchReport._fields_))

    def found_states(self):
        """The other stable states of the last :meth:`find_states`, as :data:`FoundState`
        tuples (lowest energy first; cleared when the state or design changes)."""
        out = []
        lib = _lib()
        while True:
            f = _FoundState()
            st = lib.kps_scene_found_state(self._c(), len(out), byref(f))
            if st == Status.ERROR_INVALID_ARGUMENT:
                return out
            if st != Status.OK:
                raise _error(st, "kps_scene_found_state")
            out.append(FoundState(*(getattr(f, n) for n, _ in _FoundState._fields_)))

    def adopt_state(self, index):
        """Make found state ``index`` the scene's state; the replaced state takes its place in
        :meth:`found_states`, so adopting ``index`` again goes back."""
        if index < 0:
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "index %d is negative" % index, "kps_scene_adopt_state")
        _call("kps_scene_adopt_state", self._c(), int(index))

    def step(self):
        """One Newton iteration; returns its :data:`SolveReport` (``stable`` only if converged)."""
        rep = _SolveReport()
        st = _lib().kps_scene_step(self._c(), byref(rep))
        if st == Status.OK:
            return self._report(rep)
        raise _error(st, "kps_scene_step", self._report(rep) if st in _SOLVER_STATUSES else None)

    def write_obj(self, path, positions=None):
        """The current shape as Wavefront OBJ (mm; triangles; rods as polylines); with
        ``positions`` (V × 3, e.g. an edit target) the mesh at those positions instead."""
        if positions is None:
            _call("kps_scene_write_obj", self._c(), _path_arg(path))
            return
        buf, ptr, n = _in_doubles(positions)
        _call("kps_scene_write_obj_positions", self._c(), ptr, n, _path_arg(path))
        del buf

    def write_obj_solids(self, path):
        """As :meth:`write_obj`, plus each printed rod as a solid (its rectangular section swept
        in the rod's material frame, group ``rod_<id>_solid``; corners after the mesh
        vertices)."""
        _call("kps_scene_write_obj_solids", self._c(), _path_arg(path))

    def write_stl(self, path):
        """The fabric triangles and the rod solids as binary STL (mm)."""
        _call("kps_scene_write_stl", self._c(), _path_arg(path))

    def write_ply(self, path):
        """The current shape as ASCII PLY with per-vertex min_stretch and rod_strain."""
        _call("kps_scene_write_ply", self._c(), _path_arg(path))

    def write_svg_layout(self, path):
        """The flat print layout as SVG at 1:1 mm."""
        _call("kps_scene_write_svg_layout", self._c(), _path_arg(path))

    def write_print_paths(self, path, **options):
        """Print paths of the rods (ghost rods excluded) as G-code or polylines.

        ``options`` override fields of ``KpsPrintOptions`` (defaults in brackets; mm, mm/s, °C):
        ``max_line_width`` [0.4], ``layer_height`` [0.1], ``filament_diameter`` [1.75],
        ``print_speed`` [30], ``travel_speed`` [120], ``nozzle_temperature`` [210],
        ``bed_temperature`` [60], ``z_offset`` [0], ``origin_x`` / ``origin_y`` [0],
        ``z_hop`` [1], ``fan_speed`` [100 %], ``on_fabric`` [True: add the fabric thickness],
        ``home`` [True: G28], ``format`` ["gcode" or "polylines", or :data:`PRINT_GCODE` /
        :data:`PRINT_POLYLINES`]. An unknown option raises :class:`TypeError`; an invalid value
        raises ERROR_INVALID_ARGUMENT naming ``opts.<field>``.
        """
        lib = _lib()
        opts = _PrintOptions()
        st = lib.kps_print_options_default(byref(opts))
        if st != Status.OK:
            raise _error(st, "kps_print_options_default")
        names = {f for f, _ in _PrintOptions._fields_}
        for key, value in options.items():
            if key not in names:
                raise TypeError("write_print_paths: unknown option %r (one of %s)"
                                % (key, ", ".join(sorted(names))))
            if key == "format" and isinstance(value, str):
                if value not in _PRINT_FORMATS:
                    raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                                   "opts.format: must be 'gcode' or 'polylines' (got %r)" % value,
                                   "kps_scene_write_print_paths")
                value = _PRINT_FORMATS[value]
            elif key == "format" and not 0 <= int(value) < 2 ** 32:
                raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                               "opts.format: unknown format %r" % value, "kps_scene_write_print_paths")
            elif key in ("on_fabric", "home"):
                value = bool(value)
            elif key != "format":
                value = float(value)
            setattr(opts, key, value)
        _call("kps_scene_write_print_paths", self._c(), byref(opts), _path_arg(path))

    def field(self, name):
        """Per-vertex guidance field: ``rod_strain``, ``min_stretch`` or ``max_stretch``."""
        if name not in FIELDS:
            raise ValueError("field(): unknown field %r (one of %s)" % (name, ", ".join(FIELDS)))
        n = self.info().vertices
        buf, ptr = _out_array(c_double, n)
        _call("kps_scene_field", self._c(), FIELDS[name], ptr, n)
        return _result(buf, None)

    def rod_strain(self, rod):
        """Strain summary of a design rod (:data:`RodStrain`)."""
        r = _RodStrain()
        _call("kps_scene_rod_strain", self._c(), rod, byref(r))
        return RodStrain(r.min, r.mean, r.max, r.min_vertex)

    def design_report(self):
        """The design report (most compressed rods, sagging regions, suggestions) as a dict."""
        n = c_size_t(0)
        _call("kps_scene_design_report", self._c(), None, 0, byref(n))
        buf = ctypes.create_string_buffer(n.value)
        _call("kps_scene_design_report", self._c(), buf, n.value, byref(n))
        return _json.loads(buf.value.decode("utf-8"))

    def compensate_stretch(self, stretch):
        """A new :class:`Design` at pre-stretch ``stretch`` with widths (within the bounds)
        chosen so that the re-solved deployed shape changes least (rigidly aligned RMS per
        vertex), and its :data:`StretchReport`: first-order predictions and the re-solved
        changes of the stretch alone and of the returned design (never worse). Needs a
        converged, stable equilibrium; the scene is left as it was. At the iteration limit,
        or when no width change lowers the re-solved change by 5 % (the design is then the
        stretch alone), raises ERROR_NOT_CONVERGED (the message says how far it got and what
        the trials re-solved to; the error's ``report`` is the pair (best design, report))."""
        h = c_void_p()
        r = _StretchReport()
        st = _lib().kps_scene_compensate_stretch(self._c(), float(stretch), byref(h), byref(r))
        design = Design._adopt(h.value) if h.value else None
        rep = StretchReport(
            r.predicted_uncompensated, r.predicted_compensated, r.resolved_uncompensated,
            r.resolved_compensated, r.max_relative_width_change, r.clamped, r.iterations,
            r.solves, r.seconds, r.status) if design is not None else None
        if st != Status.OK:
            # At the iteration limit (or with no gain) the best design travels with the error.
            raise _error(st, "kps_scene_compensate_stretch", (design, rep))
        return design, rep

    def sensitivity(self):
        """S = dx/dp of :meth:`positions` at the current equilibrium: (3V, P) — numpy array when numpy
        is available, else a list of P columns. Raises ERROR_NOT_CONVERGED before a converged,
        stable solve. Cached by the library until the state changes."""
        i = self.info()
        rows, cols = 3 * i.vertices, i.parameters
        buf, ptr = _out_array(c_double, rows * cols)
        _call("kps_scene_sensitivity", self._c(), ptr, rows, cols)
        if np is not None:
            return buf.reshape(cols, rows).T
        flat = list(buf)
        return [flat[j * rows:(j + 1) * rows] for j in range(cols)]

    def modes(self, k):
        """The ``k`` dominant design-space modes at the current equilibrium (:class:`Modes`)."""
        return Modes(self, k)


class Modes(_Handle):
    """Dominant design-space modes (``KpsModes``, docs/DESIGN.md §6): SVD of S P at an equilibrium.

    ``len(modes)`` modes (at most the ``k`` asked for), ``singular_values()``, ``shape(i)``
    (V, 3) — the shape change S P Δp̃ of mode i — and ``parameters(i)`` (4 Q) — its parameter
    direction in parameter units. Independent of the scene once built; a context manager.
    """

    _free_name = "kps_modes_free"
    _kind = "modes"

    def __init__(self, scene, k):
        if not isinstance(scene, Scene):
            raise TypeError("Modes(): expected a kps.Scene, got %s" % type(scene).__name__)
        if k < 1:
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "k must be at least 1 (got %d)" % k, "kps_scene_modes")
        h = c_void_p()
        _call("kps_scene_modes", scene._c(), int(k), byref(h))
        _Handle.__init__(self, h.value)
        n = c_size_t(0)
        _call("kps_modes_count", self._c(), byref(n))
        self._count = n.value
        self._vertices = scene.info().vertices
        self._parameters = scene.info().parameters

    def __len__(self):
        return self._count

    def _index(self, i):
        if not 0 <= i < self._count:
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "mode %d does not exist (%d modes)" % (i, self._count), "kps_modes_shape")
        return i

    def singular_values(self):
        """σ₀ ≥ σ₁ ≥ … (1-D)."""
        buf, ptr = _out_array(c_double, self._count)
        _call("kps_modes_singular_values", self._c(), ptr, self._count)
        return _result(buf, None)

    def shape(self, i):
        """Shape change of mode i, mm per unit step: (V, 3)."""
        buf, ptr = _out_array(c_double, 3 * self._vertices)
        _call("kps_modes_shape", self._c(), self._index(i), ptr, 3 * self._vertices)
        return _result(buf, 3)

    def parameters(self, i):
        """Parameter direction of mode i (parameter units, docs/DESIGN.md §8 order): 1-D."""
        buf, ptr = _out_array(c_double, self._parameters)
        _call("kps_modes_parameters", self._c(), self._index(i), ptr, self._parameters)
        return _result(buf, None)


class Edit(_Handle):
    """An inverse-design edit session (``KpsEdit``, docs/DESIGN.md §7) on a scene at equilibrium.

    ``set_goal(vertices, xyz, weights)`` or the helpers ``translate``/``rotate``/``scale`` set
    the goal; ``target()`` returns the first-order target x* as (V, 3) and a
    :data:`TargetReport` (``force_residual`` tells when the linearization is no longer valid);
    ``target_parameters()`` the parameters of that target; ``result(...)`` runs the nonlinear
    optimization, after which the scene holds the result (or its best iterate, see the C docs).
    """

    _free_name = "kps_edit_free"
    _kind = "edit"

    def __init__(self, scene):
        if not isinstance(scene, Scene):
            raise TypeError("Edit(): expected a kps.Scene, got %s" % type(scene).__name__)
        h = c_void_p()
        _call("kps_edit_new", scene._c(), byref(h))
        _Handle.__init__(self, h.value)
        self._scene = scene  # keeps the scene alive as long as the edit
        info = scene.info()
        self._vertices, self._parameters = info.vertices, info.parameters

    @staticmethod
    def _selection(vertices, weights):
        v = [int(x) for x in (vertices.tolist() if hasattr(vertices, "tolist") else vertices)]
        if any(x < 0 for x in v):
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "vertex indices must be non-negative", "kps_edit_set_goal")
        vb = (c_uint32 * max(len(v), 1))(*v)
        wb, wp, wn = _in_doubles(weights)
        if wn != len(v):
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "%d vertices need %d weights, got %d" % (len(v), len(v), wn), "kps_edit_set_goal")
        return vb, wb, wp, len(v)

    def set_goal(self, vertices, xyz, weights):
        """Goal: target positions ``xyz`` (n, 3) of ``vertices`` with soft weights in [0, 1]."""
        vb, wb, wp, n = self._selection(vertices, weights)
        xb, xp, xn = _in_doubles(xyz)
        if xn != 3 * n:
            raise KpsError(Status.ERROR_INVALID_ARGUMENT, "KPS_ERROR_INVALID_ARGUMENT",
                           "%d vertices need %d coordinates, got %d" % (n, 3 * n, xn), "kps_edit_set_goal")
        _call("kps_edit_set_goal", self._c(), vb, xp, wp, n)
        del xb, wb

    def translate(self, vertices, weights, d):
        """Goal: the selection's snapshot positions translated by ``d`` (3 values, mm)."""
        vb, wb, wp, n = self._selection(vertices, weights)
        db = (c_double * 3)(*[float(x) for x in d])
        _call("kps_edit_goal_translate", self._c(), vb, wp, n, db)
        del wb

    def rotate(self, vertices, weights, axis, pivot, angle):
        """Goal: rotated by ``angle`` (radians) about ``axis`` through ``pivot``."""
        vb, wb, wp, n = self._selection(vertices, weights)
        ab = (c_double * 3)(*[float(x) for x in axis])
        pb = (c_double * 3)(*[float(x) for x in pivot])
        _call("kps_edit_goal_rotate", self._c(), vb, wp, n, ab, pb, float(angle))
        del wb

    def scale(self, vertices, weights, pivot, factor):
        """Goal: scaled by ``factor`` about ``pivot``."""
        vb, wb, wp, n = self._selection(vertices, weights)
        pb = (c_double * 3)(*[float(x) for x in pivot])
        _call("kps_edit_goal_scale", self._c(), vb, wp, n, pb, float(factor))
        del wb

    def target(self):
        """First-order target (eq. 7): (x* as (V, 3), :data:`TargetReport`)."""
        buf, ptr = _out_array(c_double, 3 * self._vertices)
        rep = _TargetReport()
        _call("kps_edit_target", self._c(), ptr, 3 * self._vertices, byref(rep))
        return _result(buf, 3), TargetReport(*(getattr(rep, f) for f, _ in _TargetReport._fields_))

    def advance(self, check=True):
        """Progressive step (paper §5.3): apply the last target's parameters, solve, and
        re-snapshot the edit there with the same goal; returns an :data:`AdvanceReport` (goal
        distance before and after, mm). Call :meth:`target` again afterwards. With ``check`` a
        status other than OK raises :class:`KpsError` (report in ``.report``)."""
        rep = _AdvanceReport()
        st = _lib().kps_edit_advance(self._c(), None, byref(rep))
        try:
            status = Status(rep.status)
        except ValueError:
            status = rep.status
        report = AdvanceReport(rep.goal_distance_before, rep.goal_distance_after,
                               rep.step_fraction, rep.solves, rep.iterations, rep.seconds, status)
        if st == Status.OK or not check:
            return report
        raise _error(st, "kps_edit_advance", report)

    def target_parameters(self):
        """The parameters of the last target (1-D)."""
        buf, ptr = _out_array(c_double, self._parameters)
        _call("kps_edit_target_parameters", self._c(), ptr, self._parameters)
        return _result(buf, None)

    def result(self, tolerance=None, max_iterations=None, constraint_weight=None, goal_blend=None,
               rest_weight=None, progress=None, check=True):
        """Nonlinear result optimization (eq. 8; ``goal_blend`` 1 = towards the goal itself,
        0 = towards the last target; ``rest_weight`` keeps the other vertices in place); returns
        a :data:`ResultReport` with the goal distance before and after (mm). ``progress(iteration, objective)`` returning true cancels. With
        ``check`` a status other than OK raises :class:`KpsError` (report in ``.report``)."""
        lib = _lib()
        opts = _ResultOptions()
        st = lib.kps_result_options_default(byref(opts))
        if st != Status.OK:
            raise _error(st, "kps_result_options_default")
        for name, value in (("tolerance", tolerance), ("constraint_weight", constraint_weight),
                            ("goal_blend", goal_blend), ("rest_weight", rest_weight)):
            if value is not None:
                setattr(opts, name, float(value))
        if max_iterations is not None:
            opts.max_iterations = int(max_iterations)
        raised = []
        cb = None
        if progress is not None:
            cb = _two_argument_callback(_ResultProgressFn, progress, raised)
            opts.progress = cb
        rep = _ResultReport()
        st = lib.kps_edit_result(self._c(), byref(opts), byref(rep))
        if raised:
            raise raised[0]
        try:
            status = Status(rep.status)
        except ValueError:
            status = rep.status
        report = ResultReport(rep.iterations, rep.initial_objective, rep.objective, rep.solves, rep.seconds,
                              bool(rep.stable), status, rep.goal_distance_before,
                              rep.goal_distance_after, rep.goal_fraction, rep.limits)
        if st == Status.OK or not check:
            return report
        raise _error(st, "kps_edit_result", report)
