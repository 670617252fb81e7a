//! Deterministic test helpers: xorshift PRNG, random geometry, finite differences.
use nalgebra::{SMatrix, SVector, Vector3};

pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        let mut r = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
        for _ in 0..10 {
            r.next_u64();
        }
        r
    }
    pub fn next_u64(&mut self) -> u64 {
        // xorshift64*
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// uniform in [0,1)
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    pub fn int(&mut self, a: i64, b: i64) -> i64 {
        a + (self.next_u64() % ((b - a + 1) as u64)) as i64
    }
    pub fn vec3(&mut self) -> Vector3<f64> {
        Vector3::new(
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
            self.range(-1.0, 1.0),
        )
    }
    pub fn unit(&mut self) -> Vector3<f64> {
        loop {
            let v = self.vec3();
            let n = v.norm();
            if n > 0.1 && n < 1.0 {
                return v / n;
            }
        }
    }
    /// random unit vector perpendicular to unit t
    pub fn perp(&mut self, t: &Vector3<f64>) -> Vector3<f64> {
        loop {
            let v = self.unit();
            let p = v - t * v.dot(t);
            if p.norm() > 0.2 {
                return p.normalize();
            }
        }
    }
    /// unit vector at angle `phi` from unit `t` (random azimuth)
    pub fn at_angle(&mut self, t: &Vector3<f64>, phi: f64) -> Vector3<f64> {
        let p = self.perp(t);
        (t * phi.cos() + p * phi.sin()).normalize()
    }
}

pub fn rel<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).norm() / b.norm().max(1e-300)
}

/// Central-difference gradient of `f` at `x` with step `h`: the one finite-difference
/// gradient of the model tests.
pub fn fd_gradient_at<const N: usize>(
    f: &dyn Fn(&SVector<f64, N>) -> f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let mut fd = SVector::<f64, N>::zeros();
    for i in 0..N {
        let mut xp = *x;
        xp[i] += h;
        let mut xm = *x;
        xm[i] -= h;
        fd[i] = (f(&xp) - f(&xm)) / (2.0 * h);
    }
    fd
}

/// Central-difference Jacobian of a vector function at `p` with step `h` (the one of the
/// model tests).
pub fn fd_jacobian_at<const N: usize, const M: usize>(
    f: &dyn Fn(&SVector<f64, M>) -> SVector<f64, N>,
    p: &SVector<f64, M>,
    h: f64,
) -> SMatrix<f64, N, M> {
    let mut fd = SMatrix::<f64, N, M>::zeros();
    for k in 0..M {
        let mut pp = *p;
        pp[k] += h;
        let mut pm = *p;
        pm[k] -= h;
        fd.set_column(k, &((f(&pp) - f(&pm)) / (2.0 * h)));
    }
    fd
}

/// Central-difference gradient of `f` at `x`; returns the best relative error against `g` over
/// the step sizes `hs`, and that step.
pub fn fd_gradient_best<const N: usize>(
    f: &dyn Fn(&SVector<f64, N>) -> f64,
    x: &SVector<f64, N>,
    g: &SVector<f64, N>,
    hs: &[f64],
) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for &h in hs {
        let e = rel(g, &fd_gradient_at(f, x, h));
        if e < best.0 {
            best = (e, h);
        }
    }
    best
}

/// Hessian by second central differences of the energy; best relative (Frobenius) error over `hs`.
pub fn fd_hessian_best<const N: usize>(
    f: &dyn Fn(&SVector<f64, N>) -> f64,
    x: &SVector<f64, N>,
    h_an: &SMatrix<f64, N, N>,
    hs: &[f64],
) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for &h in hs {
        let mut fd = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            for j in i..N {
                let ev = |si: f64, sj: f64| {
                    let mut y = *x;
                    y[i] += si * h;
                    y[j] += sj * h;
                    f(&y)
                };
                let v =
                    (ev(1.0, 1.0) - ev(1.0, -1.0) - ev(-1.0, 1.0) + ev(-1.0, -1.0)) / (4.0 * h * h);
                fd[(i, j)] = v;
                fd[(j, i)] = v;
            }
        }
        let e = rel(h_an, &fd);
        if e < best.0 {
            best = (e, h);
        }
    }
    best
}

/// Central-difference Jacobian of a vector function, best relative error over `hs`.
pub fn fd_jacobian_best<const N: usize, const M: usize>(
    f: &dyn Fn(&SVector<f64, M>) -> SVector<f64, N>,
    p: &SVector<f64, M>,
    j_an: &SMatrix<f64, N, M>,
    hs: &[f64],
) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for &h in hs {
        let e = rel(j_an, &fd_jacobian_at(f, p, h));
        if e < best.0 {
            best = (e, h);
        }
    }
    best
}

pub const HS_GRAD: [f64; 4] = [1e-4, 1e-5, 1e-6, 1e-7];
pub const HS_HESS: [f64; 4] = [1e-3, 5e-4, 2e-4, 1e-4];

/// Summary line printer: worst-case (over configurations) of best-over-h errors.
pub struct Worst {
    pub name: &'static str,
    pub worst: f64,
    pub h: f64,
}
impl Worst {
    pub fn new(name: &'static str) -> Self {
        Worst {
            name,
            worst: 0.0,
            h: 0.0,
        }
    }
    pub fn add(&mut self, (e, h): (f64, f64)) {
        if e > self.worst {
            self.worst = e;
            self.h = h;
        }
    }
    pub fn check(&self, tol: f64) {
        println!(
            "[FD] {:<48} worst rel err {:.3e} (at its best h = {:.0e})",
            self.name, self.worst, self.h
        );
        assert!(
            self.worst <= tol,
            "{}: {:e} > {:e}",
            self.name,
            self.worst,
            tol
        );
    }
}
