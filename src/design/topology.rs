//! Rod sampling and network topology: the rod vertex chains with their H rows, the pieces that
//! the mechanics simulates (design rods cut at shared control points and split pins), and the
//! rigid junctions (docs/DESIGN.md §3–4).

use super::spline::{self, Row};
use super::Design;

/// One design rod after sampling: its vertex chain (indices into the rod-vertex list).
/// Closed rods do not repeat their first vertex. Ghost rods in rod-only scenes are empty.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    pub vertices: Vec<usize>,
    pub closed: bool,
    pub ghost: bool,
}

/// Sampled rods: `rows[v]` is the H row of rod vertex v (rest layout position = rows[v]·q).
#[derive(Clone, Debug)]
pub struct Sampling {
    pub chains: Vec<Chain>,
    pub rows: Vec<Row>,
    /// Rod vertex at each control point (None only for control points of skipped ghost rods).
    pub knot_vertex: Vec<Option<usize>>,
    /// Samples per segment, per design rod: fixed while the topology is fixed.
    pub counts: Vec<Vec<usize>>,
}

impl Sampling {
    /// Sample every rod (ghost rods only when `with_ghosts`) with counts from `rod_edge`.
    pub fn new(d: &Design, with_ghosts: bool) -> Sampling {
        let counts = d
            .rods
            .iter()
            .map(|r| {
                spline::samples_for(
                    &d.control_points,
                    &r.points,
                    r.closed,
                    d.resolution.rod_edge,
                )
            })
            .collect();
        Self::with_counts(d, with_ghosts, counts)
    }

    /// Sample with given per-segment counts (same topology as an earlier sampling).
    pub fn with_counts(d: &Design, with_ghosts: bool, counts: Vec<Vec<usize>>) -> Sampling {
        let mut rows = Vec::new();
        let mut knot_vertex = vec![None; d.control_points.len()];
        let mut chains = Vec::with_capacity(d.rods.len());
        for (r, rod) in d.rods.iter().enumerate() {
            let mut vertices = Vec::new();
            if rod.ghost && !with_ghosts {
                chains.push(Chain {
                    vertices,
                    closed: rod.closed,
                    ghost: true,
                });
                continue;
            }
            let all = spline::rod_rows(&rod.points, rod.closed, &counts[r]);
            let mut k = 0; // segment of the current sample
            let mut s = 0; // sample within segment
            for row in all {
                let knot = if s == 0 {
                    Some(rod.points[k.min(rod.points.len() - 1)])
                } else {
                    None
                };
                let v = match knot {
                    Some(c) => *knot_vertex[c].get_or_insert_with(|| {
                        rows.push(row.clone());
                        rows.len() - 1
                    }),
                    None => {
                        rows.push(row);
                        rows.len() - 1
                    }
                };
                vertices.push(v);
                s += 1;
                if k < counts[r].len() && s == counts[r][k] {
                    s = 0;
                    k += 1;
                }
            }
            chains.push(Chain {
                vertices,
                closed: rod.closed,
                ghost: rod.ghost,
            });
        }
        Sampling {
            chains,
            rows,
            knot_vertex,
            counts,
        }
    }

    /// Rest layout positions of all rod vertices, r̄ = H q.
    pub fn positions(&self, q: &[[f64; 2]]) -> Vec<[f64; 2]> {
        self.rows.iter().map(|r| r.eval2(q)).collect()
    }
}

/// Which end of a piece meets a junction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    First,
    Last,
}

/// A simulated rod piece: a sub-chain of one design rod between cut points.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// Design-file index of the rod it comes from.
    pub rod: usize,
    /// Vertex chain (≥ 2 vertices); closed pieces do not repeat the first vertex.
    pub vertices: Vec<usize>,
    pub closed: bool,
}

/// A rigid junction: ≥ 2 piece ends meeting at a control point that is not a split pin.
#[derive(Clone, Debug, PartialEq)]
pub struct Junction {
    pub control_point: usize,
    pub vertex: usize,
    pub ends: Vec<(usize, End)>,
}

/// The simulated rod network.
#[derive(Clone, Debug, PartialEq)]
pub struct Network {
    pub pieces: Vec<Piece>,
    pub junctions: Vec<Junction>,
    /// Split pins: control points whose incident pieces share the vertex only.
    pub pins: Vec<usize>,
}

/// Cut the non-ghost chains at shared control points and split pins, and derive junctions.
/// A control point is a cut point when it occurs more than once among the simulated rods
/// (ends and interior points alike) or is listed in `splits`.
pub fn network(d: &Design, s: &Sampling) -> Network {
    let q = d.control_points.len();
    let mut occ = vec![0usize; q];
    for rod in d.rods.iter().filter(|r| !r.ghost) {
        for &c in &rod.points {
            occ[c] += 1;
        }
    }
    let mut is_split = vec![false; q];
    for &c in &d.splits {
        is_split[c] = true;
    }
    let cut_vertex: Vec<Option<usize>> = (0..q)
        .map(|c| {
            if occ[c] >= 2 || is_split[c] {
                s.knot_vertex[c]
            } else {
                None
            }
        })
        .collect();
    let mut vertex_cut = std::collections::BTreeMap::new();
    for (c, v) in cut_vertex.iter().enumerate() {
        if let Some(v) = v {
            vertex_cut.insert(*v, c);
        }
    }
    let mut pieces = Vec::new();
    for (r, ch) in s.chains.iter().enumerate() {
        if ch.ghost || ch.vertices.is_empty() {
            continue;
        }
        let vs = &ch.vertices;
        let cuts: Vec<usize> = (0..vs.len())
            .filter(|&i| vertex_cut.contains_key(&vs[i]))
            .collect();
        if ch.closed {
            if cuts.is_empty() {
                pieces.push(Piece {
                    rod: r,
                    vertices: vs.clone(),
                    closed: true,
                });
                continue;
            }
            // Walk once around starting at the first cut.
            let n = vs.len();
            for (k, &a) in cuts.iter().enumerate() {
                let b = if k + 1 < cuts.len() {
                    cuts[k + 1]
                } else {
                    cuts[0] + n
                };
                let piece: Vec<usize> = (a..=b).map(|i| vs[i % n]).collect();
                pieces.push(Piece {
                    rod: r,
                    vertices: piece,
                    closed: false,
                });
            }
        } else {
            let mut bounds = vec![0];
            bounds.extend(
                cuts.iter()
                    .copied()
                    .filter(|&i| i != 0 && i != vs.len() - 1),
            );
            bounds.push(vs.len() - 1);
            for w in bounds.windows(2) {
                pieces.push(Piece {
                    rod: r,
                    vertices: vs[w[0]..=w[1]].to_vec(),
                    closed: false,
                });
            }
        }
    }
    let mut junctions: Vec<Junction> = Vec::new();
    let mut pins = Vec::new();
    for c in 0..q {
        let Some(v) = cut_vertex[c] else { continue };
        if is_split[c] {
            pins.push(c);
            continue;
        }
        let mut ends = Vec::new();
        for (p, piece) in pieces.iter().enumerate() {
            if piece.closed {
                continue;
            }
            if piece.vertices[0] == v {
                ends.push((p, End::First));
            }
            if *piece.vertices.last().unwrap() == v {
                ends.push((p, End::Last));
            }
        }
        if ends.len() >= 2 {
            junctions.push(Junction {
                control_point: c,
                vertex: v,
                ends,
            });
        }
    }
    Network {
        pieces,
        junctions,
        pins,
    }
}
