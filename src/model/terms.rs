//! The one list of the model's energy terms (`Model::visit_terms`) and the interface every term
//! offers (`Term`): its elements' DOFs, energy (at a state and at a trial point), gradient and
//! Hessian. Assembly, trial energies, per-term energies, the element DOF lists and the
//! sensitivity's prescribed-DOF coupling all loop over this list, so a new term is one `Term`
//! implementation here plus one line in `visit_terms`.
//!
//! Each method calls the element file's own functions exactly as the loops did before (e.g.
//! the hinge's fused energy-gradient-Hessian in assembly, its separate functions elsewhere),
//! so every sum is bit for bit what it was.

use super::fabric_hinge as hinge;
use super::fabric_stvk::{self as stvk, PlaneStress};
use super::fabric_tension as tension;
use super::junction;
use super::materials::Section;
use super::rod_bend_twist as bt;
use super::rod_stretch as stretch;
use super::system::{CstEl, Fabric, HingeEl, Model, State, StretchEl};
use nalgebra::{SMatrix, SVector, Vector2, Vector3};

/// Element gradient and Hessian of a term with `N` DOFs per element.
pub type Grad<const N: usize> = SVector<f64, N>;
pub type Hess<const N: usize> = SMatrix<f64, N, N>;

/// Which sum a term's energy belongs to: the rod terms (their trial energies transport the
/// frames of the base state) or the frame-free fabric terms (positions only). The trial
/// energy adds the two sums, each in element order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    Rod,
    Fabric,
}

/// One energy term: a list of elements with `N` DOFs each (docs/DESIGN.md §5).
pub trait Term<const N: usize>: Sync {
    /// Which energy sum the term belongs to.
    const GROUP: Group;
    /// Elements from which `Model::assemble` evaluates the term's second half on a second
    /// thread (records scattered in element order afterwards; usize::MAX = never).
    const PARALLEL_MIN: usize = usize::MAX;
    /// Elements.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Global DOFs of element `i`, in its local order.
    fn dofs(&self, i: usize) -> [usize; N];
    /// Energy of element `i` at `st`.
    fn energy(&self, i: usize, st: &State) -> f64;
    /// Energy of element `i` at the trial DOFs `z`, rod frames transported from `st` (E_k).
    fn energy_trial(&self, i: usize, st: &State, z: &[f64]) -> f64;
    fn energy_gradient(&self, i: usize, st: &State) -> (f64, Grad<N>);
    fn energy_gradient_hessian(&self, i: usize, st: &State) -> (f64, Grad<N>, Hess<N>);
    fn hessian(&self, i: usize, st: &State) -> Hess<N>;
    /// Whether the element's rest is the layout divided by the fabric pre-stretch s (the
    /// membrane and the hinges; their ∂g/∂s comes from `rest_block`).
    const REST_SCALES_WITH_STRETCH: bool = false;
    /// ∂g_e/∂r̄ of element `i` at `st` with respect to the layout positions of its rest
    /// vertices, given to `sink` as (DOFs, rest vertices, N × 2·vertices column-major, the
    /// factor from r̄ to the layout: 1/s where the rest is layout / s, else 1).
    fn rest_block(
        &self,
        i: usize,
        st: &State,
        layout: &[[f64; 2]],
        s: f64,
        sink: &mut RestSink<'_>,
    );
    /// ∂g_e/∂w of element `i` at `st` for each rod edge whose section it uses, one width at a
    /// time: `sink` receives (DOFs, the edge's two vertices, ∂g_e/∂w, 0 for w_n or 1 for w_b),
    /// with `dsec[e]` the section's derivatives (∂/∂w_n, ∂/∂w_b) of edge e at its width.
    /// Default: none (the fabric's stiffness does not depend on the rod widths).
    fn stiffness_block(
        &self,
        _i: usize,
        _st: &State,
        _dsec: &[(Section, Section)],
        _sink: &mut StiffnessSink<'_>,
    ) {
    }
}

/// Receives one element's rest-derivative block (`Term::rest_block`).
pub type RestSink<'a> = dyn FnMut(&[usize], &[usize], &[f64], f64) + 'a;

/// Receives one element's width-derivative column (`Term::stiffness_block`).
pub type StiffnessSink<'a> = dyn FnMut(&[usize], [usize; 2], &[f64], usize) + 'a;

#[inline(always)]
fn l2(layout: &[[f64; 2]], v: usize) -> Vector2<f64> {
    Vector2::new(layout[v][0], layout[v][1])
}

/// Something done for every term (`Model::visit_terms`).
pub trait Visitor {
    fn visit<const N: usize, T: Term<N>>(&mut self, term: &T);
}

#[inline(always)]
fn v3(z: &[f64], v: usize) -> Vector3<f64> {
    Vector3::new(z[3 * v], z[3 * v + 1], z[3 * v + 2])
}

/// The positions of `K` vertices.
#[inline(always)]
fn positions<const K: usize>(v: &[usize; K], z: &[f64]) -> [Vector3<f64>; K] {
    std::array::from_fn(|k| v3(z, v[k]))
}

/// The position DOFs of `K` vertices (`N` = 3K).
#[inline]
pub(crate) fn vertex_dofs<const K: usize, const N: usize>(v: &[usize; K]) -> [usize; N] {
    let mut d = [0; N];
    for (k, &x) in v.iter().enumerate() {
        d[3 * k..3 * k + 3].copy_from_slice(&[3 * x, 3 * x + 1, 3 * x + 2]);
    }
    d
}

/// Rod stretching (rod_stretch.rs): one element per rod edge.
pub struct Stretching<'a>(pub &'a [StretchEl]);

impl Term<6> for Stretching<'_> {
    const GROUP: Group = Group::Rod;
    #[inline]
    fn len(&self) -> usize {
        self.0.len()
    }
    #[inline]
    fn dofs(&self, i: usize) -> [usize; 6] {
        vertex_dofs(&self.0[i].v)
    }
    #[inline]
    fn energy(&self, i: usize, st: &State) -> f64 {
        self.energy_trial(i, st, &st.z)
    }
    #[inline]
    fn energy_trial(&self, i: usize, _: &State, z: &[f64]) -> f64 {
        let s = &self.0[i];
        stretch::energy(&s.p, &v3(z, s.v[0]), &v3(z, s.v[1]))
    }
    #[inline]
    fn energy_gradient(&self, i: usize, st: &State) -> (f64, Grad<6>) {
        let s = &self.0[i];
        let (x0, x1) = (v3(&st.z, s.v[0]), v3(&st.z, s.v[1]));
        (
            stretch::energy(&s.p, &x0, &x1),
            stretch::gradient(&s.p, &x0, &x1),
        )
    }
    #[inline]
    fn energy_gradient_hessian(&self, i: usize, st: &State) -> (f64, Grad<6>, Hess<6>) {
        let (e, g) = self.energy_gradient(i, st);
        (e, g, self.hessian(i, st))
    }
    #[inline]
    fn hessian(&self, i: usize, st: &State) -> Hess<6> {
        let s = &self.0[i];
        stretch::hessian(&s.p, &v3(&st.z, s.v[0]), &v3(&st.z, s.v[1]))
    }
    fn rest_block(&self, i: usize, st: &State, lay: &[[f64; 2]], _: f64, sink: &mut RestSink<'_>) {
        let s = &self.0[i];
        let (x0, x1) = (v3(&st.z, s.v[0]), v3(&st.z, s.v[1]));
        let m = stretch::d_gradient_d_rest(&s.p, &x0, &x1, &l2(lay, s.v[0]), &l2(lay, s.v[1]));
        sink(&self.dofs(i), &s.v, m.as_slice(), 1.0);
    }
    /// Element i is rod edge i: ∂g/∂w = ∂g/∂k_s · ∂EA/∂w.
    fn stiffness_block(
        &self,
        i: usize,
        st: &State,
        dsec: &[(Section, Section)],
        sink: &mut StiffnessSink<'_>,
    ) {
        let s = &self.0[i];
        let gk = stretch::d_gradient_d_ks(&s.p, &v3(&st.z, s.v[0]), &v3(&st.z, s.v[1]));
        let (dn, db) = dsec[i];
        let dofs = self.dofs(i);
        sink(&dofs, s.v, (gk * dn.ea).as_slice(), 0);
        sink(&dofs, s.v, (gk * db.ea).as_slice(), 1);
    }
}

/// Rod bending and twist (rod_bend_twist.rs): one stencil per interior rod vertex.
pub struct BendTwist<'a>(pub &'a Model);

impl Term<11> for BendTwist<'_> {
    const GROUP: Group = Group::Rod;
    const PARALLEL_MIN: usize = 256;
    #[inline]
    fn len(&self) -> usize {
        self.0.stencils.len()
    }
    #[inline]
    fn dofs(&self, i: usize) -> [usize; 11] {
        self.0.stencil_dofs(&self.0.stencils[i])
    }
    #[inline]
    fn energy(&self, i: usize, st: &State) -> f64 {
        let (m, s) = (self.0, &self.0.stencils[i]);
        bt::energy(&m.stencil_q(&st.z, s), &m.stencil_frames(st, i), &s.rest)
    }
    #[inline]
    fn energy_trial(&self, i: usize, st: &State, z: &[f64]) -> f64 {
        let (m, s) = (self.0, &self.0.stencils[i]);
        bt::energy_transported(
            &m.stencil_q(z, s),
            &m.stencil_q(&st.z, s),
            &m.stencil_frames(st, i),
            &s.rest,
        )
    }
    #[inline]
    fn energy_gradient(&self, i: usize, st: &State) -> (f64, Grad<11>) {
        let (m, s) = (self.0, &self.0.stencils[i]);
        let (q, f) = (m.stencil_q(&st.z, s), m.stencil_frames(st, i));
        (bt::energy(&q, &f, &s.rest), bt::gradient(&q, &f, &s.rest))
    }
    #[inline]
    fn energy_gradient_hessian(&self, i: usize, st: &State) -> (f64, Grad<11>, Hess<11>) {
        let (m, s) = (self.0, &self.0.stencils[i]);
        let (q, f) = (m.stencil_q(&st.z, s), m.stencil_frames(st, i));
        let (g, h) = bt::gradient_hessian(&q, &f, &s.rest);
        (bt::energy(&q, &f, &s.rest), g, h)
    }
    #[inline]
    fn hessian(&self, i: usize, st: &State) -> Hess<11> {
        let (m, s) = (self.0, &self.0.stencils[i]);
        bt::hessian(&m.stencil_q(&st.z, s), &m.stencil_frames(st, i), &s.rest)
    }
    fn rest_block(&self, i: usize, st: &State, lay: &[[f64; 2]], _: f64, sink: &mut RestSink<'_>) {
        let (m, s) = (self.0, &self.0.stencils[i]);
        let (q, f) = (m.stencil_q(&st.z, s), m.stencil_frames(st, i));
        let (a, b, c) = (l2(lay, s.v[0]), l2(lay, s.v[1]), l2(lay, s.v[2]));
        let block = bt::d_gradient_d_rest(&q, &f, s.rest.bend, s.rest.beta, &a, &b, &c);
        sink(&self.dofs(i), &s.v, block.as_slice(), 1.0);
    }
    /// Through the bending stiffnesses of each of its two edges and β = ½ (GJ₀ + GJ₁).
    fn stiffness_block(
        &self,
        i: usize,
        st: &State,
        dsec: &[(Section, Section)],
        sink: &mut StiffnessSink<'_>,
    ) {
        let (m, s) = (self.0, &self.0.stencils[i]);
        let (q, f) = (m.stencil_q(&st.z, s), m.stencil_frames(st, i));
        let c = bt::d_gradient_d_stiffness(&q, &f, &s.rest);
        let dofs = self.dofs(i);
        for (j, &e) in s.e.iter().enumerate() {
            let (dn, db) = dsec[e];
            for (axis, ds) in [dn, db].into_iter().enumerate() {
                let ge = c.column(2 * j) * ds.bend[0]
                    + c.column(2 * j + 1) * ds.bend[1]
                    + c.column(4) * (0.5 * ds.gj);
                sink(&dofs, m.edge_v[e], ge.as_slice(), axis);
            }
        }
    }
}

/// Rigid junctions (junction.rs): one element per rod end attached to a junction.
pub struct Junctions<'a>(pub &'a Model);

impl Term<10> for Junctions<'_> {
    const GROUP: Group = Group::Rod;
    #[inline]
    fn len(&self) -> usize {
        self.0.attachments.len()
    }
    #[inline]
    fn dofs(&self, i: usize) -> [usize; 10] {
        self.0.attach_dofs(&self.0.attachments[i])
    }
    #[inline]
    fn energy(&self, i: usize, st: &State) -> f64 {
        let a = &self.0.attachments[i];
        junction::energy(&self.0.attach_y(&st.z, a), &a.att, &st.att[i])
    }
    #[inline]
    fn energy_trial(&self, i: usize, st: &State, z: &[f64]) -> f64 {
        let a = &self.0.attachments[i];
        junction::energy_transported(
            &self.0.attach_y(z, a),
            &self.0.attach_y(&st.z, a),
            &a.att,
            &st.att[i],
        )
    }
    #[inline]
    fn energy_gradient(&self, i: usize, st: &State) -> (f64, Grad<10>) {
        let a = &self.0.attachments[i];
        let y = self.0.attach_y(&st.z, a);
        (
            junction::energy(&y, &a.att, &st.att[i]),
            junction::gradient(&y, &a.att, &st.att[i]),
        )
    }
    #[inline]
    fn energy_gradient_hessian(&self, i: usize, st: &State) -> (f64, Grad<10>, Hess<10>) {
        let a = &self.0.attachments[i];
        let y = self.0.attach_y(&st.z, a);
        let (g, h) = junction::gradient_hessian(&y, &a.att, &st.att[i]);
        (junction::energy(&y, &a.att, &st.att[i]), g, h)
    }
    #[inline]
    fn hessian(&self, i: usize, st: &State) -> Hess<10> {
        let a = &self.0.attachments[i];
        junction::hessian(&self.0.attach_y(&st.z, a), &a.att, &st.att[i])
    }
    fn rest_block(&self, i: usize, st: &State, lay: &[[f64; 2]], _: f64, sink: &mut RestSink<'_>) {
        let a = &self.0.attachments[i];
        let y = self.0.attach_y(&st.z, a);
        let e_bar = l2(lay, a.xb) - l2(lay, a.xa);
        let m = junction::d_gradient_d_rest_edge(&y, &a.att, &st.att[i], &e_bar);
        // ē = x̄_b − x̄_a: columns for x̄_a are −M, for x̄_b +M.
        let mut m4 = SMatrix::<f64, 10, 4>::zeros();
        m4.fixed_columns_mut::<2>(0).copy_from(&(-m));
        m4.fixed_columns_mut::<2>(2).copy_from(&m);
        sink(&self.dofs(i), &[a.xa, a.xb], m4.as_slice(), 1.0);
    }
    /// Through the end edge's section, which the virtual and the real edge both carry.
    fn stiffness_block(
        &self,
        i: usize,
        st: &State,
        dsec: &[(Section, Section)],
        sink: &mut StiffnessSink<'_>,
    ) {
        let a = &self.0.attachments[i];
        let y = self.0.attach_y(&st.z, a);
        let c = junction::d_gradient_d_stiffness(&y, &a.att, &st.att[i]);
        let (dn, db) = dsec[a.edge];
        let dofs = self.dofs(i);
        for (axis, ds) in [dn, db].into_iter().enumerate() {
            let ge = (c.column(0) + c.column(2)) * ds.bend[0]
                + (c.column(1) + c.column(3)) * ds.bend[1]
                + c.column(4) * ds.gj;
            sink(&dofs, self.0.edge_v[a.edge], ge.as_slice(), axis);
        }
    }
}

/// The StVK membrane (fabric_stvk.rs): one constant-strain triangle per fabric triangle.
pub struct Membrane<'a> {
    pub csts: &'a [CstEl],
    pub mat: &'a PlaneStress,
    pub thickness: f64,
}

impl Membrane<'_> {
    #[inline(always)]
    fn x(&self, i: usize, z: &[f64]) -> [Vector3<f64>; 3] {
        positions(&self.csts[i].v, z)
    }
}

impl Term<9> for Membrane<'_> {
    const GROUP: Group = Group::Fabric;
    #[inline]
    fn len(&self) -> usize {
        self.csts.len()
    }
    #[inline]
    fn dofs(&self, i: usize) -> [usize; 9] {
        vertex_dofs(&self.csts[i].v)
    }
    #[inline]
    fn energy(&self, i: usize, st: &State) -> f64 {
        self.energy_trial(i, st, &st.z)
    }
    #[inline]
    fn energy_trial(&self, i: usize, _: &State, z: &[f64]) -> f64 {
        let [x0, x1, x2] = self.x(i, z);
        stvk::energy(&x0, &x1, &x2, &self.csts[i].rest, self.mat, self.thickness)
    }
    #[inline]
    fn energy_gradient(&self, i: usize, st: &State) -> (f64, Grad<9>) {
        let [x0, x1, x2] = self.x(i, &st.z);
        let (r, m, t) = (&self.csts[i].rest, self.mat, self.thickness);
        (
            stvk::energy(&x0, &x1, &x2, r, m, t),
            stvk::gradient(&x0, &x1, &x2, r, m, t),
        )
    }
    #[inline]
    fn energy_gradient_hessian(&self, i: usize, st: &State) -> (f64, Grad<9>, Hess<9>) {
        let (e, g) = self.energy_gradient(i, st);
        (e, g, self.hessian(i, st))
    }
    #[inline]
    fn hessian(&self, i: usize, st: &State) -> Hess<9> {
        let [x0, x1, x2] = self.x(i, &st.z);
        stvk::hessian(&x0, &x1, &x2, &self.csts[i].rest, self.mat, self.thickness)
    }
    const REST_SCALES_WITH_STRETCH: bool = true;
    /// (paper §4.3: the rest is r̄ = x̄ / s)
    fn rest_block(&self, i: usize, st: &State, lay: &[[f64; 2]], s: f64, sink: &mut RestSink<'_>) {
        let [x0, x1, x2] = self.x(i, &st.z);
        let v = &self.csts[i].v;
        let r = |k: usize| l2(lay, v[k]) / s;
        let m =
            stvk::d_gradient_d_rest(&x0, &x1, &x2, &r(0), &r(1), &r(2), self.mat, self.thickness);
        sink(&self.dofs(i), v, m.as_slice(), 1.0 / s);
    }
}

/// The soap film (fabric_tension.rs): σ·area per triangle plus its weak tangential StVK
/// regularization (`Fabric::Tension`).
pub struct Film<'a> {
    pub films: &'a [CstEl],
    pub sigma: f64,
    pub reg: &'a PlaneStress,
}

impl Film<'_> {
    #[inline(always)]
    fn x(&self, i: usize, z: &[f64]) -> [Vector3<f64>; 3] {
        positions(&self.films[i].v, z)
    }
}

impl Term<9> for Film<'_> {
    const GROUP: Group = Group::Fabric;
    #[inline]
    fn len(&self) -> usize {
        self.films.len()
    }
    #[inline]
    fn dofs(&self, i: usize) -> [usize; 9] {
        vertex_dofs(&self.films[i].v)
    }
    #[inline]
    fn energy(&self, i: usize, st: &State) -> f64 {
        self.energy_trial(i, st, &st.z)
    }
    #[inline]
    fn energy_trial(&self, i: usize, _: &State, z: &[f64]) -> f64 {
        let [x0, x1, x2] = self.x(i, z);
        tension::energy(&x0, &x1, &x2, self.sigma)
            + stvk::energy(&x0, &x1, &x2, &self.films[i].rest, self.reg, 1.0)
    }
    #[inline]
    fn energy_gradient(&self, i: usize, st: &State) -> (f64, Grad<9>) {
        let [x0, x1, x2] = self.x(i, &st.z);
        let r = &self.films[i].rest;
        (
            tension::energy(&x0, &x1, &x2, self.sigma)
                + stvk::energy(&x0, &x1, &x2, r, self.reg, 1.0),
            tension::gradient(&x0, &x1, &x2, self.sigma)
                + stvk::gradient(&x0, &x1, &x2, r, self.reg, 1.0),
        )
    }
    #[inline]
    fn energy_gradient_hessian(&self, i: usize, st: &State) -> (f64, Grad<9>, Hess<9>) {
        let (e, g) = self.energy_gradient(i, st);
        (e, g, self.hessian(i, st))
    }
    #[inline]
    fn hessian(&self, i: usize, st: &State) -> Hess<9> {
        let [x0, x1, x2] = self.x(i, &st.z);
        tension::hessian(&x0, &x1, &x2, self.sigma)
            + stvk::hessian(&x0, &x1, &x2, &self.films[i].rest, self.reg, 1.0)
    }
    /// (σ·area has no rest state; the regularization's rest is the layout itself)
    fn rest_block(&self, i: usize, st: &State, lay: &[[f64; 2]], _: f64, sink: &mut RestSink<'_>) {
        let [x0, x1, x2] = self.x(i, &st.z);
        let v = &self.films[i].v;
        let r = |k: usize| l2(lay, v[k]);
        let m = stvk::d_gradient_d_rest(&x0, &x1, &x2, &r(0), &r(1), &r(2), self.reg, 1.0);
        sink(&self.dofs(i), v, m.as_slice(), 1.0);
    }
}

/// Fabric bending (fabric_hinge.rs): one hinge per interior fabric edge.
pub struct Hinges<'a> {
    pub hinges: &'a [HingeEl],
    pub k: f64,
}

impl Hinges<'_> {
    #[inline(always)]
    fn x(&self, i: usize, z: &[f64]) -> [Vector3<f64>; 4] {
        positions(&self.hinges[i].v, z)
    }
}

impl Term<12> for Hinges<'_> {
    const GROUP: Group = Group::Fabric;
    #[inline]
    fn len(&self) -> usize {
        self.hinges.len()
    }
    #[inline]
    fn dofs(&self, i: usize) -> [usize; 12] {
        vertex_dofs(&self.hinges[i].v)
    }
    #[inline]
    fn energy(&self, i: usize, st: &State) -> f64 {
        self.energy_trial(i, st, &st.z)
    }
    #[inline]
    fn energy_trial(&self, i: usize, _: &State, z: &[f64]) -> f64 {
        let [x0, x1, x2, x3] = self.x(i, z);
        hinge::energy(&x0, &x1, &x2, &x3, &self.hinges[i].rest, self.k)
    }
    #[inline]
    fn energy_gradient(&self, i: usize, st: &State) -> (f64, Grad<12>) {
        let [x0, x1, x2, x3] = self.x(i, &st.z);
        let r = &self.hinges[i].rest;
        (
            hinge::energy(&x0, &x1, &x2, &x3, r, self.k),
            hinge::gradient(&x0, &x1, &x2, &x3, r, self.k),
        )
    }
    #[inline]
    fn energy_gradient_hessian(&self, i: usize, st: &State) -> (f64, Grad<12>, Hess<12>) {
        let [x0, x1, x2, x3] = self.x(i, &st.z);
        hinge::energy_gradient_hessian(&x0, &x1, &x2, &x3, &self.hinges[i].rest, self.k)
    }
    #[inline]
    fn hessian(&self, i: usize, st: &State) -> Hess<12> {
        let [x0, x1, x2, x3] = self.x(i, &st.z);
        hinge::hessian(&x0, &x1, &x2, &x3, &self.hinges[i].rest, self.k)
    }
    const REST_SCALES_WITH_STRETCH: bool = true;
    /// (the rest is r̄ = x̄ / s, as the membrane's)
    fn rest_block(&self, i: usize, st: &State, lay: &[[f64; 2]], s: f64, sink: &mut RestSink<'_>) {
        let [x0, x1, x2, x3] = self.x(i, &st.z);
        let v = &self.hinges[i].v;
        let r = |k: usize| l2(lay, v[k]) / s;
        let m = hinge::d_gradient_d_rest(&x0, &x1, &x2, &x3, &r(0), &r(1), &r(2), &r(3), self.k);
        sink(&self.dofs(i), v, m.as_slice(), 1.0 / s);
    }
}

impl Model {
    /// Visit the rod terms, in assembly order: stretching, bending and twist, junctions.
    pub fn visit_rod_terms(&self, v: &mut impl Visitor) {
        v.visit(&Stretching(&self.stretch));
        v.visit(&BendTwist(self));
        v.visit(&Junctions(self));
    }

    /// Visit the fabric terms, in assembly order: the membrane or film, then the hinges.
    pub fn visit_fabric_terms(&self, v: &mut impl Visitor) {
        match &self.fabric {
            Fabric::None => {}
            Fabric::Stvk {
                mat,
                thickness,
                csts,
            } => v.visit(&Membrane {
                csts,
                mat,
                thickness: *thickness,
            }),
            Fabric::Tension { sigma, films, reg } => v.visit(&Film {
                films,
                sigma: *sigma,
                reg,
            }),
        }
        v.visit(&Hinges {
            hinges: &self.hinges,
            k: self.hinge_k,
        });
    }

    /// Visit every term, in assembly order (the element numbering of `element_dofs`).
    pub fn visit_terms(&self, v: &mut impl Visitor) {
        self.visit_rod_terms(v);
        self.visit_fabric_terms(v);
    }
}
