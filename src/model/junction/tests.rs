use super::*;
use crate::model::frames::{parallel_transport, signed_angle};
use crate::model::testutil_rod::*;
use std::f64::consts::PI;

struct Case {
    y: V10,
    att: Attachment,
    st: AttachmentState,
    e_bar: Vector2<f64>,
}

fn random_rotation(rng: &mut Rng, i: usize) -> Matrix3<f64> {
    // every other case rotates by more than 90 degrees
    let ang = if i.is_multiple_of(2) {
        rng.range(0.6 * PI, 0.98 * PI)
    } else {
        rng.range(0.0, 0.5 * PI)
    };
    exp_so3(&(rng.unit() * ang))
}

fn random_case(rng: &mut Rng, first_end: bool, i: usize) -> Case {
    let a = rng.range(0.0, 2.0 * PI);
    let e_bar = Vector2::new(a.cos(), a.sin()) * rng.range(0.5, 1.5);
    let mut bend = [[0.0; 2]; 2];
    for j in 0..2 {
        for k in 0..2 {
            bend[j][k] = rng.range(0.5, 2.0);
        }
    }
    let mut att = Attachment::from_rest_edge(&e_bar, first_end, bend, rng.range(0.5, 2.0));
    for j in 0..2 {
        for k in 0..2 {
            att.kappa_bar[j][k] = rng.range(-1.0, 1.0);
        }
    }
    att.m_bar = rng.range(-1.0, 1.0);
    att.l_bar = rng.range(1.0, 3.0);
    let r = random_rotation(rng, i);
    let tv = r * att.t_body;
    let av = r * att.d1_body;
    let phi = rng.range(5.0, 120.0).to_radians();
    let tr = rng.at_angle(&tv, phi);
    let xa = rng.vec3();
    let xb = xa + tr * rng.range(0.5, 1.5);
    let a1 = rng.perp(&tr);
    let base = if first_end {
        signed_angle(&parallel_transport(&tv, &tr, &av), &a1, &tr)
    } else {
        signed_angle(&parallel_transport(&tr, &tv, &a1), &av, &tv)
    };
    let m_ref = base + 2.0 * PI * rng.int(-2, 2) as f64;
    let mut y = V10::zeros();
    y.fixed_rows_mut::<3>(3).copy_from(&xa);
    y[6] = rng.range(-3.0, 3.0);
    y.fixed_rows_mut::<3>(7).copy_from(&xb);
    Case {
        y,
        att,
        st: AttachmentState {
            r_prev: r,
            a1_end: a1,
            m_ref,
        },
        e_bar,
    }
}

fn label(first: bool, s: &'static str, f: &'static str) -> &'static str {
    if first {
        s
    } else {
        f
    }
}

#[test]
fn junction_gradient_hessian_vs_fd() {
    for first in [true, false] {
        let mut rng = Rng::new(if first { 31 } else { 32 });
        let mut wg = Worst::new(label(
            first,
            "junction gradient [first end]",
            "junction gradient [last end]",
        ));
        let mut wh = Worst::new(label(
            first,
            "junction Hessian, E_k 2nd diff [first end]",
            "junction Hessian, E_k 2nd diff [last end]",
        ));
        let mut wgb = Worst::new(label(
            first,
            "junction gradient, bend only [first end]",
            "junction gradient, bend only [last end]",
        ));
        let mut whb = Worst::new(label(
            first,
            "junction Hessian, bend only [first end]",
            "junction Hessian, bend only [last end]",
        ));
        let mut wgt = Worst::new(label(
            first,
            "junction gradient, twist only [first end]",
            "junction gradient, twist only [last end]",
        ));
        let mut wht = Worst::new(label(
            first,
            "junction Hessian, twist only [first end]",
            "junction Hessian, twist only [last end]",
        ));
        let mut max_sym: f64 = 0.0;
        for i in 0..30 {
            let c = random_case(&mut rng, first, i);
            let mut ab = c.att;
            ab.beta = 0.0;
            let mut at = c.att;
            at.bend = [[0.0; 2]; 2];
            for (att, wg, wh) in [
                (c.att, &mut wg, &mut wh),
                (ab, &mut wgb, &mut whb),
                (at, &mut wgt, &mut wht),
            ] {
                let f = |z: &V10| energy_transported(z, &c.y, &att, &c.st);
                assert_eq!(f(&c.y), energy(&c.y, &att, &c.st));
                let (g, h) = gradient_hessian(&c.y, &att, &c.st);
                assert_eq!(g, gradient(&c.y, &att, &c.st));
                wg.add(fd_gradient_best(&f, &c.y, &g, &HS_GRAD));
                wh.add(fd_hessian_best(&f, &c.y, &h, &HS_HESS));
                max_sym = max_sym.max(rel(&h, &h.transpose()));
            }
        }
        for w in [&wg, &wh, &wgb, &whb, &wgt, &wht] {
            w.check(1e-6);
        }
        println!("[info] junction first_end={first}: max |H-H^T|/|H| = {max_sym:.2e}");
        assert!(max_sym <= 1e-12);
    }
}

#[test]
fn junction_mixed_derivatives_vs_fd() {
    for first in [true, false] {
        let mut rng = Rng::new(if first { 33 } else { 34 });
        let mut we = Worst::new(label(
            first,
            "junction d_gradient_d_rest_edge [first end]",
            "junction d_gradient_d_rest_edge [last end]",
        ));
        let mut wk = Worst::new(label(
            first,
            "junction d_gradient_d_stiffness [first end]",
            "junction d_gradient_d_stiffness [last end]",
        ));
        for i in 0..30 {
            let c = random_case(&mut rng, first, i);
            let an = d_gradient_d_rest_edge(&c.y, &c.att, &c.st, &c.e_bar);
            let gfun = |v: &Vector2<f64>| {
                let mut a2 = Attachment::from_rest_edge(v, first, c.att.bend, c.att.beta);
                a2.kappa_bar = c.att.kappa_bar;
                a2.m_bar = c.att.m_bar;
                // the case's l̄ is random: keep it proportional to |ē| (as l̄_J = |ē| is)
                a2.l_bar = c.att.l_bar * v.norm() / c.e_bar.norm();
                let s2 = c.st.with_body_frame(&a2, &c.y);
                gradient(&c.y, &a2, &s2)
            };
            we.add(fd_jacobian_best(&gfun, &c.e_bar, &an, &HS_GRAD));
            let sv = SVector::<f64, 5>::new(
                c.att.bend[0][0],
                c.att.bend[0][1],
                c.att.bend[1][0],
                c.att.bend[1][1],
                c.att.beta,
            );
            let gs = |v: &SVector<f64, 5>| {
                let mut a2 = c.att;
                a2.bend = [[v[0], v[1]], [v[2], v[3]]];
                a2.beta = v[4];
                gradient(&c.y, &a2, &c.st)
            };
            wk.add(fd_jacobian_best(
                &gs,
                &sv,
                &d_gradient_d_stiffness(&c.y, &c.att, &c.st),
                &HS_GRAD,
            ));
        }
        we.check(1e-6);
        wk.check(1e-6);
    }
}

/// With the attachment exactly as built by from_rest_edge (l̄_J = |ē|, κ̄ = m̄ = 0).
#[test]
fn junction_rest_edge_plain() {
    let mut rng = Rng::new(35);
    let mut w = Worst::new("junction d_gradient_d_rest_edge (l̄=|ē|, κ̄=m̄=0)");
    for i in 0..30 {
        let first = i % 2 == 0;
        let mut c = random_case(&mut rng, first, i / 2);
        let bend = c.att.bend;
        let beta = c.att.beta;
        c.att = Attachment::from_rest_edge(&c.e_bar, first, bend, beta);
        c.st = c.st.with_body_frame(&c.att, &c.y);
        let an = d_gradient_d_rest_edge(&c.y, &c.att, &c.st, &c.e_bar);
        let gfun = |v: &Vector2<f64>| {
            let a2 = Attachment::from_rest_edge(v, first, bend, beta);
            gradient(&c.y, &a2, &c.st.with_body_frame(&a2, &c.y))
        };
        w.add(fd_jacobian_best(&gfun, &c.e_bar, &an, &HS_GRAD));
    }
    w.check(1e-6);
}

#[test]
fn junction_invariance_rigid_modes_accept() {
    let (mut e_base, mut e_trial, mut mode_t, mut mode_r, mut mode_no): (f64, f64, f64, f64, f64) =
        (0.0, 0.0, 0.0, 0.0, 0.0);
    for first in [true, false] {
        let mut rng = Rng::new(if first { 36 } else { 37 });
        for i in 0..30 {
            let c = random_case(&mut rng, first, i);
            let q = exp_so3(&(rng.unit() * rng.range(0.5, 3.0)));
            let tr = rng.vec3() * 5.0;
            let rig = |y: &V10| {
                let mut o = *y;
                o.fixed_rows_mut::<3>(0).copy_from(&(q * omega(y)));
                o.fixed_rows_mut::<3>(3)
                    .copy_from(&(q * y.fixed_rows::<3>(3) + tr));
                o.fixed_rows_mut::<3>(7)
                    .copy_from(&(q * y.fixed_rows::<3>(7) + tr));
                o
            };
            let st2 = AttachmentState {
                r_prev: q * c.st.r_prev,
                a1_end: q * c.st.a1_end,
                m_ref: c.st.m_ref,
            };
            let e0 = energy(&c.y, &c.att, &c.st);
            e_base = e_base.max((energy(&rig(&c.y), &c.att, &st2) - e0).abs() / e0);
            let mut dy = V10::zeros();
            for k in 0..10 {
                dy[k] = rng.range(-0.05, 0.05);
            }
            let yt = c.y + dy;
            let et = energy_transported(&yt, &c.y, &c.att, &c.st);
            e_trial = e_trial
                .max((energy_transported(&rig(&yt), &rig(&c.y), &c.att, &st2) - et).abs() / et);
            // rigid modes: δω = w, δx = w × x, δθ = w·t; translation δx = c
            let g = gradient(&c.y, &c.att, &c.st);
            let w = rng.vec3();
            let cv = rng.vec3();
            let mut vt = V10::zeros();
            vt.fixed_rows_mut::<3>(3).copy_from(&cv);
            vt.fixed_rows_mut::<3>(7).copy_from(&cv);
            let mut vr = V10::zeros();
            vr.fixed_rows_mut::<3>(0).copy_from(&w);
            vr.fixed_rows_mut::<3>(3)
                .copy_from(&w.cross(&c.y.fixed_rows::<3>(3).into_owned()));
            vr.fixed_rows_mut::<3>(7)
                .copy_from(&w.cross(&c.y.fixed_rows::<3>(7).into_owned()));
            let mut vno = vr;
            vr[6] = w.dot(&real_edge(&c.y).normalize());
            vno[6] = 0.0;
            mode_t = mode_t.max(g.dot(&vt).abs() / (g.norm() * vt.norm()));
            mode_r = mode_r.max(g.dot(&vr).abs() / (g.norm() * vr.norm()));
            mode_no = mode_no.max(g.dot(&vno).abs() / (g.norm() * vno.norm()));
            // accept: E_{k+1}(y_{k+1}) == E_k(y_{k+1}) bit-for-bit, and the next base is valid
            let mut ys = c.y + dy * 0.5;
            let (rot, inc) = step_limits(&c.att, &c.st, &c.y, &ys);
            assert!(rot < PI / 4.0 && inc < PI / 2.0);
            let ek = energy_transported(&ys, &c.y, &c.att, &c.st);
            let s1 = accept(&c.att, &c.st, &c.y, &ys);
            ys.fixed_rows_mut::<3>(0).fill(0.0);
            assert_eq!(energy(&ys, &c.att, &s1), ek);
            assert!(s1.a1_end.dot(&real_edge(&ys).normalize()).abs() < 1e-14);
            let o = s1.r_prev.transpose() * s1.r_prev - Matrix3::identity();
            assert!(o.norm() < 1e-14);
        }
    }
    println!("[inv] junction rigid motion: max rel dE at base {e_base:.2e}, off-base trial {e_trial:.2e}");
    println!("[inv] junction |g.v|/|g||v|: translation {mode_t:.2e}, rotation (incl. δω = w, δθ = w·t) {mode_r:.2e}, without θ part {mode_no:.2e}");
    assert!(e_base <= 1e-12 && e_trial <= 1e-12);
    assert!(mode_t <= 1e-13 && mode_r <= 1e-13);
}

#[test]
fn junction_rest_state_is_stress_free() {
    let mut rng = Rng::new(38);
    for i in 0..20 {
        let first = i % 2 == 0;
        let a = rng.range(0.0, 2.0 * PI);
        let e_bar = Vector2::new(a.cos(), a.sin()) * rng.range(0.5, 1.5);
        let att = Attachment::from_rest_edge(&e_bar, first, [[1.0, 2.0], [1.0, 2.0]], 0.7);
        let st = AttachmentState::at_rest(&att);
        assert!(st.m_ref.abs() < 1e-15);
        let mut y = V10::zeros();
        let xa = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0);
        y.fixed_rows_mut::<3>(3).copy_from(&xa);
        y.fixed_rows_mut::<3>(7).copy_from(&(xa + e_bar.push(0.0)));
        assert!(energy(&y, &att, &st) < 1e-28);
        assert!(gradient(&y, &att, &st).norm() < 1e-13);
        // a pure junction twist about the edge costs twist energy β φ²/l̄ (exactly, m_J = ∓φ)
        let phi = 0.3;
        let mut yw = y;
        yw.fixed_rows_mut::<3>(0).copy_from(&(att.t_body * phi));
        let e = energy_transported(&yw, &y, &att, &st);
        assert!((e - 0.7 * phi * phi / att.l_bar).abs() < 1e-14);
        // ... and is undone by the same twist of the rod end edge
        yw[6] = phi;
        assert!(energy_transported(&yw, &y, &att, &st) < 1e-28);
    }
}
