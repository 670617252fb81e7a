//! Rod solids through the C ABI: `kps_scene_write_obj_solids` (the OBJ plus each printed rod as
//! a swept rectangle in its material frame) and `kps_scene_write_stl` (fabric and rod solids,
//! binary). Files are parsed back here and checked against geometry computed here: the layout,
//! the rod vertex lists, the per-vertex widths of a `kps::Scene` of the same design (the
//! sampling's width interpolation), and the reported positions.
//!
//! The square frame with widths varying per control point (normal 0.6/0.8, binormal 3/2 mm),
//! so a width taken from the wrong vertex or axis shows.

mod common;
use common::abi::{scene, CScene};
use kps::ffi::*;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::ffi::CString;

fn design() -> kps::Design {
    let mut j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(common::root().join("designs/square-frame.json")).unwrap(),
    )
    .unwrap();
    j["widths"] =
        serde_json::json!({"normal": [0.6, 0.8, 0.6, 0.8], "binormal": [3.0, 2.0, 3.0, 2.0]});
    kps::design::from_json(&j.to_string()).unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("kps_rod_solids_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn cpath(p: &std::path::Path) -> CString {
    CString::new(p.to_str().unwrap()).unwrap()
}

/// Per `rod_<r>_solid` group: the rod and its quads (0-based vertex indices).
type Solids = Vec<(usize, Vec<[usize; 4]>)>;

/// The OBJ's vertices and solids.
fn parse_obj(text: &str) -> (Vec<Vector3<f64>>, Solids) {
    let (mut v, mut solids): (Vec<Vector3<f64>>, Solids) = (Vec::new(), Vec::new());
    let mut group: Option<usize> = None;
    for l in text.lines() {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w.first() {
            Some(&"v") => v.push(Vector3::new(
                w[1].parse().unwrap(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
            )),
            Some(&"g") => {
                group = w[1]
                    .strip_prefix("rod_")
                    .and_then(|r| r.strip_suffix("_solid"))
                    .map(|r| r.parse().unwrap());
                if let Some(r) = group {
                    solids.push((r, Vec::new()));
                }
            }
            Some(&"f") if group.is_some() => {
                assert_eq!(w.len(), 5, "solid faces are quads: {l}");
                let q: Vec<usize> = w[1..]
                    .iter()
                    .map(|i| i.parse::<usize>().unwrap() - 1)
                    .collect();
                solids.last_mut().unwrap().1.push([q[0], q[1], q[2], q[3]]);
            }
            _ => {}
        }
    }
    (v, solids)
}

/// Signed volume enclosed by triangles (divergence theorem), and whether every directed edge
/// appears once with its reverse once (closed, consistently oriented).
fn volume_and_closed(tris: &[[Vector3<f64>; 3]], ids: &[[usize; 3]]) -> (f64, bool) {
    let vol = tris
        .iter()
        .map(|t| t[0].dot(&t[1].cross(&t[2])) / 6.0)
        .sum();
    let mut edges: HashMap<(usize, usize), i32> = HashMap::new();
    for t in ids {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let closed = edges
        .iter()
        .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1));
    (vol, closed)
}

fn quads_to_tris(q: &[[usize; 4]]) -> Vec<[usize; 3]> {
    q.iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect()
}

fn write_solids(s: &CScene, name: &str) -> String {
    let p = tmp(name);
    assert_eq!(
        kps_scene_write_obj_solids(s.0, cpath(&p).as_ptr()),
        KpsStatus::KPS_OK
    );
    std::fs::read_to_string(p).unwrap()
}

/// At the flat layout the material frame is known exactly: d₁ = ẑ × t in the plane (left of the
/// rod's direction), d₂ = ẑ. Each rod vertex's four corners must sit at ±w_b/2 across the
/// centreline (perpendicular to the chord of its neighbours) and ±w_n/2 in z, in the order
/// (+,+), (−,+), (−,−), (+,−); the mesh vertices come first, unchanged.
#[test]
fn flat_rod_solids_have_the_widths_across_and_normal_to_the_fabric() {
    let d = design();
    let s = scene(&d);
    let r = kps::Scene::new(&d).unwrap();
    let (wn, wb) = r.rod_vertex_widths();
    let (v, solids) = parse_obj(&write_solids(&s, "flat.obj"));
    let x = s.positions();
    let nv = x.len();
    for (i, p) in x.iter().enumerate() {
        assert!((v[i] - p).norm() <= 1e-8, "mesh vertex {i} moved");
    }
    assert_eq!(solids.len(), d.rods.len());
    let mut base = nv;
    for (rod, quads) in &solids {
        let vs = s.rod_chain(*rod);
        let n = vs.len();
        for (k, &vk) in vs.iter().enumerate() {
            let (a, b) = (vs[k.saturating_sub(1)], vs[(k + 1).min(n - 1)]);
            let t = (x[b] - x[a]).normalize();
            let d1 = Vector3::z().cross(&t);
            for (j, (s1, s2)) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                .into_iter()
                .enumerate()
            {
                let off = v[base + 4 * k + j] - x[vk];
                assert!(
                    (off.z - s2 * 0.5 * wn[vk]).abs() <= 1e-8,
                    "rod {rod} vertex {k} corner {j}: z {} vs ±{}",
                    off.z,
                    0.5 * wn[vk]
                );
                assert!(
                    (off.dot(&d1) - s1 * 0.5 * wb[vk]).abs() <= 1e-8,
                    "rod {rod} vertex {k} corner {j}: across {} vs ±{}",
                    off.dot(&d1),
                    0.5 * wb[vk]
                );
                assert!(off.dot(&t).abs() <= 1e-8, "corner off the section plane");
            }
        }
        // Open rods: 4 quads per segment and two caps.
        assert_eq!(quads.len(), 4 * (n - 1) + 2);
        base += 4 * n;
    }
    assert_eq!(base, v.len());
}

/// After the solve: every solid is closed and oriented outward (positive volume), the volume
/// its ruled faces enclose is Σ over segments of the mean section area times the segment length
/// (a straight prism's; the rings are perpendicular to the vertex tangent, so a segment turning
/// or twisting by θ deviates by O(θ²): measured 7e-5, bound 1e-3; one diagonal split of the
/// twisted quads alone is off by ±0.5 %, first order in the twist near the junctions), and
/// every corner lies at the section's half-diagonal from its
/// centreline vertex. The STL holds the fabric triangles at the reported positions (f32) and the
/// same solids: same triangle count, unit normals along the corners' cross product, and the
/// same volumes to f32 precision.
#[test]
fn deployed_rod_solids_are_closed_with_the_swept_volume_and_the_stl_matches() {
    let d = design();
    let s = scene(&d);
    s.solve();
    let r = kps::Scene::new(&d).unwrap();
    let (wn, wb) = r.rod_vertex_widths();
    let (v, solids) = parse_obj(&write_solids(&s, "deployed.obj"));
    let x = s.positions();
    let mut base = x.len();
    let mut solid_vols = Vec::new();
    for (rod, quads) in &solids {
        let vs = s.rod_chain(*rod);
        let tris = quads_to_tris(quads);
        let pts: Vec<[Vector3<f64>; 3]> =
            tris.iter().map(|t| [v[t[0]], v[t[1]], v[t[2]]]).collect();
        let (vol, closed) = volume_and_closed(&pts, &tris);
        assert!(
            closed,
            "rod {rod}: the solid is not closed and consistently oriented"
        );
        // A twisted quad's two triangulations differ by a tetrahedron, first order in the
        // twist per segment; the bilinear (ruled) faces enclose their mean.
        let other: Vec<[usize; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[3]], [q[1], q[2], q[3]]])
            .collect();
        let pts2: Vec<[Vector3<f64>; 3]> =
            other.iter().map(|t| [v[t[0]], v[t[1]], v[t[2]]]).collect();
        let ruled = 0.5 * (vol + volume_and_closed(&pts2, &other).0);
        let expect: f64 = vs
            .windows(2)
            .map(|e| {
                let area = |v: usize| wn[v] * wb[v];
                0.5 * (area(e[0]) + area(e[1])) * (x[e[1]] - x[e[0]]).norm()
            })
            .sum();
        let rel = (ruled - expect) / expect;
        eprintln!("rod {rod}: volume {ruled:.4} mm³ (one triangulation {vol:.4}), swept prisms {expect:.4} mm³ ({rel:.2e})");
        assert!(rel.abs() <= 1e-3, "rod {rod}: volume {ruled} vs {expect}");
        for (k, &vk) in vs.iter().enumerate() {
            let half_diag = 0.5 * wn[vk].hypot(wb[vk]);
            for j in 0..4 {
                let dist = (v[base + 4 * k + j] - x[vk]).norm();
                assert!(
                    (dist - half_diag).abs() <= 1e-8,
                    "rod {rod} vertex {k}: {dist}"
                );
            }
        }
        base += 4 * vs.len();
        solid_vols.push(vol);
    }

    let p = tmp("deployed.stl");
    assert_eq!(
        kps_scene_write_stl(s.0, cpath(&p).as_ptr()),
        KpsStatus::KPS_OK
    );
    let b = std::fs::read(p).unwrap();
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
    let ntri = s.info().triangles;
    let nquads: usize = solids.iter().map(|(_, q)| q.len()).sum();
    assert_eq!(n, ntri + 2 * nquads);
    assert_eq!(b.len(), 84 + 50 * n);
    let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
    let tri_at = |i: usize| {
        let o = 84 + 50 * i;
        let c = |k: usize| Vector3::new(f(o + 12 * k), f(o + 12 * k + 4), f(o + 12 * k + 8));
        (c(0), [c(1), c(2), c(3)])
    };
    let tri_ids = s.triangles();
    for (i, t) in tri_ids.iter().enumerate() {
        let (_, c) = tri_at(i);
        for k in 0..3 {
            assert!((c[k] - x[t[k]]).norm() <= 1e-4, "STL fabric triangle {i}");
        }
    }
    let mut next = ntri;
    for ((rod, quads), vol) in solids.iter().zip(&solid_vols) {
        let mut stl_vol = 0.0;
        for _ in 0..2 * quads.len() {
            let (nrm, c) = tri_at(next);
            next += 1;
            let cross = (c[1] - c[0]).cross(&(c[2] - c[0]));
            assert!((nrm.norm() - 1.0).abs() <= 1e-6, "STL normal not unit");
            assert!(
                nrm.dot(&cross.normalize()) >= 1.0 - 1e-3,
                "STL normal not along the corners"
            );
            stl_vol += c[0].dot(&c[1].cross(&c[2])) / 6.0;
        }
        assert!(
            (stl_vol - vol).abs() <= 1e-4 * vol,
            "rod {rod}: STL volume {stl_vol} vs OBJ {vol}"
        );
    }
}
