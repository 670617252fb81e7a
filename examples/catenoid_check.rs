//! Developer check: catenoid film area and profile against the analytic catenary.
fn main() {
    let text = std::fs::read_to_string("designs/catenoid.json").unwrap();
    let d = kps::design::from_json(&text).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let (rep, res) = s.solve(
        &kps::solve::newton::NewtonSettings::default(),
        &mut kps::solve::newton::no_progress,
    );
    let p = &s.positions;
    let mut area = 0.0;
    for t in s.triangles() {
        let a = nalgebra::Vector3::from(p[t[0]]);
        let b = nalgebra::Vector3::from(p[t[1]]);
        let c = nalgebra::Vector3::from(p[t[2]]);
        area += 0.5 * (b - a).cross(&(c - a)).norm();
    }
    let (c, z0) = (46.0771, 64.9741);
    let mut maxdev: f64 = 0.0;
    for (v, _) in p.iter().enumerate().skip(s.rod_vertex_count()) {
        let r = (p[v][0].powi(2) + p[v][1].powi(2)).sqrt();
        let rr = c * ((p[v][2] - z0) / c).cosh();
        maxdev = maxdev.max((r - rr).abs());
    }
    println!(
        "{:?} iters {} area {area:.3} (24980.92, rel {:.2e}) max radial dev {maxdev:.4} mm",
        res.err().map(|e| e.kind),
        rep.iterations,
        area / 24980.92 - 1.0
    );
}
