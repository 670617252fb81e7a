//! Developer tool: warm re-solve history after moving one control point.
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let cp: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0);
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: 1000,
        ..Default::default()
    };
    let (r, _) = s.solve(&set, &mut kps::solve::newton::no_progress);
    println!(
        "cold {} iterations {:.1} ms lmin {:.3e} E {:.6}",
        r.iterations,
        r.seconds * 1e3,
        r.min_eigenvalue,
        r.energy
    );
    if std::env::var("KPS_S").is_ok() {
        let t = std::time::Instant::now();
        s.sensitivity().unwrap();
        println!("S {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    }
    let mut p = d.parameters();
    // KPS_STEP: the move in mm (default 1), along x (negative: outward for cp 0 and 3).
    let step: f64 = std::env::var("KPS_STEP")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1.0);
    p[2 * cp] += step;
    let d2 = d.with_parameters(&p).unwrap();
    let t = std::time::Instant::now();
    s.set_design(&d2).unwrap();
    println!("set_design {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let before = s
        .solver
        .as_ref()
        .map(|x| x.factor_counts())
        .unwrap_or_default();
    let (r, res) = s.solve(&set, &mut kps::solve::newton::no_progress);
    let after = s
        .solver
        .as_ref()
        .map(|x| x.factor_counts())
        .unwrap_or_default();
    println!(
        "warm {:?} {} iterations {:.1} ms, {} factorizations ({} not positive definite)",
        res.err().map(|e| e.kind),
        r.iterations,
        r.seconds * 1e3,
        after.calls - before.calls,
        after.failed - before.failed
    );
    let reps: usize = std::env::var("KPS_REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    // Alternate back and forth (KPS_REPEAT edits): profiles of the warm path alone.
    for k in 0..reps {
        let dk = if k % 2 == 0 { d.clone() } else { d2.clone() };
        let t = std::time::Instant::now();
        s.set_design(&dk).unwrap();
        let t1 = t.elapsed().as_secs_f64() * 1e3;
        let (r, _) = s.solve(&set, &mut kps::solve::newton::no_progress);
        println!(
            "repeat {k}: set_design {t1:.1} ms, solve {} it {:.1} ms",
            r.iterations,
            r.seconds * 1e3
        );
    }
    for (i, h) in r.history.iter().enumerate() {
        println!(
            "  {i}: res {:.3e} E {:.12e} alpha {:.2e} mu {:.1e}",
            h.residual, h.energy, h.alpha, h.regularization
        );
    }
}
