//! Cross-section and material stiffnesses from widths (DESIGN.md §5): stretch EA, anisotropic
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
}
