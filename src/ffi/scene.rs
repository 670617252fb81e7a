//! C API: scenes (build from a design, sizes, geometry queries, layout SVG).

use super::design::{design_handle, with_design, KpsDesign};
use super::guard::{cstr, guard, out, out_slice, write_indices, FfiError};
use super::handles::Registry;
use super::status::KpsStatus;
use crate::scene::Scene;
use std::os::raw::c_char;

/// Opaque scene handle: one design sampled and meshed, with its current state.
pub struct KpsScene {
    _private: [u8; 0],
}

/// Sizes of a scene (`kps_scene_info`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct KpsSceneInfo {
    /// Mesh vertices (rod and fabric share vertices; rod vertices come first).
    pub vertices: usize,
    /// Fabric triangles (0 for a rod-only scene).
    pub triangles: usize,
    /// Rods of the design file (ghost rods included; ids are the design-file indices).
    pub rods: usize,
    /// Vertices on rods (a prefix 0 … rod_vertices−1 of the vertex list).
    pub rod_vertices: usize,
    /// Rigid junctions (control points where ≥ 2 simulated rod ends meet, split pins excluded).
    pub junctions: usize,
    /// Unknowns: 3 per vertex, 1 twist per simulated rod edge, 3 per junction.
    pub dofs: usize,
    /// Design parameters (4 per control point).
    pub parameters: usize,
}

pub(crate) static SCENES: Registry<Scene> = Registry::new("KpsScene");

pub(crate) fn with_scene<R>(
    h: *const KpsScene,
    f: impl FnOnce(&mut Scene) -> Result<R, FfiError>,
) -> Result<R, FfiError> {
    SCENES.with(h as usize, "scene", f)
}

/// Build a scene from a design (the scene keeps its own copy): sample the rods, mesh the
/// fabric conformingly, set up the flat initial state. Errors: KPS_ERROR_NULL_ARGUMENT,
/// KPS_ERROR_INVALID_HANDLE, KPS_ERROR_INVALID_DESIGN (e.g. the mesh would exceed its size
/// limit), KPS_ERROR_NUMERICAL.
#[no_mangle]
pub extern "C" fn kps_scene_new(
    design: *const KpsDesign,
    out_scene: *mut *mut KpsScene,
) -> KpsStatus {
    guard("kps_scene_new", || {
        let o = out(out_scene, "out_scene")?;
        let d = with_design(design, |d| Ok(d.clone()))?;
        let s = Scene::new(&d)?;
        *o = SCENES.insert(s) as *mut KpsScene;
        Ok(())
    })
}

/// Release a scene. NULL is a no-op; a freed or foreign handle returns KPS_ERROR_INVALID_HANDLE;
/// a scene in use (by another thread, or by the call whose progress callback asks) returns
/// KPS_ERROR_BUSY and stays valid.
#[no_mangle]
pub extern "C" fn kps_scene_free(scene: *mut KpsScene) -> KpsStatus {
    guard("kps_scene_free", || SCENES.remove(scene as usize))
}

/// Sizes of the scene.
#[no_mangle]
pub extern "C" fn kps_scene_info(scene: *const KpsScene, info: *mut KpsSceneInfo) -> KpsStatus {
    guard("kps_scene_info", || {
        let o = out(info, "info")?;
        let i = with_scene(scene, |s| Ok(s.info()))?;
        *o = KpsSceneInfo {
            vertices: i.vertices,
            triangles: i.triangles,
            rods: i.rods,
            rod_vertices: i.rod_vertices,
            junctions: i.junctions,
            dofs: i.dofs,
            parameters: i.parameters,
        };
        Ok(())
    })
}

/// A new design handle holding the scene's current design (owned by the caller).
#[no_mangle]
pub extern "C" fn kps_scene_get_design(
    scene: *const KpsScene,
    out_design: *mut *mut KpsDesign,
) -> KpsStatus {
    guard("kps_scene_get_design", || {
        let o = out(out_design, "out_design")?;
        let d = with_scene(scene, |s| Ok(s.design.clone()))?;
        *o = design_handle(d);
        Ok(())
    })
}

/// Flat layout (print) positions, mm: `xy[2i], xy[2i+1]` for vertex i; `n` ≥ 2·vertices.
#[no_mangle]
pub extern "C" fn kps_scene_layout_positions(
    scene: *const KpsScene,
    xy: *mut f64,
    n: usize,
) -> KpsStatus {
    guard("kps_scene_layout_positions", || {
        with_scene(scene, |s| {
            let o = out_slice(xy, n, 2 * s.layout.len(), "xy")?;
            for (c, p) in o.chunks_exact_mut(2).zip(&s.layout) {
                c.copy_from_slice(p);
            }
            Ok(())
        })
    })
}

/// Current deformed positions, mm: `xyz[3i..3i+3]` for vertex i; `n` ≥ 3·vertices. Before
/// any solve this is the flat layout at z = 0 (plus the design's `initial.z` offsets, if any);
/// anchor offsets are applied by the solve.
///
/// Frame: a part with anchors is in the anchors' frame (the world); if its anchors all lie on
/// one non-vertical line (two pins, say) it could still turn about that line, and is turned so
/// that its rod centroid lies straight above the line (below for `initial: down`; on the side
/// it was solved to for `initial.z`). A part without anchors
/// is placed where its rod network best overlays its flat layout: the rigid motion (a proper
/// rotation and a translation) that minimizes Σ wᵢ |xᵢ − (layoutᵢ, 0)|² over the part's rod
/// vertices, each weighted by its rest rod length. Its length-weighted rod centroid then sits
/// over the layout's at z = 0, and it is turned as little as possible from the drawing
/// (upright, on the side it buckled to). The rule does not depend on the solver's gauge or the
/// mesh resolution, and it rotates with the layout. Successive states keep the rule, so an
/// edit moves the shape only by what the edit changes. A part whose rods all lie on one line
/// is only translated. `kps_scene_sensitivity`, modes, edit targets and exports use the same
/// frame.
#[no_mangle]
pub extern "C" fn kps_scene_positions(
    scene: *const KpsScene,
    xyz: *mut f64,
    n: usize,
) -> KpsStatus {
    guard("kps_scene_positions", || {
        with_scene(scene, |s| {
            let o = out_slice(xyz, n, 3 * s.positions.len(), "xyz")?;
            for (c, p) in o.chunks_exact_mut(3).zip(&s.reported_positions()) {
                c.copy_from_slice(p);
            }
            Ok(())
        })
    })
}

/// Fabric triangles as vertex indices, counter-clockwise in the layout: `idx[3t..3t+3]`;
/// `n` ≥ 3·triangles.
#[no_mangle]
pub extern "C" fn kps_scene_triangles(
    scene: *const KpsScene,
    idx: *mut u32,
    n: usize,
) -> KpsStatus {
    guard("kps_scene_triangles", || {
        with_scene(scene, |s| {
            let tris = s.triangles();
            let o = out_slice(idx, n, 3 * tris.len(), "idx")?;
            for (c, t) in o.chunks_exact_mut(3).zip(tris) {
                for k in 0..3 {
                    c[k] = t[k] as u32;
                }
            }
            Ok(())
        })
    })
}

/// The mesh vertex at control point `i`. KPS_ERROR_INVALID_ARGUMENT when `i` is out of range
/// or the point lies only on ghost rods of a rod-only scene (which have no vertices).
#[no_mangle]
pub extern "C" fn kps_scene_control_point_vertex(
    scene: *const KpsScene,
    i: usize,
    v: *mut u32,
) -> KpsStatus {
    guard("kps_scene_control_point_vertex", || {
        let o = out(v, "v")?;
        let r = with_scene(scene, |s| {
            let q = s.design.control_points.len();
            if i >= q {
                return Err(FfiError::invalid(format!(
                    "i: control point {i} does not exist ({q} control points)"
                )));
            }
            s.control_point_vertex(i)
                .ok_or_else(|| FfiError::invalid(format!("i: control point {i} lies only on ghost rods, which a rod-only scene does not sample")))
        })?;
        *o = r as u32;
        Ok(())
    })
}

/// Mesh vertices of design rod `rod` in order along the rod (a rod split at junctions still
/// answers as one chain; closed rods do not repeat their first vertex; ghost rods of a
/// rod-only scene have none). snprintf style: `(NULL, 0, &count)` queries the count; a short
/// buffer returns KPS_ERROR_BUFFER_TOO_SMALL and still sets `*count`.
#[no_mangle]
pub extern "C" fn kps_scene_rod_vertices(
    scene: *const KpsScene,
    rod: usize,
    idx: *mut u32,
    n: usize,
    count: *mut usize,
) -> KpsStatus {
    guard("kps_scene_rod_vertices", || {
        let v = with_scene(scene, |s| {
            let r = s.design.rods.len();
            s.rod_vertices(rod).map(|v| v.to_vec()).ok_or_else(|| {
                FfiError::invalid(format!("rod: rod {rod} does not exist ({r} rods)"))
            })
        })?;
        write_indices(&v, idx, n, count, "idx")
    })
}

/// Write the print sheet: the flat layout as SVG at 1:1 mm to the NUL-terminated UTF-8 `path`.
/// Rods are filled outlines of their in-plane width w_b (`<path id="rod-R" class="rod-outline">`,
/// offset ±w_b/2 along the mitred normal at each rod vertex; closed rods as two rings, evenodd);
/// the fabric cut line; ghost rods dashed (not printed); junctions (circles) and split pins
/// (diamonds); registration marks outside the four corners; a 10 mm scale bar; a text block with
/// design, pre-stretch, materials, width ranges and "print at 100 %". Coordinates have 7
/// decimals; the root's `data-layout-to-sheet="1 0 0 -1 tx ty"` maps layout to sheet (y flipped).
/// Errors: KPS_ERROR_NULL_ARGUMENT, KPS_ERROR_INVALID_HANDLE, KPS_ERROR_IO.
#[no_mangle]
pub extern "C" fn kps_scene_write_svg_layout(
    scene: *const KpsScene,
    path: *const c_char,
) -> KpsStatus {
    guard("kps_scene_write_svg_layout", || {
        let p = cstr(path, "path")?;
        let svg = with_scene(scene, |s| Ok(crate::export::svg::layout_svg(s)))?;
        std::fs::write(p, svg)
            .map_err(|e| FfiError::new(KpsStatus::KPS_ERROR_IO, format!("{p}: {e}")))
    })
}
