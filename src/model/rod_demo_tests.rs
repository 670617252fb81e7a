//! Whole-rod demos (tests only, may allocate): a Newton cantilever solve with the §1.6 loop
//! (E_k line search, step limit, time-parallel accept) and the clamped–clamped Euler buckling
//! load from the exact Hessian (sheet §5).
use crate::model::frames::{init_frames_from_layout, max_tangent_rotation, update_frames};
use crate::model::rod_bend_twist::{self as bend_twist, StencilFrames, StencilRest, V11};
use crate::model::rod_stretch::{self as stretch, StretchParams};
use nalgebra::{DMatrix, DVector, Vector2, Vector3};

struct Rod {
    rest: Vec<Vector2<f64>>,
    ks: f64,
    bend: [f64; 2],
    beta: f64,
    load: Vector3<f64>,
}

impl Rod {
    fn n(&self) -> usize {
        self.rest.len() - 1
    }
    fn x(z: &DVector<f64>, k: usize) -> Vector3<f64> {
        Vector3::new(z[4 * k], z[4 * k + 1], z[4 * k + 2])
    }
    fn edges(&self, z: &DVector<f64>) -> Vec<Vector3<f64>> {
        (0..self.n())
            .map(|j| Rod::x(z, j + 1) - Rod::x(z, j))
            .collect()
    }
    fn stencil(z: &DVector<f64>, i: usize) -> V11 {
        V11::from_fn(|r, _| z[4 * (i - 1) + r])
    }
    fn srest(&self, i: usize) -> StencilRest {
        bend_twist::rest_from_layout(
            &self.rest[i - 1],
            &self.rest[i],
            &self.rest[i + 1],
            [self.bend, self.bend],
            self.beta,
        )
    }
    fn sp(&self, j: usize) -> StretchParams {
        StretchParams {
            ks: self.ks,
            rest_len: (self.rest[j + 1] - self.rest[j]).norm(),
        }
    }
    /// Line-search energy E_k(z_trial) with frames transported from z_base.
    fn energy_k(
        &self,
        zt: &DVector<f64>,
        zb: &DVector<f64>,
        a1: &[Vector3<f64>],
        m_ref: &[f64],
    ) -> f64 {
        let n = self.n();
        let mut e = -self.load.dot(&Rod::x(zt, n));
        for j in 0..n {
            e += stretch::energy(&self.sp(j), &Rod::x(zt, j), &Rod::x(zt, j + 1));
        }
        for i in 1..n {
            let f = StencilFrames {
                a1: [a1[i - 1], a1[i]],
                m_ref: m_ref[i - 1],
            };
            e += bend_twist::energy_transported(
                &Rod::stencil(zt, i),
                &Rod::stencil(zb, i),
                &f,
                &self.srest(i),
            );
        }
        e
    }
    fn grad_hess(
        &self,
        z: &DVector<f64>,
        a1: &[Vector3<f64>],
        m_ref: &[f64],
    ) -> (DVector<f64>, DMatrix<f64>) {
        let n = self.n();
        let nd = 4 * n + 3;
        let mut g = DVector::zeros(nd);
        let mut h = DMatrix::zeros(nd, nd);
        for a in 0..3 {
            g[4 * n + a] -= self.load[a];
        }
        for j in 0..n {
            let (x0, x1) = (Rod::x(z, j), Rod::x(z, j + 1));
            let gs = stretch::gradient(&self.sp(j), &x0, &x1);
            let hs = stretch::hessian(&self.sp(j), &x0, &x1);
            let idx = |r: usize| if r < 3 { 4 * j + r } else { 4 * j + 4 + r - 3 };
            for r in 0..6 {
                g[idx(r)] += gs[r];
                for c in 0..6 {
                    h[(idx(r), idx(c))] += hs[(r, c)];
                }
            }
        }
        for i in 1..n {
            let f = StencilFrames {
                a1: [a1[i - 1], a1[i]],
                m_ref: m_ref[i - 1],
            };
            let (gb, hb) = bend_twist::gradient_hessian(&Rod::stencil(z, i), &f, &self.srest(i));
            let o = 4 * (i - 1);
            for r in 0..11 {
                g[o + r] += gb[r];
                for c in 0..11 {
                    h[(o + r, o + c)] += hb[(r, c)];
                }
            }
        }
        (g, h)
    }
    fn rest_state(&self) -> (DVector<f64>, Vec<Vector3<f64>>, Vec<f64>) {
        let n = self.n();
        let mut z = DVector::zeros(4 * n + 3);
        for (k, r) in self.rest.iter().enumerate() {
            z[4 * k] = r.x;
            z[4 * k + 1] = r.y;
        }
        let mut a1 = vec![Vector3::zeros(); n];
        let mut m_ref = vec![0.0; n - 1];
        init_frames_from_layout(&self.rest, &mut a1, &mut m_ref);
        (z, a1, m_ref)
    }
}

fn submatrix(h: &DMatrix<f64>, free: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(free.len(), free.len(), |r, c| h[(free[r], free[c])])
}

#[test]
fn newton_cantilever() {
    // sheet §5: n = 20, length 1, planar rest arc of radius 0.8, B = (1, 2), β = 0.8, k_s = 1e3,
    // clamp x0, θ0, x1; tip load (0, 0.5, 4).
    let n = 20;
    let rad = 0.8;
    let rest: Vec<Vector2<f64>> = (0..=n)
        .map(|k| {
            let s = k as f64 / n as f64;
            Vector2::new(rad * (s / rad).sin(), rad * (1.0 - (s / rad).cos()))
        })
        .collect();
    let rod = Rod {
        rest,
        ks: 1e3,
        bend: [1.0, 2.0],
        beta: 0.8,
        load: Vector3::new(0.0, 0.5, 4.0),
    };
    let (mut z, mut a1, mut m_ref) = rod.rest_state();
    let fixed = [0, 1, 2, 3, 4, 5, 6];
    let free: Vec<usize> = (0..z.len()).filter(|i| !fixed.contains(i)).collect();
    let mut history = Vec::new();
    let mut iters = 0;
    for it in 0..100 {
        let (g, h) = rod.grad_hess(&z, &a1, &m_ref);
        let gf = DVector::from_fn(free.len(), |r, _| g[free[r]]);
        history.push(gf.norm());
        if gf.norm() < 1e-9 {
            iters = it;
            break;
        }
        let hf = submatrix(&h, &free);
        let mut mu = 0.0;
        let pf = loop {
            let m = &hf + DMatrix::identity(free.len(), free.len()) * mu;
            if let Some(ch) = m.cholesky() {
                break ch.solve(&(-&gf));
            }
            mu = if mu == 0.0 {
                1e-6 * hf.diagonal().amax()
            } else {
                mu * 10.0
            };
        };
        let mut p = DVector::zeros(z.len());
        for (r, &i) in free.iter().enumerate() {
            p[i] = pf[r];
        }
        // step limit (§1.6 item 5): tangent rotation ≤ π/4
        let e_old = rod.edges(&z);
        let mut alpha = 1.0;
        while max_tangent_rotation(&e_old, &rod.edges(&(&z + &p * alpha)))
            > std::f64::consts::FRAC_PI_4
        {
            alpha *= 0.5;
        }
        // Armijo on E_k with slope g·p
        let e0 = rod.energy_k(&z, &z, &a1, &m_ref);
        let slope = g.dot(&p);
        assert!(slope < 0.0);
        while rod.energy_k(&(&z + &p * alpha), &z, &a1, &m_ref) > e0 + 1e-4 * alpha * slope {
            alpha *= 0.5;
            assert!(alpha > 1e-12);
        }
        let z_new = &z + &p * alpha;
        let ek_new = rod.energy_k(&z_new, &z, &a1, &m_ref);
        let inc = update_frames(&e_old, &rod.edges(&z_new), &mut a1, &mut m_ref);
        assert!(inc < std::f64::consts::FRAC_PI_2);
        z = z_new;
        // E_{k+1}(z_{k+1}) == E_k(z_{k+1}) bit-for-bit
        assert_eq!(rod.energy_k(&z, &z, &a1, &m_ref), ek_new);
    }
    println!("[newton] cantilever (sheet §5 setup): converged in {iters} iterations; |g| history:");
    println!(
        "[newton]   {}",
        history
            .iter()
            .map(|v| format!("{v:.1e}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    assert!(
        iters > 0 && iters <= 25,
        "did not converge quickly: {iters}"
    );
    // quadratic tail: last ratios
    let k = history.len();
    assert!(history[k - 1] < 1e-9 && history[k - 2] < 1e-3);
    // stability verdict at the equilibrium: the clamped Hessian is positive definite
    let (_, h) = rod.grad_hess(&z, &a1, &m_ref);
    let lmin = submatrix(&h, &free).symmetric_eigenvalues().min();
    println!("[newton]   lambda_min (clamped, exact Hessian) at equilibrium = {lmin:.4}");
    assert!(lmin > 0.0);
}

#[test]
fn euler_clamped_clamped() {
    // straight rod, n = 30, L = 1, B = (1, 1): the clamp fixes both end edges (x0, x1, θ0 and
    // x_{n−1}, x_n, θ^{n−1}); prestress by compressing every edge to ℓ = ℓ̄(1 − P/k_s).
    let n = 30;
    let rest: Vec<Vector2<f64>> = (0..=n)
        .map(|k| Vector2::new(k as f64 / n as f64, 0.0))
        .collect();
    let pc = 4.0 * std::f64::consts::PI.powi(2);
    let crossing = |ks: f64| {
        let lmin = |ratio: f64| {
            let rod = Rod {
                rest: rest.clone(),
                ks,
                bend: [1.0, 1.0],
                beta: 0.8,
                load: Vector3::zeros(),
            };
            let (mut z, a1, m_ref) = rod.rest_state();
            let s = 1.0 - ratio * pc / ks;
            for k in 0..=n {
                z[4 * k] *= s;
            }
            let (g, h) = rod.grad_hess(&z, &a1, &m_ref);
            let fixed: Vec<usize> = (0..7).chain(4 * (n - 1)..4 * n + 3).collect();
            let free: Vec<usize> = (0..z.len()).filter(|i| !fixed.contains(i)).collect();
            let gf = free.iter().map(|&i| g[i].abs()).fold(0.0, f64::max);
            assert!(
                gf < 1e-9 * ks,
                "straight compressed rod must be an equilibrium: {gf}"
            );
            submatrix(&h, &free).symmetric_eigenvalues().min()
        };
        let (mut lo, mut hi) = (0.9, 1.3);
        assert!(lmin(lo) > 0.0 && lmin(hi) < 0.0);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if lmin(mid) > 0.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        lo
    };
    let pred = (n as f64 / (n as f64 - 1.0)).powi(2);
    // discrete correction for a chain of n−1 effective links: sin²(k/2)/(k/2)², k = 2π/(n−1)
    let k = 2.0 * std::f64::consts::PI / (n as f64 - 1.0);
    let disc = pred * ((k / 2.0).sin() / (k / 2.0)).powi(2);
    for ks in [1e7, 1e4] {
        let c = crossing(ks);
        println!("[euler] clamped-clamped n={n}, k_s={ks:.0e}: lambda_min crosses 0 at P/P_c = {c:.5}; (n/(n-1))^2 = {pred:.5}, with discrete-chain factor {disc:.5}; sheet: 1.0705");
        assert!((c - pred).abs() < 6e-3);
    }
    // inextensible limit: the exact discrete value
    assert!((crossing(1e7) - disc).abs() < 1e-4);
}
