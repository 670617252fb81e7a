//! Developer probe: run N Newton iterations of a design from flat (for profiling).
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let n: u32 = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20);
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: n,
        coarse_start_vertices: if std::env::var("KPS_DIRECT").is_ok() {
            0
        } else {
            std::env::var("KPS_COARSE")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(kps::solve::newton::NewtonSettings::default().coarse_start_vertices)
        },
        projected_step_mu: std::env::var("KPS_PMU")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1e-2),
        escape_residual: std::env::var("KPS_ESC")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(kps::solve::newton::NewtonSettings::default().escape_residual),
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let (r, _) = s.solve(&set, &mut kps::solve::newton::no_progress);
    let mut hash: u64 = 0xcbf29ce484222325;
    for p in &s.positions {
        for v in p {
            hash = (hash ^ v.to_bits()).wrapping_mul(0x100000001b3);
        }
    }
    println!("positions hash {hash:016x}, energy {:.17e}", r.energy);
    if std::env::var("KPS_STALL").is_ok() {
        // Smallest relative energy fall over any 20- and 40-iterate window of one level
        // (coarse levels excluded), and the residual at the window's start.
        let h = &r.history[r.coarse_records..];
        for w in [20usize, 40] {
            let mut worst = (f64::INFINITY, 0usize, 0.0);
            for i in 0..h.len().saturating_sub(w) {
                let e0 = h[i].energy;
                let lo = h[i..=i + w]
                    .iter()
                    .map(|x| x.energy)
                    .fold(f64::INFINITY, f64::min);
                let fall = (e0 - lo) / e0.abs();
                if fall < worst.0 {
                    worst = (fall, i, h[i].residual);
                }
            }
            println!(
                "stall window {w}: least fall {:.2e} at {} (residual {:.1e}) of {}",
                worst.0,
                worst.1,
                worst.2,
                h.len()
            );
        }
    }
    if std::env::var("KPS_MSG").is_ok() {
        println!("{}", r.message);
    }
    for (i, h) in r
        .history
        .iter()
        .enumerate()
        .take(if std::env::var("KPS_HIST").is_ok() {
            usize::MAX
        } else {
            0
        })
    {
        println!(
            "  {i}: res {:.3e} E {:.10e} alpha {:.2e} mu {:.1e} {:?}",
            h.residual, h.energy, h.alpha, h.regularization, h.kind
        );
    }
    if let Some(sol) = s.solver.as_ref() {
        let c = sol.factor_counts();
        println!(
            "fine-level factorizations {} ({} not positive definite)",
            c.calls, c.failed
        );
    }
    println!(
        "{} iterations in {:.3} s ({:.1} ms each), residual {:.3e}",
        r.iterations,
        t.elapsed().as_secs_f64(),
        1e3 * t.elapsed().as_secs_f64() / r.iterations.max(1) as f64,
        r.residual
    );
}
