//! Developer tool: solve bundled designs and print the Newton history.
fn main() {
    for path in std::env::args().skip(1) {
        let text = std::fs::read_to_string(&path).unwrap();
        let d = kps::design::from_json(&text).unwrap();
        let mut s = kps::Scene::new(&d).unwrap();
        let set = kps::solve::newton::NewtonSettings::default();
        let (rep, res) = s.solve(&set, &mut kps::solve::newton::no_progress);
        let zmax = s
            .positions
            .iter()
            .map(|p| p[2])
            .fold(f64::NEG_INFINITY, f64::max);
        let zmin = s
            .positions
            .iter()
            .map(|p| p[2])
            .fold(f64::INFINITY, f64::min);
        println!("{path}: {:?} iters {} escapes {} res {:.2e} E {:.6e} stable {} λmin {:.3e} {:.1} ms z∈[{zmin:.3},{zmax:.3}] {}", res.as_ref().err().map(|e| e.kind), rep.iterations, rep.escapes, rep.residual, rep.energy, rep.stable, rep.min_eigenvalue, rep.seconds*1e3, rep.message);
        if std::env::var("HIST").is_ok() {
            for (i, h) in rep.history.iter().enumerate() {
                println!(
                    "  {i}: res {:.3e} E {:.9e} alpha {:.2e} mu {:.1e} {:?}",
                    h.residual, h.energy, h.alpha, h.regularization, h.kind
                );
            }
        }
    }
}
