//! OBJ (triangles plus rods as polylines, optionally as solids), ASCII PLY (with per-vertex
//! guidance fields) and binary STL (fabric and rod solids) of the deployed shape.

use super::fields;
use super::rod_solids::{rod_solids, RodSolid};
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

/// `obj` plus each printed rod as a solid (`rod_solids`): its corners appended after the mesh
/// vertices, its quads in group `rod_<id>_solid`.
pub fn obj_with_solids(scene: &Scene) -> String {
    let mut s = obj(scene);
    let mut base = scene.layout.len() + 1;
    for sol in rod_solids(scene) {
        let _ = writeln!(s, "g rod_{}_solid", sol.rod);
        for c in &sol.corners {
            let _ = writeln!(s, "v {:.9} {:.9} {:.9}", c[0], c[1], c[2]);
        }
        for q in &sol.quads {
            let _ = writeln!(
                s,
                "f {} {} {} {}",
                q[0] + base,
                q[1] + base,
                q[2] + base,
                q[3] + base
            );
        }
        base += sol.corners.len();
    }
    s
}

/// Binary STL (little-endian; 80-byte header, triangle count, per triangle the unit normal,
/// three corners as f32 mm and a zero attribute): the fabric triangles (a surface without
/// thickness, normals by the mesh's orientation) and every printed rod's solid, each quad as
/// two triangles.
pub fn stl(scene: &Scene) -> Vec<u8> {
    let x = scene.reported_positions();
    let solids: Vec<RodSolid> = rod_solids(scene);
    let mut tris: Vec<[[f64; 3]; 3]> = scene
        .triangles()
        .iter()
        .map(|t| [x[t[0]], x[t[1]], x[t[2]]])
        .collect();
    for sol in &solids {
        for q in &sol.quads {
            let c = |i: usize| sol.corners[q[i]];
            tris.push([c(0), c(1), c(2)]);
            tris.push([c(0), c(2), c(3)]);
        }
    }
    let mut out = Vec::with_capacity(84 + 50 * tris.len());
    let mut header = format!(
        "kps {} STL of \"{}\" (mm)",
        env!("CARGO_PKG_VERSION"),
        scene.design.name
    )
    .into_bytes();
    header.resize(80, b' ');
    out.extend_from_slice(&header);
    out.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in &tris {
        let v = |i: usize| nalgebra::Vector3::from(t[i]);
        let n = (v(1) - v(0)).cross(&(v(2) - v(0)));
        let n = if n.norm() > 0.0 { n.normalize() } else { n };
        for c in n.iter().chain(t.iter().flatten()) {
            out.extend_from_slice(&(*c as f32).to_le_bytes());
        }
        out.extend_from_slice(&0u16.to_le_bytes());
    }
    out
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
