//! Developer probe: deploy by continuation in the fabric pre-stretch (s from 1 to the design's).
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    let s0: f64 = std::env::args()
        .nth(3)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1.0);
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let target = d.membrane.as_ref().unwrap().stretch;
    let at = |t: f64| {
        let mut e = d.clone();
        e.membrane.as_mut().unwrap().stretch = s0 + (target - s0) * t;
        e
    };
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: 1000,
        coarse_start_vertices: 0,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let mut s = kps::Scene::new(&at(1.0 / n as f64)).unwrap();
    let mut total = 0;
    for k in 1..=n {
        if k > 1 {
            s.set_design(&at(k as f64 / n as f64)).unwrap();
        }
        let mut set = set.clone();
        if k < n {
            set.tolerance = std::env::var("KPS_TOL")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(1e-9);
        }
        let (r, res) = s.solve(&set, &mut kps::solve::newton::no_progress);
        total += r.iterations;
        if std::env::var("KPS_HIST").is_ok() && r.iterations > 20 {
            for (i, h) in r.history.iter().enumerate() {
                println!(
                    "  {i}: res {:.3e} E {:.10e} alpha {:.2e} mu {:.1e} {:?}",
                    h.residual, h.energy, h.alpha, h.regularization, h.kind
                );
            }
        }
        let zmax = s.positions.iter().map(|p| p[2].abs()).fold(0.0, f64::max);
        println!(
            "step {k}: s {:.4} {} it, {:?} E {:.6} zmax {:.3} stable {}",
            s0 + (target - s0) * k as f64 / n as f64,
            r.iterations,
            res.err().map(|e| e.kind),
            r.energy,
            zmax,
            r.stable
        );
    }
    println!(
        "total {total} iterations {:.3} s",
        t0.elapsed().as_secs_f64()
    );
}
