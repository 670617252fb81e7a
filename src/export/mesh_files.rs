//! OBJ (triangles plus rods as polylines) and ASCII PLY (with per-vertex guidance fields) of
//! the deployed shape.

use super::fields;
use crate::scene::Scene;
use std::fmt::Write;

/// Wavefront OBJ: `v` per vertex (mm, output frame: `Scene::reported_positions`), `f` per fabric triangle, `l` per design rod (ghost rods
/// included, closed rods repeat their first vertex), grouped by rod id.
pub fn obj(scene: &Scene) -> String {
    obj_of(scene, &scene.reported_positions(), "deployed shape")
}

/// The scene's mesh and rods as OBJ at other positions (one per vertex: a target, a mode's
/// shape added to the current one, a goal), titled `what` in the header comment.
pub fn obj_of(scene: &Scene, positions: &[[f64; 3]], what: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# kps {} — {what} of \"{}\" (mm)",
        env!("CARGO_PKG_VERSION"),
        scene.design.name
    );
    for p in positions {
        let _ = writeln!(s, "v {:.9} {:.9} {:.9}", p[0], p[1], p[2]);
    }
    if !scene.triangles().is_empty() {
        let _ = writeln!(s, "g fabric");
        for t in scene.triangles() {
            let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
    }
    for (r, rod) in scene.design.rods.iter().enumerate() {
        let Some(vs) = scene.rod_vertices(r) else {
            continue;
        };
        if vs.len() < 2 {
            continue;
        }
        let _ = writeln!(s, "g rod_{r}{}", if rod.ghost { "_ghost" } else { "" });
        let _ = write!(s, "l");
        for v in vs {
            let _ = write!(s, " {}", v + 1);
        }
        if rod.closed {
            let _ = write!(s, " {}", vs[0] + 1);
        }
        let _ = writeln!(s);
    }
    s
}

/// ASCII PLY with per-vertex `min_stretch` / `max_stretch` (fabric principal stretches; NaN off
/// fabric)
/// and `rod_strain` (axial strain, compression < 0; 0 off rods), and the fabric faces.
pub fn ply(scene: &Scene) -> String {
    let stretch = fields::fabric_min_stretch(&scene.model, &scene.positions);
    let strain = fields::rod_axial_strain(&scene.model, &scene.positions);
    let max_stretch = fields::fabric_max_stretch(&scene.model, &scene.positions);
    let tris = scene.triangles();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "ply\nformat ascii 1.0\ncomment kps {} deployed shape of \"{}\" (mm)",
        env!("CARGO_PKG_VERSION"),
        scene.design.name
    );
    let _ = writeln!(s, "element vertex {}", scene.positions.len());
    let _ = writeln!(s, "property double x\nproperty double y\nproperty double z\nproperty double min_stretch\nproperty double max_stretch\nproperty double rod_strain");
    let _ = writeln!(
        s,
        "element face {}\nproperty list uchar uint vertex_indices\nend_header",
        tris.len()
    );
    for (i, p) in scene.reported_positions().iter().enumerate() {
        let _ = writeln!(
            s,
            "{:.9} {:.9} {:.9} {:.9} {:.9} {:.9e}",
            p[0], p[1], p[2], stretch[i], max_stretch[i], strain[i]
        );
    }
    for t in tris {
        let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
    }
    s
}
