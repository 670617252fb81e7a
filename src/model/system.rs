//! The assembled mechanical system of a scene (docs/DESIGN.md §5): DOF layout, every energy term
//! of the scene (and only those), the time-parallel frame state, and evaluation of energy,
//! gradient and sparse Hessian at a base point, plus the trial energy E_k for line searches.
//!
//! DOFs z = (x_0 … x_{V−1} ∈ R³, one twist θ per simulated rod edge, one incremental rotation
//! vector ω ∈ R³ per rigid junction). ω is re-centred to 0 at every accepted iterate.

use super::fabric_hinge::{self as hinge, HingeRest};
use super::fabric_stvk::{self as stvk, CstRest, PlaneStress};
use super::junction::{self, Attachment, AttachmentState, V10};
use super::materials::Section;
use super::rod_bend_twist::{self as bt, StencilFrames, StencilRest, V11};
use super::rod_stretch::StretchParams;
use super::terms::{Group, Term, Visitor};
use crate::design::topology::{End, Network};
use crate::design::{Design, FabricMaterial, StvkYoung};
use crate::error::{Error, Result};
use crate::linalg::sparse::{Assembler, PartBuffers, ScatterLists};
use nalgebra::{Vector2, Vector3};

#[derive(Clone, Debug)]
pub struct StretchEl {
    pub v: [usize; 2],
    pub p: StretchParams,
}

#[derive(Clone, Debug)]
pub struct StencilEl {
    pub v: [usize; 3],
    pub e: [usize; 2],
    pub rest: StencilRest,
}

#[derive(Clone, Debug)]
pub struct AttachEl {
    pub junction: usize,
    /// Real end edge x_b − x_a and its twist DOF.
    pub xa: usize,
    pub xb: usize,
    pub edge: usize,
    pub att: Attachment,
}

#[derive(Clone, Debug)]
pub struct CstEl {
    pub v: [usize; 3],
    pub rest: CstRest,
}

#[derive(Clone, Debug)]
pub struct HingeEl {
    pub v: [usize; 4],
    pub rest: HingeRest,
}

/// Which fabric model the scene has.
#[derive(Clone, Debug)]
pub enum Fabric {
    None,
    Stvk {
        mat: PlaneStress,
        thickness: f64,
        csts: Vec<CstEl>,
    },
    /// σ·area plus a weak tangential regularization: in-plane motion of film vertices is an
    /// exact null space of σ·area (and the discrete area even rewards collapsing triangles),
    /// so each film triangle also carries an isotropic StVK membrane (ν = 0, rest = layout) of
    /// stiffness E·t = `TENSION_REGULARIZATION`·σ = ε·σ. Measured on the catenoid (area is
    /// stationary, so its error is second order): ε = 1e-2 → 1e-3 changes the area by 6.4e-6
    /// relative; ε = 1e-4 no longer converges in 500 steps.
    Tension {
        sigma: f64,
        films: Vec<CstEl>,
        reg: PlaneStress,
    },
}

/// Stiffness ε of the tension film's tangential regularization relative to σ (see `Fabric`).
/// Why 3e-3: the StVK term resists a collapsing triangle only by ≈ ε·σ/8 per area, so at
/// 1e-3 the catenoid with a control point moved by 0.5–1.5 % of its diameter pulled a film
/// vertex onto a ring vertex (two triangles at |n|/Σ|e|² = 3e-13); the area's cone there made
/// the Newton direction an ascent direction and 2 of 6 such solves stalled for 400
/// iterations. At 3e-3 all 8 of ±0.1–3 % converge in 7–12 iterations (the default catenoid
/// in 7 instead of 14), and the catenary's largest radial error grows from 0.0175 to
/// 0.0239 mm (the discretization's is ≈ 0.014; tests/equilibrium.rs allows 0.03); at 1e-2
/// it is 0.031 mm.
pub const TENSION_REGULARIZATION: f64 = 3e-3;

/// Fabric elements (CSTs + hinges) from which the Hessian assembly runs in two parts, in
/// parallel (below, thread start-up and the second buffers cost more than they save).
const PARALLEL_MIN_ELEMENTS: usize = 4000;

/// Threads of the parallel element evaluation: the available cores, capped at 8;
/// `KPS_ASSEMBLY_THREADS` overrides (1 = serial).
fn assembly_threads() -> usize {
    static N: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *N.get_or_init(|| {
        std::env::var("KPS_ASSEMBLY_THREADS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .clamp(1, 8)
    })
}

/// Owner nodes of the DOF layout, as (first DOF, DOF count): V vertices (3 positions), E rod
/// edges (1 twist), J junctions (3 rotation-vector components), in DOF order.
pub fn dof_owner_nodes(
    n_vertices: usize,
    n_edges: usize,
    n_junctions: usize,
) -> Vec<(usize, usize)> {
    let mut o = Vec::with_capacity(n_vertices + n_edges + n_junctions);
    o.extend((0..n_vertices).map(|v| (3 * v, 3)));
    o.extend((0..n_edges).map(|e| (3 * n_vertices + e, 1)));
    o.extend((0..n_junctions).map(|j| (3 * n_vertices + n_edges + 3 * j, 3)));
    o
}

/// The time-parallel state at a base point (sheet §1.6): DOF values plus rod frames.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub z: Vec<f64>,
    /// Reference director a1 per rod edge.
    pub a1: Vec<Vector3<f64>>,
    /// Unwrapped reference twist per stencil.
    pub m_ref: Vec<f64>,
    /// Per attachment: junction rotation, end-edge director, unwrapped reference twist.
    pub att: Vec<AttachmentState>,
}

pub struct Model {
    pub n_vertices: usize,
    pub n_edges: usize,
    pub n_junctions: usize,
    pub stretch: Vec<StretchEl>,
    pub stencils: Vec<StencilEl>,
    pub attachments: Vec<AttachEl>,
    pub fabric: Fabric,
    pub hinges: Vec<HingeEl>,
    pub hinge_k: f64,
    /// Edge endpoints (for frame transport), per rod edge.
    pub edge_v: Vec<[usize; 2]>,
    /// Lumped length/area weight per vertex (for the `initial: up` sign rule).
    pub vertex_weight: Vec<f64>,
    /// Connected components of vertices (rods and fabric), per vertex.
    pub component: Vec<usize>,
    pub n_components: usize,
}

fn v3(z: &[f64], v: usize) -> Vector3<f64> {
    Vector3::new(z[3 * v], z[3 * v + 1], z[3 * v + 2])
}

impl Model {
    pub fn pos(&self, v: usize) -> usize {
        3 * v
    }
    pub fn twist(&self, e: usize) -> usize {
        3 * self.n_vertices + e
    }
    pub fn omega(&self, j: usize) -> usize {
        3 * self.n_vertices + self.n_edges + 3 * j
    }
    pub fn n_dofs(&self) -> usize {
        3 * self.n_vertices + self.n_edges + 3 * self.n_junctions
    }

    /// The node owning each DOF — vertex v (its 3 positions), then edge e (its twist), then
    /// junction j (its rotation vector) — and the node count: the graph the fill-reducing
    /// ordering works on (a third of the DOFs, with far fewer adjacencies).
    pub fn dof_nodes(&self) -> (usize, Vec<usize>) {
        let owners = dof_owner_nodes(self.n_vertices, self.n_edges, self.n_junctions);
        let mut node = Vec::with_capacity(self.n_dofs());
        for (o, &(_, n)) in owners.iter().enumerate() {
            node.extend(std::iter::repeat_n(o, n));
        }
        (owners.len(), node)
    }

    /// Build every term the scene has. `layout`: rest layout of all vertices (rods at their
    /// printed length; the fabric rest is layout / s); `wn`, `wb`: rod-vertex widths.
    pub fn new(
        d: &Design,
        net: &Network,
        layout: &[[f64; 2]],
        triangles: &[[usize; 3]],
        wn: &[f64],
        wb: &[f64],
    ) -> Result<Model> {
        let nv = layout.len();
        let l2 = |v: usize| Vector2::new(layout[v][0], layout[v][1]);
        let (ey, nu) = (d.rod_material.young, d.rod_material.poisson);
        let mut stretch_els = Vec::new();
        let mut stencils = Vec::new();
        let mut edge_v = Vec::new();
        let mut edge_sec = Vec::new();
        let mut vertex_weight = vec![0.0; nv];
        // Per piece: its edge ids, to attach junctions.
        let mut piece_edges: Vec<Vec<usize>> = Vec::with_capacity(net.pieces.len());
        for piece in &net.pieces {
            let vs = &piece.vertices;
            let n = vs.len();
            let m = if piece.closed { n } else { n - 1 };
            let mut ids = Vec::with_capacity(m);
            for k in 0..m {
                let (a, b) = (vs[k], vs[(k + 1) % n]);
                let sec = Section::new(ey, nu, 0.5 * (wn[a] + wn[b]), 0.5 * (wb[a] + wb[b]));
                let len = (l2(b) - l2(a)).norm();
                if len <= 0.0 {
                    return Err(Error::invalid_design(format!(
                        "rods[{}]: zero-length rod edge",
                        piece.rod
                    )));
                }
                stretch_els.push(StretchEl {
                    v: [a, b],
                    p: StretchParams {
                        ks: sec.ea,
                        rest_len: len,
                    },
                });
                vertex_weight[a] += 0.5 * len;
                vertex_weight[b] += 0.5 * len;
                ids.push(edge_v.len());
                edge_v.push([a, b]);
                edge_sec.push(sec);
            }
            let inner: Vec<usize> = if piece.closed {
                (0..n).collect()
            } else {
                (1..n - 1).collect()
            };
            for k in inner {
                let (kp, kn) = ((k + n - 1) % n, (k + 1) % n);
                let (e0, e1) = (ids[(k + m - 1) % m], ids[k % m]);
                let (s0, s1) = (edge_sec[e0], edge_sec[e1]);
                let rest = bt::rest_from_layout(
                    &l2(vs[kp]),
                    &l2(vs[k]),
                    &l2(vs[kn]),
                    [s0.bend, s1.bend],
                    0.5 * (s0.gj + s1.gj),
                );
                stencils.push(StencilEl {
                    v: [vs[kp], vs[k], vs[kn]],
                    e: [e0, e1],
                    rest,
                });
            }
            piece_edges.push(ids);
        }
        let mut attachments = Vec::new();
        for (j, junc) in net.junctions.iter().enumerate() {
            for &(p, end) in &junc.ends {
                let vs = &net.pieces[p].vertices;
                let n = vs.len();
                let (xa, xb, edge, first) = match end {
                    End::First => (vs[0], vs[1], piece_edges[p][0], true),
                    End::Last => (vs[n - 2], vs[n - 1], *piece_edges[p].last().unwrap(), false),
                };
                let sec = edge_sec[edge];
                let att = Attachment::from_rest_edge(
                    &(l2(xb) - l2(xa)),
                    first,
                    [sec.bend, sec.bend],
                    sec.gj,
                );
                attachments.push(AttachEl {
                    junction: j,
                    xa,
                    xb,
                    edge,
                    att,
                });
            }
        }

        let mut fabric = Fabric::None;
        let mut hinges = Vec::new();
        let mut hinge_k = 0.0;
        if let Some(m) = &d.membrane {
            let s = m.stretch;
            let r = |v: usize| l2(v) / s;
            for t in triangles {
                let a = 0.5 * (r(t[1]) - r(t[0])).perp(&(r(t[2]) - r(t[0])));
                for &v in t {
                    vertex_weight[v] += a / 3.0;
                }
            }
            match &m.material {
                FabricMaterial::Stvk {
                    young,
                    poisson,
                    shear,
                    direction,
                } => {
                    let mat = match young {
                        StvkYoung::Isotropic(e) => PlaneStress::isotropic(*e, *poisson),
                        StvkYoung::Orthotropic([e1, e2]) => PlaneStress::orthotropic(
                            *e1,
                            *e2,
                            *poisson,
                            shear.unwrap_or(0.0),
                            direction.unwrap_or(0.0).to_radians(),
                        ),
                    }
                    .map_err(|e| Error::invalid_design(format!("membrane.material: {e}")))?;
                    let csts = triangles
                        .iter()
                        .map(|t| CstEl {
                            v: *t,
                            rest: stvk::rest(&r(t[0]), &r(t[1]), &r(t[2])),
                        })
                        .collect();
                    fabric = Fabric::Stvk {
                        mat,
                        thickness: m.thickness,
                        csts,
                    };
                    if m.bending > 0.0 {
                        let (e_eff, nu_eff) = match young {
                            StvkYoung::Isotropic(e) => (*e, *poisson),
                            // Orthotropic: the geometric mean √(D11 D22) of the two plate
                            // stiffnesses E_i t³/(12(1 − ν12 ν21)), i.e. E = √(E1 E2) and
                            // ν = √(ν12 ν21) (ν21 = ν12 E2/E1). Both are invariant under a
                            // respelling with the axes swapped (E1 ↔ E2, ν12 → ν21, direction
                            // + 90°), which is the same material; ν12 alone is not.
                            StvkYoung::Orthotropic([e1, e2]) => {
                                ((e1 * e2).sqrt(), poisson.abs() * (e2 / e1).sqrt())
                            }
                        };
                        hinge_k = m.bending
                            * hinge::plate_bending_stiffness(e_eff, nu_eff.min(0.99), m.thickness);
                    }
                }
                FabricMaterial::Tension { tension } => {
                    let l = |v: usize| Vector2::new(layout[v][0], layout[v][1]);
                    fabric = Fabric::Tension {
                        sigma: *tension,
                        films: triangles
                            .iter()
                            .map(|t| CstEl {
                                v: *t,
                                rest: stvk::rest(&l(t[0]), &l(t[1]), &l(t[2])),
                            })
                            .collect(),
                        reg: PlaneStress::isotropic(TENSION_REGULARIZATION * tension, 0.0)
                            .map_err(|e| {
                                Error::invalid_design(format!("membrane.material.tension: {e}"))
                            })?,
                    };
                    if m.bending > 0.0 {
                        hinge_k = 0.0; // a soap film has no bending stiffness
                    }
                }
            }
            if hinge_k > 0.0 {
                // Interior edges: directed edge a→b in one CCW triangle, b→a in the other.
                let mut dir: Vec<((usize, usize), usize)> = Vec::with_capacity(3 * triangles.len());
                for t in triangles {
                    for k in 0..3 {
                        dir.push(((t[k], t[(k + 1) % 3]), t[(k + 2) % 3]));
                    }
                }
                dir.sort_unstable();
                for &((a, b), c) in &dir {
                    if a < b {
                        if let Ok(i) = dir.binary_search_by(|e| e.0.cmp(&(b, a))) {
                            let d3 = dir[i].1;
                            hinges.push(HingeEl {
                                v: [a, b, c, d3],
                                rest: hinge::rest(&r(a), &r(b), &r(c), &r(d3)),
                            });
                        }
                    }
                }
            }
        }
        // Connected components over rod edges and triangles (union-find).
        let mut parent: Vec<usize> = (0..nv).collect();
        fn root(p: &mut [usize], mut v: usize) -> usize {
            while p[v] != v {
                p[v] = p[p[v]];
                v = p[v];
            }
            v
        }
        let unite = |p: &mut Vec<usize>, a: usize, b: usize| {
            let (ra, rb) = (root(p, a), root(p, b));
            if ra != rb {
                p[ra.max(rb)] = ra.min(rb);
            }
        };
        for e in &edge_v {
            unite(&mut parent, e[0], e[1]);
        }
        for t in triangles {
            unite(&mut parent, t[0], t[1]);
            unite(&mut parent, t[0], t[2]);
        }
        let mut comp_id = vec![usize::MAX; nv];
        let mut component = vec![0; nv];
        let mut n_components = 0;
        for v in 0..nv {
            let r = root(&mut parent, v);
            if comp_id[r] == usize::MAX {
                comp_id[r] = n_components;
                n_components += 1;
            }
            component[v] = comp_id[r];
        }
        Ok(Model {
            n_vertices: nv,
            n_edges: edge_v.len(),
            n_junctions: net.junctions.len(),
            stretch: stretch_els,
            stencils,
            attachments,
            fabric,
            hinges,
            hinge_k,
            edge_v,
            vertex_weight,
            component,
            n_components,
        })
    }

    /// The rest-state frames for positions `x` (flat layout, θ = 0): a1 = ẑ × t̄, m_ref = 0,
    /// junction rotations identity.
    pub fn initial_state(&self, x: &[[f64; 3]]) -> State {
        let mut z = vec![0.0; self.n_dofs()];
        for (v, p) in x.iter().enumerate() {
            z[3 * v..3 * v + 3].copy_from_slice(p);
        }
        let a1 = self
            .edge_v
            .iter()
            .map(|&[a, b]| {
                let t = (v3(&z, b) - v3(&z, a)).normalize();
                // ẑ × t for planar edges; for an already non-planar start, any unit vector ⟂ t.
                let c = Vector3::z().cross(&t);
                if c.norm() > 1e-8 {
                    c.normalize()
                } else {
                    t.cross(&Vector3::x()).normalize()
                }
            })
            .collect::<Vec<_>>();
        let mut st = State {
            z,
            a1,
            m_ref: vec![0.0; self.stencils.len()],
            att: Vec::new(),
        };
        // m_ref from 0 by unwrapping (0 for a planar start).
        for (i, s) in self.stencils.iter().enumerate() {
            let q = self.stencil_q(&st.z, s);
            let (e0, e1) = bt::edges(&q);
            let (t0, t1) = (e0.normalize(), e1.normalize());
            st.m_ref[i] = super::frames::unwrap_reference_twist(
                0.0,
                &t0,
                &st.a1[s.e[0]],
                &t1,
                &st.a1[s.e[1]],
            );
        }
        st.att = self
            .attachments
            .iter()
            .map(|a| {
                let y = self.attach_y(&st.z, a);
                AttachmentState::new(&a.att, nalgebra::Matrix3::identity(), st.a1[a.edge], &y)
            })
            .collect();
        st
    }

    pub fn stencil_q(&self, z: &[f64], s: &StencilEl) -> V11 {
        let mut q = V11::zeros();
        q.fixed_rows_mut::<3>(0).copy_from(&v3(z, s.v[0]));
        q[3] = z[self.twist(s.e[0])];
        q.fixed_rows_mut::<3>(4).copy_from(&v3(z, s.v[1]));
        q[7] = z[self.twist(s.e[1])];
        q.fixed_rows_mut::<3>(8).copy_from(&v3(z, s.v[2]));
        q
    }
    pub fn stencil_dofs(&self, s: &StencilEl) -> [usize; 11] {
        let (a, b, c) = (3 * s.v[0], 3 * s.v[1], 3 * s.v[2]);
        [
            a,
            a + 1,
            a + 2,
            self.twist(s.e[0]),
            b,
            b + 1,
            b + 2,
            self.twist(s.e[1]),
            c,
            c + 1,
            c + 2,
        ]
    }
    pub fn attach_y(&self, z: &[f64], a: &AttachEl) -> V10 {
        let mut y = V10::zeros();
        let o = self.omega(a.junction);
        y[0] = z[o];
        y[1] = z[o + 1];
        y[2] = z[o + 2];
        y.fixed_rows_mut::<3>(3).copy_from(&v3(z, a.xa));
        y[6] = z[self.twist(a.edge)];
        y.fixed_rows_mut::<3>(7).copy_from(&v3(z, a.xb));
        y
    }
    pub fn attach_dofs(&self, a: &AttachEl) -> [usize; 10] {
        let (o, xa, xb) = (self.omega(a.junction), 3 * a.xa, 3 * a.xb);
        [
            o,
            o + 1,
            o + 2,
            xa,
            xa + 1,
            xa + 2,
            self.twist(a.edge),
            xb,
            xb + 1,
            xb + 2,
        ]
    }
    pub fn stencil_frames(&self, st: &State, i: usize) -> StencilFrames {
        let s = &self.stencils[i];
        StencilFrames {
            a1: [st.a1[s.e[0]], st.a1[s.e[1]]],
            m_ref: st.m_ref[i],
        }
    }

    /// Global DOF lists of all elements, in the order `assemble` visits them.
    pub fn element_dofs(&self) -> Vec<Vec<usize>> {
        struct Lists(Vec<Vec<usize>>);
        impl Visitor for Lists {
            fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
                self.0.extend((0..t.len()).map(|i| t.dofs(i).to_vec()));
            }
        }
        let mut out = Lists(Vec::new());
        self.visit_terms(&mut out);
        out.0
    }

    /// Whether the projected Newton step suits this model (`NewtonSettings::projected_step_mu`):
    /// not for soap films, whose area energy is indefinite by nature.
    pub fn suits_psd_projection(&self) -> bool {
        !matches!(self.fabric, Fabric::Tension { .. })
    }

    /// Energy at a trial point z, with rod frames transported from the base `st` (E_k of the
    /// DER sheet §1.6: the function a line search must use). Non-finite for invalid states.
    /// The rod terms and the fabric terms are summed apart, each in element order.
    pub fn energy_trial(&self, st: &State, z: &[f64]) -> f64 {
        struct Trial<'a> {
            st: &'a State,
            z: &'a [f64],
            sums: [f64; 2],
        }
        impl Visitor for Trial<'_> {
            fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
                // (a local running sum: kept in a register, the same additions in order)
                let (st, z) = (self.st, self.z);
                let k = (T::GROUP == Group::Fabric) as usize;
                let mut sum = self.sums[k];
                for i in 0..t.len() {
                    sum += t.energy_trial(i, st, z);
                }
                self.sums[k] = sum;
            }
        }
        let mut v = Trial {
            st,
            z,
            sums: [0.0; 2],
        };
        self.visit_terms(&mut v);
        v.sums[0] + v.sums[1]
    }

    /// Energy by term at `st`: [rod stretch, rod bending and twist, junctions, fabric
    /// (membrane or film), fabric hinges] (N·mm), for diagnostics.
    pub fn energy_terms(&self, st: &State) -> [f64; 5] {
        struct Terms<'a> {
            st: &'a State,
            /// Per term visited, and the running fabric sum (membrane or film, then hinges).
            each: Vec<f64>,
            fabric: f64,
        }
        impl Visitor for Terms<'_> {
            fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
                let mut sum = 0.0;
                for i in 0..t.len() {
                    let e = t.energy(i, self.st);
                    sum += e;
                    if T::GROUP == Group::Fabric {
                        self.fabric += e;
                    }
                }
                self.each.push(sum);
            }
        }
        let mut v = Terms {
            st,
            each: Vec::new(),
            fabric: 0.0,
        };
        self.visit_terms(&mut v);
        let hinges = *v.each.last().expect("the hinges are visited last");
        [v.each[0], v.each[1], v.each[2], v.fabric - hinges, hinges]
    }

    /// Fabric part of `assemble` for a large StVK fabric (elements numbered from `el`):
    /// energy returned, gradient and |gradient| added to `g`, `gabs`, Hessian to `asm`. Part A
    /// (the first half of each fabric term's elements) goes straight into the outputs, part B
    /// into the assembler's second buffers, added at the end; with `threads` > 1 the two parts
    /// run concurrently. Why not evaluate in parallel and scatter serially: the per-element
    /// results (≈ 50 MB at Car size) went through memory twice and the scatter, a third of the
    /// assembly, stayed serial.
    fn fabric_two_part(
        &self,
        st: &State,
        el: usize,
        g: &mut [f64],
        gabs: &mut [f64],
        asm: &mut Assembler,
        threads: usize,
    ) -> f64 {
        let (lists, vals, part) = asm.two_part(g.len());
        let lists = &lists;
        let run = |second: bool, vals: &mut [f64], g: &mut [f64], gabs: &mut [f64]| -> f64 {
            let mut v = HalfAssembly {
                st,
                second,
                el,
                lists,
                vals,
                g,
                gabs,
                psd_buf: Vec::new(),
                energy: 0.0,
            };
            self.visit_fabric_terms(&mut v);
            v.energy
        };
        let PartBuffers {
            vals: pv,
            g: pg,
            gabs: pa,
        } = part;
        let (ea, eb) = if threads > 1 {
            std::thread::scope(|sc| {
                let second = sc.spawn(|| run(true, pv, pg, pa));
                let ea = run(false, vals, g, gabs);
                match second.join() {
                    Ok(eb) => (ea, eb),
                    Err(panic) => std::panic::resume_unwind(panic),
                }
            })
        } else {
            let ea = run(false, vals, g, gabs);
            (ea, run(true, pv, pg, pa))
        };
        for (v, p) in vals.iter_mut().zip(pv.iter()) {
            *v += p;
        }
        for (v, p) in g.iter_mut().zip(pg.iter()) {
            *v += p;
        }
        for (v, p) in gabs.iter_mut().zip(pa.iter()) {
            *v += p;
        }
        ea + eb
    }

    /// Energy, gradient (into `g`), per-DOF sum of element force magnitudes (into `gabs`, for
    /// the dimensionless residual) and, if given, the Hessian (into `asm`), at the base point.
    pub fn assemble(
        &self,
        st: &State,
        g: &mut [f64],
        gabs: &mut [f64],
        asm: Option<&mut Assembler>,
    ) -> f64 {
        self.assemble_with_threads(st, g, gabs, asm, assembly_threads())
    }

    /// `assemble` with an explicit thread count for the fabric elements (1 = one thread); the
    /// result does not depend on it (tested bit for bit). 0 = the element-order serial loops
    /// of small meshes also for a large one (the reference the two-part assembly is tested
    /// against).
    pub fn assemble_with_threads(
        &self,
        st: &State,
        g: &mut [f64],
        gabs: &mut [f64],
        mut asm: Option<&mut Assembler>,
        threads: usize,
    ) -> f64 {
        g.iter_mut().for_each(|v| *v = 0.0);
        gabs.iter_mut().for_each(|v| *v = 0.0);
        if let Some(a) = asm.as_deref_mut() {
            a.zero();
        }
        let scratch = asm
            .as_deref_mut()
            .map(|a| std::mem::take(&mut a.stencil_scratch))
            .unwrap_or_default();
        let mut v = Assembly {
            st,
            g,
            gabs,
            asm,
            threads,
            el: 0,
            energy: 0.0,
            scratch,
        };
        self.visit_rod_terms(&mut v);
        let Assembly {
            g,
            gabs,
            asm,
            el,
            energy,
            scratch,
            ..
        } = v;
        let mut asm = asm;
        if let Some(a) = asm.as_deref_mut() {
            a.stencil_scratch = scratch;
        }
        // Large StVK fabrics with a Hessian: two fixed halves of each fabric term, each
        // evaluated and scattered by one thread (the second into its own buffers, added at the
        // end), so the result does not depend on the thread count.
        if let (Some(a), Fabric::Stvk { csts, .. }) = (asm.as_deref_mut(), &self.fabric) {
            if threads > 0 && csts.len() + self.hinges.len() >= PARALLEL_MIN_ELEMENTS {
                return energy + self.fabric_two_part(st, el, g, gabs, a, threads);
            }
        }
        let mut v = Assembly {
            st,
            g,
            gabs,
            asm,
            threads,
            el,
            energy,
            scratch: Vec::new(),
        };
        self.visit_fabric_terms(&mut v);
        v.energy
    }

    /// Largest tangent rotation and largest raw reference-twist increment of a step (DER sheet
    /// §1.6 item 5: beyond ~π/4 and ~π/2 the unwrapping can silently lose 2π).
    pub fn step_limits(&self, st: &State, z: &[f64]) -> (f64, f64) {
        let mut rot: f64 = 0.0;
        for &[a, b] in &self.edge_v {
            let t0 = v3(&st.z, b) - v3(&st.z, a);
            let t1 = v3(z, b) - v3(z, a);
            rot = rot.max(super::frames::tangent_rotation(
                &t0.normalize(),
                &t1.normalize(),
            ));
        }
        let mut inc: f64 = 0.0;
        for (i, s) in self.stencils.iter().enumerate() {
            let f0 = self.stencil_frames(st, i);
            let f1 = bt::transport_frames(&self.stencil_q(&st.z, s), &f0, &self.stencil_q(z, s));
            inc = inc.max((f1.m_ref - f0.m_ref).abs());
        }
        for (i, a) in self.attachments.iter().enumerate() {
            let (r, m) = junction::step_limits(
                &a.att,
                &st.att[i],
                &self.attach_y(&st.z, a),
                &self.attach_y(z, a),
            );
            rot = rot.max(r);
            inc = inc.max(m);
        }
        (rot, inc)
    }

    /// Accept z as the new base: transport frames, unwrap reference twists, re-centre ω.
    pub fn accept(&self, st: &State, z: &[f64]) -> State {
        let mut a1 = st.a1.clone();
        for (e, &[a, b]) in self.edge_v.iter().enumerate() {
            let t0 = (v3(&st.z, b) - v3(&st.z, a)).normalize();
            let t1 = (v3(z, b) - v3(z, a)).normalize();
            a1[e] = super::frames::transport_director(&t0, &t1, &st.a1[e]);
        }
        let m_ref = self
            .stencils
            .iter()
            .enumerate()
            .map(|(i, s)| {
                bt::transport_frames(
                    &self.stencil_q(&st.z, s),
                    &self.stencil_frames(st, i),
                    &self.stencil_q(z, s),
                )
                .m_ref
            })
            .collect();
        let att = self
            .attachments
            .iter()
            .enumerate()
            .map(|(i, a)| {
                junction::accept(
                    &a.att,
                    &st.att[i],
                    &self.attach_y(&st.z, a),
                    &self.attach_y(z, a),
                )
            })
            .collect();
        let mut z = z.to_vec();
        for j in 0..self.n_junctions {
            let o = self.omega(j);
            z[o..o + 3].iter_mut().for_each(|w| *w = 0.0);
        }
        State { z, a1, m_ref, att }
    }

    /// The mirror image of a state through the layout plane (z → −z): positions mirrored,
    /// material frames m1' = M m1 (so a1' = M a1, θ' = −θ, reference twists negated), junction
    /// rotations R' = M R M. For a design symmetric about its plane (planar layout, no
    /// out-of-plane anchor offsets) this maps an equilibrium to an equilibrium of equal energy
    /// and stability; `initial: up/down` uses it to pick the branch of the result.
    pub fn mirror(&self, st: &State) -> State {
        let m = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let mut z = st.z.clone();
        for v in 0..self.n_vertices {
            z[3 * v + 2] = -z[3 * v + 2];
        }
        for e in 0..self.n_edges {
            let i = self.twist(e);
            z[i] = -z[i];
        }
        for j in 0..self.n_junctions {
            let o = self.omega(j);
            // ω is 0 at a base point; mirror it anyway (a pseudo-vector: (−ωx, −ωy, ωz)).
            z[o] = -z[o];
            z[o + 1] = -z[o + 1];
        }
        State {
            z,
            a1: st.a1.iter().map(|a| m * a).collect(),
            m_ref: st.m_ref.iter().map(|x| -x).collect(),
            att: st
                .att
                .iter()
                .map(|a| AttachmentState {
                    r_prev: m * a.r_prev * m,
                    a1_end: m * a.a1_end,
                    m_ref: -a.m_ref,
                })
                .collect(),
        }
    }

    /// The exact rigid motion x → c + R (x − c) + t of connected component `comp` of a state
    /// (other components unchanged): positions moved, reference directors a1 and the junction
    /// rotations and end directors turned by R, twists and reference twists unchanged (the
    /// material frames turn with their references), junction ω conjugated (R ω). Every energy
    /// term is invariant under it, exactly up to round-off (unlike the linearized motion
    /// t + ω × (x − c), which stretches every edge by O(|ω|²)).
    pub fn rigid_motion(
        &self,
        st: &State,
        comp: usize,
        r: &nalgebra::Matrix3<f64>,
        centre: &Vector3<f64>,
        t: &Vector3<f64>,
    ) -> State {
        let mut out = st.clone();
        for v in (0..self.n_vertices).filter(|&v| self.component[v] == comp) {
            let x = centre + r * (v3(&st.z, v) - centre) + t;
            out.z[3 * v..3 * v + 3].copy_from_slice(x.as_slice());
        }
        for (e, &[a, _]) in self.edge_v.iter().enumerate() {
            if self.component[a] == comp {
                out.a1[e] = r * st.a1[e];
            }
        }
        let mut turned = vec![false; self.n_junctions];
        for (i, a) in self.attachments.iter().enumerate() {
            if self.component[a.xa] == comp {
                out.att[i].r_prev = r * st.att[i].r_prev;
                out.att[i].a1_end = r * st.att[i].a1_end;
                turned[a.junction] = true;
            }
        }
        for (j, _) in turned.iter().enumerate().filter(|(_, &t)| t) {
            let o = self.omega(j);
            let w = r * v3(&st.z[o..], 0);
            out.z[o..o + 3].copy_from_slice(w.as_slice());
        }
        out
    }

    /// Positions of the state.
    pub fn positions(&self, st: &State) -> Vec<[f64; 3]> {
        (0..self.n_vertices)
            .map(|v| [st.z[3 * v], st.z[3 * v + 1], st.z[3 * v + 2]])
            .collect()
    }
}

/// Scatter an element gradient into `g` and its magnitudes into `gabs`.
fn scatter(dofs: &[usize], ge: &[f64], g: &mut [f64], gabs: &mut [f64]) {
    for (k, &d) in dofs.iter().enumerate() {
        g[d] += ge[k];
        gabs[d] += ge[k].abs();
    }
}

/// `Model::assemble_with_threads` over the terms visited: energy, gradient, |gradient| and
/// (with `asm`) the Hessian, element by element in order, numbering the elements from `el`.
struct Assembly<'a, 'b> {
    st: &'a State,
    g: &'a mut [f64],
    gabs: &'a mut [f64],
    asm: Option<&'b mut Assembler>,
    threads: usize,
    el: usize,
    energy: f64,
    /// Records of a term's second half evaluated on a second thread (`Term::PARALLEL_MIN`).
    scratch: Vec<f64>,
}

impl Visitor for Assembly<'_, '_> {
    fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
        let n = t.len();
        let Some(asm) = self.asm.as_deref_mut() else {
            for i in 0..n {
                let (e, ge) = t.energy_gradient(i, self.st);
                self.energy += e;
                scatter(&t.dofs(i), ge.as_slice(), self.g, self.gabs);
            }
            self.el += n;
            return;
        };
        // With two threads and enough elements, a second thread evaluates the second half
        // into records while this one does the first half; the records are then scattered in
        // element order, so every sum is the serial loop's. Why (bending and twist from 256
        // stencils): a scoped thread's start costs tens of µs, a stencil's gradient and
        // Hessian a few µs; serially the rod part was ≈ ¼ of a Car-size assembly (11 of 41 ms).
        let split = if self.threads > 1 && n >= T::PARALLEL_MIN {
            n / 2
        } else {
            n
        };
        let record = 1 + N + N * N;
        let st = self.st;
        let buf = &mut self.scratch;
        std::thread::scope(|sc| {
            let worker = (split < n).then(|| {
                sc.spawn(move || {
                    buf.clear();
                    for i in split..n {
                        let (e, ge, he) = t.energy_gradient_hessian(i, st);
                        buf.push(e);
                        buf.extend_from_slice(ge.as_slice());
                        buf.extend_from_slice(he.as_slice());
                    }
                })
            });
            for i in 0..split {
                let (e, ge, he) = t.energy_gradient_hessian(i, st);
                self.energy += e;
                scatter(&t.dofs(i), ge.as_slice(), self.g, self.gabs);
                asm.add(self.el, N, he.as_slice());
                self.el += 1;
            }
            if let Some(w) = worker {
                if let Err(panic) = w.join() {
                    std::panic::resume_unwind(panic);
                }
            }
        });
        for (k, i) in (split..n).enumerate() {
            let r = &self.scratch[k * record..(k + 1) * record];
            self.energy += r[0];
            scatter(&t.dofs(i), &r[1..1 + N], self.g, self.gabs);
            asm.add(self.el, N, &r[1 + N..]);
            self.el += 1;
        }
    }
}

/// One half of each fabric term for `Model::fabric_two_part`: the first (`second` false) into
/// the outputs, the second into the part buffers; elements numbered from `el`.
struct HalfAssembly<'a, 'b> {
    st: &'a State,
    second: bool,
    el: usize,
    lists: &'a ScatterLists<'b>,
    vals: &'a mut [f64],
    g: &'a mut [f64],
    gabs: &'a mut [f64],
    psd_buf: Vec<f64>,
    energy: f64,
}

impl Visitor for HalfAssembly<'_, '_> {
    fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
        let n = t.len();
        let range = if self.second { n / 2..n } else { 0..n / 2 };
        for i in range {
            let (e, ge, he) = t.energy_gradient_hessian(i, self.st);
            self.energy += e;
            scatter(&t.dofs(i), ge.as_slice(), self.g, self.gabs);
            self.lists
                .add(self.el + i, N, he.as_slice(), self.vals, &mut self.psd_buf);
        }
        self.el += n;
    }
}
