//! Developer experiment: stretch continuation.
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let stages: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(10);
    let text = std::fs::read_to_string(&path).unwrap();
    let d = kps::design::from_json(&text).unwrap();
    let s_final = d.membrane.as_ref().unwrap().stretch;
    let mut sc = kps::Scene::new(&d).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: 100,
        ..Default::default()
    };
    let mut total = 0;
    let t = std::time::Instant::now();
    for k in 1..=stages {
        let s = 1.0 + (s_final - 1.0) * k as f64 / stages as f64;
        let layout = sc.layout.clone();
        sc.model.set_fabric_stretch(&layout, s);
        let (rep, res) = sc.solve(&set, &mut kps::solve::newton::no_progress);
        total += rep.iterations;
        let zmax = sc.positions.iter().map(|p| p[2].abs()).fold(0.0, f64::max);
        println!(
            "s {s:.3}: {:?} iters {} escapes {} res {:.2e} stable {} |z|max {zmax:.2}",
            res.err().map(|e| e.kind),
            rep.iterations,
            rep.escapes,
            rep.residual,
            rep.stable
        );
    }
    println!(
        "total iterations {total} in {:.1} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
}
