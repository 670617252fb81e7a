//! Per-vertex design-guidance fields (docs/DESIGN.md §5 PLY, paper §5.1): the fabric's minimum
//! principal stretch (below 1 the fabric sags or wrinkles) and the rods' axial strain
//! (negative = compression; compressed rods are removal candidates).

use crate::model::fabric_stvk as stvk;
use crate::model::system::{Fabric, Model};
use nalgebra::Vector3;

fn v(x: &[[f64; 3]], i: usize) -> Vector3<f64> {
    Vector3::new(x[i][0], x[i][1], x[i][2])
}

/// Minimum principal stretch per vertex (area-weighted mean over incident triangles, relative
/// to the fabric rest = layout / s); NaN at vertices without fabric or with a tension film.
pub fn fabric_min_stretch(m: &Model, x: &[[f64; 3]]) -> Vec<f64> {
    vertex_average(m, x, |t| t.1)
}

/// Maximum principal stretch per vertex (area-weighted like `fabric_min_stretch`).
pub fn fabric_max_stretch(m: &Model, x: &[[f64; 3]]) -> Vec<f64> {
    vertex_average(m, x, |t| t.0)
}

/// Rest-area-weighted mean over each vertex's triangles of `pick(λ_max, λ_min, area)`.
fn vertex_average(m: &Model, x: &[[f64; 3]], pick: impl Fn(&(f64, f64, f64)) -> f64) -> Vec<f64> {
    let mut acc = vec![0.0; m.n_vertices];
    let mut w = vec![0.0; m.n_vertices];
    if let Fabric::Stvk { csts, .. } = &m.fabric {
        for (c, t) in csts.iter().zip(triangle_stretches(m, x)) {
            for &i in &c.v {
                acc[i] += t.2 * pick(&t);
                w[i] += t.2;
            }
        }
    }
    acc.iter()
        .zip(&w)
        .map(|(a, b)| if *b > 0.0 { a / b } else { f64::NAN })
        .collect()
}

/// Per fabric triangle (mesh order): (λ_max, λ_min, rest area); empty without a StVK fabric.
pub fn triangle_stretches(m: &Model, x: &[[f64; 3]]) -> Vec<(f64, f64, f64)> {
    match &m.fabric {
        Fabric::Stvk { csts, .. } => csts
            .iter()
            .map(|c| {
                let (a, b) =
                    stvk::principal_stretches(&v(x, c.v[0]), &v(x, c.v[1]), &v(x, c.v[2]), &c.rest);
                (a, b, c.rest.area)
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// Rod axial strain ℓ/ℓ̄ − 1 per vertex (mean over incident simulated rod edges); 0 off rods.
pub fn rod_axial_strain(m: &Model, x: &[[f64; 3]]) -> Vec<f64> {
    let mut acc = vec![0.0; m.n_vertices];
    let mut n = vec![0usize; m.n_vertices];
    for s in &m.stretch {
        let l = (v(x, s.v[1]) - v(x, s.v[0])).norm();
        let e = l / s.p.rest_len - 1.0;
        for &i in &s.v {
            acc[i] += e;
            n[i] += 1;
        }
    }
    acc.iter()
        .zip(&n)
        .map(|(a, k)| if *k > 0 { a / *k as f64 } else { 0.0 })
        .collect()
}

/// Axial strain ℓ/ℓ̄ − 1 of one design rod's edges (rest ℓ̄ = the layout chord, as the
/// stretch term uses; docs/DESIGN.md §4): the per-rod guidance of paper §5.1.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RodStrain {
    /// Most compressive (lowest) edge strain.
    pub min: f64,
    /// Length-weighted mean strain (= relative change of the rod's length).
    pub mean: f64,
    /// Highest edge strain.
    pub max: f64,
    /// Vertex (mesh index) at the middle of the most compressed edge's first end.
    pub min_vertex: usize,
}

/// Per-rod strain summary (None for ghost rods, which carry no rod mechanics).
pub fn rod_strains(scene: &crate::scene::Scene) -> Vec<Option<RodStrain>> {
    let (l, x) = (&scene.layout, &scene.positions);
    scene
        .design
        .rods
        .iter()
        .enumerate()
        .map(|(r, rod)| {
            if rod.ghost {
                return None;
            }
            let vs = scene.rod_vertices(r)?;
            let n = vs.len();
            let m = if rod.closed { n } else { n.saturating_sub(1) };
            let mut s = RodStrain {
                min: f64::INFINITY,
                max: f64::NEG_INFINITY,
                ..Default::default()
            };
            let (mut len, mut rest) = (0.0, 0.0);
            for k in 0..m {
                let (a, b) = (vs[k], vs[(k + 1) % n]);
                let lr = (l[b][0] - l[a][0]).hypot(l[b][1] - l[a][1]);
                let ld = (v(x, b) - v(x, a)).norm();
                let e = ld / lr - 1.0;
                if e < s.min {
                    s.min = e;
                    s.min_vertex = a;
                }
                s.max = s.max.max(e);
                len += ld;
                rest += lr;
            }
            // Length-weighted mean of the edge strains; clamped against round-off so that
            // min ≤ mean ≤ max holds exactly.
            s.mean = (len / rest - 1.0).clamp(s.min, s.max);
            Some(s)
        })
        .collect()
}
