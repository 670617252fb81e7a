use super::*;
use crate::model::frames::{exp_so3, parallel_transport, signed_angle, update_frames};
use crate::model::testutil_rod::*;
use std::f64::consts::PI;

pub(crate) struct Case {
    pub q: V11,
    pub f: StencilFrames,
    pub r: StencilRest,
}

pub(crate) fn random_case(rng: &mut Rng) -> Case {
    let x0 = rng.vec3();
    let t0 = rng.unit();
    let phi = rng.range(5.0, 120.0).to_radians();
    let t1 = rng.at_angle(&t0, phi);
    let x1 = x0 + t0 * rng.range(0.5, 1.5);
    let x2 = x1 + t1 * rng.range(0.5, 1.5);
    let mut q = V11::zeros();
    q.fixed_rows_mut::<3>(0).copy_from(&x0);
    q.fixed_rows_mut::<3>(4).copy_from(&x1);
    q.fixed_rows_mut::<3>(8).copy_from(&x2);
    q[3] = rng.range(-3.0, 3.0);
    q[7] = rng.range(-3.0, 3.0);
    let a0 = rng.perp(&t0);
    let a1 = rng.perp(&t1);
    let k = rng.int(-2, 2) as f64;
    let m_ref = signed_angle(&parallel_transport(&t0, &t1, &a0), &a1, &t1) + 2.0 * PI * k;
    let mut r = StencilRest {
        kappa_bar: [[0.0; 2]; 2],
        m_bar: rng.range(-1.0, 1.0),
        l_bar: rng.range(1.0, 3.0),
        bend: [[0.0; 2]; 2],
        beta: rng.range(0.5, 2.0),
    };
    for j in 0..2 {
        for kk in 0..2 {
            r.kappa_bar[j][kk] = rng.range(-1.0, 1.0);
            r.bend[j][kk] = rng.range(0.5, 2.0);
        }
    }
    Case {
        q,
        f: StencilFrames {
            a1: [a0, a1],
            m_ref,
        },
        r,
    }
}

fn variants(r: &StencilRest) -> [(&'static str, StencilRest); 3] {
    let mut b = *r;
    b.beta = 0.0;
    let mut t = *r;
    t.bend = [[0.0; 2]; 2];
    [("full", *r), ("bend only", b), ("twist only", t)]
}

#[test]
fn gradient_and_hessian_vs_fd() {
    let mut rng = Rng::new(21);
    let mut wg = [
        Worst::new("stencil gradient [full]"),
        Worst::new("stencil gradient [bend only]"),
        Worst::new("stencil gradient [twist only]"),
    ];
    let mut wh = [
        Worst::new("stencil Hessian, E_k 2nd diff [full]"),
        Worst::new("stencil Hessian, E_k 2nd diff [bend only]"),
        Worst::new("stencil Hessian, E_k 2nd diff [twist only]"),
    ];
    let mut ws = Worst::new("stencil Hessian, sym(FD of re-based gradient)");
    let mut max_asym: f64 = 0.0;
    let mut max_sym: f64 = 0.0;
    for _ in 0..30 {
        let c = random_case(&mut rng);
        for (vi, (_, r)) in variants(&c.r).iter().enumerate() {
            let f = |z: &V11| energy_transported(z, &c.q, &c.f, r);
            // energy_transported at the base equals energy
            assert_eq!(f(&c.q), energy(&c.q, &c.f, r));
            let (g, h) = gradient_hessian(&c.q, &c.f, r);
            assert_eq!(g, gradient(&c.q, &c.f, r));
            assert_eq!(h, hessian(&c.q, &c.f, r));
            wg[vi].add(fd_gradient_best(&f, &c.q, &g, &HS_GRAD));
            wh[vi].add(fd_hessian_best(&f, &c.q, &h, &HS_HESS));
            max_sym = max_sym.max(rel(&h, &h.transpose()));
            if vi == 0 {
                // FD of the gradient at *re-based* states (frames transported to each FD point):
                // its derivative is H + (antisymmetric holonomy term), so only its symmetric
                // part equals H (sheet §2.3 rule / §1.6).
                let gr = |z: &V11| gradient(z, &transport_frames(&c.q, &c.f, z), r);
                let mut best = (f64::INFINITY, 0.0);
                for &hh in &HS_GRAD {
                    let mut gfd = M11::zeros();
                    for k in 0..11 {
                        let mut zp = c.q;
                        zp[k] += hh;
                        let mut zm = c.q;
                        zm[k] -= hh;
                        gfd.set_column(k, &((gr(&zp) - gr(&zm)) / (2.0 * hh)));
                    }
                    let e = rel(&h, &((gfd + gfd.transpose()) * 0.5));
                    if e < best.0 {
                        best = (e, hh);
                    }
                    if hh == 1e-5 {
                        max_asym = max_asym.max((gfd - gfd.transpose()).norm() / gfd.norm());
                    }
                }
                ws.add(best);
            }
        }
    }
    for w in &wg {
        w.check(1e-6);
    }
    for w in &wh {
        w.check(1e-6);
    }
    ws.check(1e-6);
    println!("[info] stencil: max |H-H^T|/|H| = {max_sym:.2e}; FD of re-based gradient: max |G-G^T|/|G| = {max_asym:.2e} (not symmetric, as the sheet predicts)");
    assert!(max_sym <= 1e-12);
    assert!(max_asym > 1e-3);
}

fn planar_rest(rng: &mut Rng) -> [Vector2<f64>; 3] {
    let p = Vector2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
    let a = rng.range(0.0, 2.0 * PI);
    let turn = rng.range(5.0, 120.0).to_radians() * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
    let m = p + Vector2::new(a.cos(), a.sin()) * rng.range(0.5, 1.5);
    let n = m + Vector2::new((a + turn).cos(), (a + turn).sin()) * rng.range(0.5, 1.5);
    [p, m, n]
}

#[test]
fn rest_and_stiffness_derivatives_vs_fd() {
    let mut rng = Rng::new(22);
    let mut wr = Worst::new("stencil d_gradient_d_rest");
    let mut wk = Worst::new("stencil d_gradient_d_stiffness");
    for _ in 0..30 {
        let c = random_case(&mut rng);
        let [p, m, n] = planar_rest(&mut rng);
        let bend = c.r.bend;
        let beta = c.r.beta;
        let an = d_gradient_d_rest(&c.q, &c.f, bend, beta, &p, &m, &n);
        let rv = SVector::<f64, 6>::new(p.x, p.y, m.x, m.y, n.x, n.y);
        let gfun = |v: &SVector<f64, 6>| {
            let r = rest_from_layout(
                &Vector2::new(v[0], v[1]),
                &Vector2::new(v[2], v[3]),
                &Vector2::new(v[4], v[5]),
                bend,
                beta,
            );
            gradient(&c.q, &c.f, &r)
        };
        wr.add(fd_jacobian_best(&gfun, &rv, &an, &HS_GRAD));
        let sv = SVector::<f64, 5>::new(bend[0][0], bend[0][1], bend[1][0], bend[1][1], beta);
        let gs = |v: &SVector<f64, 5>| {
            let mut r = c.r;
            r.bend = [[v[0], v[1]], [v[2], v[3]]];
            r.beta = v[4];
            gradient(&c.q, &c.f, &r)
        };
        wk.add(fd_jacobian_best(
            &gs,
            &sv,
            &d_gradient_d_stiffness(&c.q, &c.f, &c.r),
            &HS_GRAD,
        ));
    }
    wr.check(1e-6);
    wk.check(1e-6);
}

fn rigid(q: &V11, rot: &Matrix3<f64>, c: &Vector3<f64>) -> V11 {
    let mut out = *q;
    for k in 0..3 {
        let x = q.fixed_rows::<3>(4 * k).into_owned();
        out.fixed_rows_mut::<3>(4 * k).copy_from(&(rot * x + c));
    }
    out
}

#[test]
fn invariance_and_rigid_modes() {
    let mut rng = Rng::new(23);
    let (mut e_base, mut e_trial, mut mode_t, mut mode_r, mut mode_r_no_theta): (
        f64,
        f64,
        f64,
        f64,
        f64,
    ) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for _ in 0..30 {
        let c = random_case(&mut rng);
        let rot = exp_so3(&(rng.unit() * rng.range(0.5, 3.0)));
        let tr = rng.vec3() * 5.0;
        let q2 = rigid(&c.q, &rot, &tr);
        let f2 = StencilFrames {
            a1: [rot * c.f.a1[0], rot * c.f.a1[1]],
            m_ref: c.f.m_ref,
        };
        let e0 = energy(&c.q, &c.f, &c.r);
        e_base = e_base.max((energy(&q2, &f2, &c.r) - e0).abs() / e0);
        // off-base trial point
        let mut dq = V11::zeros();
        for k in 0..11 {
            dq[k] = rng.range(-0.05, 0.05);
        }
        let qt = c.q + dq;
        let qt2 = rigid(&qt, &rot, &tr);
        let et = energy_transported(&qt, &c.q, &c.f, &c.r);
        e_trial = e_trial.max((energy_transported(&qt2, &q2, &f2, &c.r) - et).abs() / et);
        // rigid modes
        let g = gradient(&c.q, &c.f, &c.r);
        let cv = rng.vec3();
        let w = rng.vec3();
        let (e0v, e1v) = edges(&c.q);
        let mut vt = V11::zeros();
        let mut vr = V11::zeros();
        for k in 0..3 {
            vt.fixed_rows_mut::<3>(4 * k).copy_from(&cv);
            let x = c.q.fixed_rows::<3>(4 * k).into_owned();
            vr.fixed_rows_mut::<3>(4 * k).copy_from(&w.cross(&x));
        }
        let mut vr_no = vr;
        vr_no[3] = 0.0;
        vr_no[7] = 0.0;
        vr[3] = w.dot(&e0v.normalize());
        vr[7] = w.dot(&e1v.normalize());
        mode_t = mode_t.max(g.dot(&vt).abs() / (g.norm() * vt.norm()));
        mode_r = mode_r.max(g.dot(&vr).abs() / (g.norm() * vr.norm()));
        mode_r_no_theta = mode_r_no_theta.max(g.dot(&vr_no).abs() / (g.norm() * vr_no.norm()));
        // translation is an exact null vector of H
        let h = hessian(&c.q, &c.f, &c.r);
        assert!((h * vt).norm() <= 1e-12 * h.norm() * vt.norm());
    }
    println!("[inv] stencil rigid motion: max rel dE at base {e_base:.2e}, at off-base trial {e_trial:.2e}");
    println!("[inv] stencil |g.v|/|g||v|: translation {mode_t:.2e}, rotation (with dtheta = w.t) {mode_r:.2e}, rotation without theta part {mode_r_no_theta:.2e}");
    assert!(e_base <= 1e-12 && e_trial <= 1e-12);
    assert!(mode_t <= 1e-13 && mode_r <= 1e-13);
    assert!(mode_r_no_theta > 1e-6);
}

#[test]
fn rest_state_is_stress_free() {
    let mut rng = Rng::new(24);
    for _ in 0..20 {
        let [p, m, n] = planar_rest(&mut rng);
        let r = rest_from_layout(&p, &m, &n, [[1.0, 2.0], [1.5, 0.7]], 0.8);
        let f = StencilFrames::from_layout(&p, &m, &n);
        assert!(f.m_ref.abs() < 1e-14);
        let mut q = V11::zeros();
        for (k, v) in [p, m, n].iter().enumerate() {
            q.fixed_rows_mut::<3>(4 * k)
                .copy_from(&Vector3::new(v.x, v.y, 0.0));
        }
        assert!(energy(&q, &f, &r) < 1e-28);
        assert!(gradient(&q, &f, &r).norm() < 1e-13);
        let phi = signed_angle(&(m - p).push(0.0), &(n - m).push(0.0), &Vector3::z());
        assert!((r.kappa_bar[0][0] - 2.0 * (phi / 2.0).tan()).abs() < 1e-12);
        // B1 is the in-plane stiffness: an in-plane bend of x_{i+1} only excites κ1.
        let loc = local(&q, &f);
        let dir = Vector3::z().cross(&(n - m).push(0.0).normalize());
        let mut dq = V11::zeros();
        dq.fixed_rows_mut::<3>(8).copy_from(&(dir * 1e-3));
        let loc2 = local(&(q + dq), &transport_frames(&q, &f, &(q + dq)));
        assert!((loc2.kappa[1][0] - loc.kappa[1][0]).abs() > 1e-4);
        assert!(loc2.kappa[1][1].abs() < 1e-12);
    }
}

/// Whole-rod frame update (frames::update_frames) agrees bit-for-bit with the per-stencil
/// transport used by the line search: E_{k+1}(z_{k+1}) = E_k(z_{k+1}).
#[test]
fn rod_update_matches_line_search_energy() {
    let mut rng = Rng::new(25);
    let n = 6;
    let mut x: Vec<Vector3<f64>> = vec![Vector3::zeros()];
    let mut t = rng.unit();
    for _ in 0..n {
        let ang = rng.range(0.2, 1.0);
        t = rng.at_angle(&t, ang);
        let last = *x.last().unwrap();
        x.push(last + t * rng.range(0.5, 1.5));
    }
    let theta: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
    let edges_of = |x: &Vec<Vector3<f64>>| (0..n).map(|j| x[j + 1] - x[j]).collect::<Vec<_>>();
    let e_old = edges_of(&x);
    let mut a1: Vec<Vector3<f64>> = e_old.iter().map(|e| rng.perp(&e.normalize())).collect();
    let mut m_ref: Vec<f64> = (1..n)
        .map(|i| {
            let (t0, t1) = (e_old[i - 1].normalize(), e_old[i].normalize());
            signed_angle(&parallel_transport(&t0, &t1, &a1[i - 1]), &a1[i], &t1)
                + 2.0 * PI * rng.int(-2, 2) as f64
        })
        .collect();
    let x_new: Vec<Vector3<f64>> = x.iter().map(|p| p + rng.vec3() * 0.1).collect();
    let e_new = edges_of(&x_new);
    let stencil = |x: &Vec<Vector3<f64>>, i: usize| {
        let mut q = V11::zeros();
        q.fixed_rows_mut::<3>(0).copy_from(&x[i - 1]);
        q[3] = theta[i - 1];
        q.fixed_rows_mut::<3>(4).copy_from(&x[i]);
        q[7] = theta[i];
        q.fixed_rows_mut::<3>(8).copy_from(&x[i + 1]);
        q
    };
    let r = StencilRest {
        kappa_bar: [[0.3, -0.2], [0.1, 0.4]],
        m_bar: 0.1,
        l_bar: 2.0,
        bend: [[1.0, 2.0], [1.0, 2.0]],
        beta: 0.8,
    };
    let ek: Vec<f64> = (1..n)
        .map(|i| {
            let f = StencilFrames {
                a1: [a1[i - 1], a1[i]],
                m_ref: m_ref[i - 1],
            };
            energy_transported(&stencil(&x_new, i), &stencil(&x, i), &f, &r)
        })
        .collect();
    let max_rot = crate::model::frames::max_tangent_rotation(&e_old, &e_new);
    let max_inc = update_frames(&e_old, &e_new, &mut a1, &mut m_ref);
    assert!(max_rot < PI / 4.0 && max_inc < PI / 2.0);
    for i in 1..n {
        let f = StencilFrames {
            a1: [a1[i - 1], a1[i]],
            m_ref: m_ref[i - 1],
        };
        let e1 = energy(&stencil(&x_new, i), &f, &r);
        assert_eq!(e1, ek[i - 1], "vertex {i}");
    }
}

/// The FD test has teeth: the "simplified" Hessians of sheet §2.7 fail it by orders of magnitude.
#[test]
fn simplified_hessians_fail_fd() {
    let mut rng = Rng::new(26);
    let d = d_matrix();
    let (mut e_noframe, mut e_frame1, mut e_gn): (f64, f64, f64) =
        (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for _ in 0..10 {
        let c = random_case(&mut rng);
        let loc = local(&c.q, &c.f);
        let mut ft = M8::zeros();
        for j in 0..2 {
            for k in 0..2 {
                let u = if k == 0 { loc.m2[j] } else { -loc.m1[j] };
                let blk =
                    (loc.kb * u.transpose() + u * loc.kb.transpose()) / (2.0 * loc.l[j] * loc.l[j]);
                let dk = loc.kappa[j][k] - c.r.kappa_bar[j][k];
                let mut v = ft.fixed_view_mut::<3, 3>(3 * j, 3 * j);
                v += blk * (c.r.bend[j][k] * dk / c.r.l_bar);
            }
        }
        let hm = loc.hess_m() * (2.0 * c.r.beta * (loc.m - c.r.m_bar) / c.r.l_bar);
        let h = hessian(&c.q, &c.f, &c.r);
        let f = |z: &V11| energy_transported(z, &c.q, &c.f, &c.r);
        let hn = h - d.transpose() * ft * d;
        let h1 = h + d.transpose() * ft * d;
        let hg = h - d.transpose() * hm * d;
        e_noframe = e_noframe.min(fd_hessian_best(&f, &c.q, &hn, &HS_HESS).0);
        e_frame1 = e_frame1.min(fd_hessian_best(&f, &c.q, &h1, &HS_HESS).0);
        e_gn = e_gn.min(fd_hessian_best(&f, &c.q, &hg, &HS_HESS).0);
    }
    println!("[teeth] smallest FD error over 10 cases: no kappa frame term {e_noframe:.2e}, frame term coefficient 1 {e_frame1:.2e}, Gauss-Newton twist {e_gn:.2e}");
    assert!(e_noframe > 1e-4 && e_frame1 > 1e-4 && e_gn > 1e-4);
}
