//! Cross-section and material stiffnesses from widths (docs/DESIGN.md §5): stretch EA, anisotropic
//! bending (in-plane B1 = E w_n w_b³/12, out-of-plane B2 = E w_b w_n³/12), St-Venant twist GJ.

/// St-Venant torsion constant of a solid a × b rectangle (a ≥ b), the classical series
/// approximation J = a b³ (1/3 − 0.21 (b/a)(1 − b⁴/(12 a⁴))) (Roark, Table 10.7), good to
/// better than 0.5% for every aspect ratio.
pub fn torsion_constant(w1: f64, w2: f64) -> f64 {
    let (a, b) = if w1 >= w2 { (w1, w2) } else { (w2, w1) };
    let r = b / a;
    a * b * b * b * (1.0 / 3.0 - 0.21 * r * (1.0 - r.powi(4) / 12.0))
}

/// Stiffnesses of one rod edge of normal width `wn` (thickness, out of plane) and binormal
/// width `wb` (in plane).
/// Partial derivatives (∂J/∂w1, ∂J/∂w2) of [`torsion_constant`]. With J = a b³ f(r), r = b/a,
/// f(r) = 1/3 − 0.21 r + 0.0175 r⁵: ∂J/∂a = b³ (f − r f′), ∂J/∂b = b² (3 a f + b f′),
/// f′ = −0.21 + 0.0875 r⁴. At a square section (w1 = w2) J has a kink (the series is not smooth
/// there); the derivative of the branch w1 ≥ w2 is returned.
pub fn torsion_constant_gradient(w1: f64, w2: f64) -> (f64, f64) {
    let swap = w1 < w2;
    let (a, b) = if swap { (w2, w1) } else { (w1, w2) };
    let r = b / a;
    let f = 1.0 / 3.0 - 0.21 * r + 0.0175 * r.powi(5);
    let fp = -0.21 + 0.0875 * r.powi(4);
    let da = b * b * b * (f - r * fp);
    let db = b * b * (3.0 * a * f + b * fp);
    if swap {
        (db, da)
    } else {
        (da, db)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Axial stiffness EA (N).
    pub ea: f64,
    /// (B1, B2): in-plane and out-of-plane bending stiffness (N·mm²).
    pub bend: [f64; 2],
    /// Torsional stiffness GJ (N·mm²).
    pub gj: f64,
}

impl Section {
    pub fn new(young: f64, poisson: f64, wn: f64, wb: f64) -> Section {
        let g = young / (2.0 * (1.0 + poisson));
        Section {
            ea: young * wn * wb,
            bend: [
                young * wn * wb.powi(3) / 12.0,
                young * wb * wn.powi(3) / 12.0,
            ],
            gj: g * torsion_constant(wn, wb),
        }
    }

    /// (∂/∂wn, ∂/∂wb) of every stiffness (sensitivity, docs/DESIGN.md §6): EA = E wn wb,
    /// B1 = E wn wb³/12, B2 = E wb wn³/12, GJ = G J(wn, wb).
    pub fn width_derivatives(young: f64, poisson: f64, wn: f64, wb: f64) -> (Section, Section) {
        let g = young / (2.0 * (1.0 + poisson));
        let (jn, jb) = torsion_constant_gradient(wn, wb);
        (
            Section {
                ea: young * wb,
                bend: [young * wb.powi(3) / 12.0, young * wb * wn * wn / 4.0],
                gj: g * jn,
            },
            Section {
                ea: young * wn,
                bend: [young * wn * wb * wb / 4.0, young * wn.powi(3) / 12.0],
                gj: g * jb,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn torsion_constant_limits() {
        // Square: J = 0.1406 a⁴ (Roark); thin strip: J → a b³ / 3.
        assert!((torsion_constant(1.0, 1.0) / 0.1406 - 1.0).abs() < 5e-3);
        assert!((torsion_constant(100.0, 1.0) / (100.0 / 3.0) - 1.0).abs() < 7e-3);
        assert_eq!(torsion_constant(2.0, 0.5), torsion_constant(0.5, 2.0));
    }

    #[test]
    fn width_derivatives_match_central_differences() {
        let (e, nu) = (3310.0, 0.36);
        // Both orderings of the widths (the torsion series swaps its arguments).
        for &(wn, wb) in &[(0.6, 3.0), (2.0, 0.7), (0.3, 0.31)] {
            let (dn, db) = Section::width_derivatives(e, nu, wn, wb);
            let h = 1e-6;
            let fd = |a: Section, b: Section| Section {
                ea: (a.ea - b.ea) / (2.0 * h),
                bend: [
                    (a.bend[0] - b.bend[0]) / (2.0 * h),
                    (a.bend[1] - b.bend[1]) / (2.0 * h),
                ],
                gj: (a.gj - b.gj) / (2.0 * h),
            };
            let fn_ = fd(
                Section::new(e, nu, wn + h, wb),
                Section::new(e, nu, wn - h, wb),
            );
            let fb = fd(
                Section::new(e, nu, wn, wb + h),
                Section::new(e, nu, wn, wb - h),
            );
            for (x, y) in [(dn, fn_), (db, fb)] {
                for (a, b) in [
                    (x.ea, y.ea),
                    (x.bend[0], y.bend[0]),
                    (x.bend[1], y.bend[1]),
                    (x.gj, y.gj),
                ] {
                    // Central differences of a smooth function: O(h²) truncation, round-off
                    // ~1e-16/h relative.
                    assert!((a - b).abs() <= 1e-7 * b.abs().max(1e-12), "{a} vs {b}");
                }
            }
        }
    }
}
