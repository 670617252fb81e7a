//! Developer probe: where do two cold solves of nearly equal designs part? Scales the rod
//! modulus by 1 + eps (the mesh stays the same), solves both, and prints the first iterations
//! whose energies differ, with the step kinds. Usage: branch_trace design.json [eps]
fn main() {
    let path = std::env::args().nth(1).expect("design path");
    let eps: f64 = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1e-9);
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let set = kps::solve::newton::NewtonSettings::default();
    let run = |f: f64| {
        let mut e = d.clone();
        match std::env::var("KPS_WHAT").as_deref() {
            Ok("stretch") => {
                let m = e.membrane.as_mut().unwrap();
                m.stretch = 1.0 + (m.stretch - 1.0) * f
            }
            _ => e.rod_material.young *= f,
        }
        let steps: usize = std::env::var("KPS_CONT")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1);
        let target = e.membrane.as_ref().unwrap().stretch;
        let at = |k: usize| {
            let mut g = e.clone();
            g.membrane.as_mut().unwrap().stretch = 1.0 + (target - 1.0) * k as f64 / steps as f64;
            g
        };
        let mut s = kps::Scene::new(&at(1)).unwrap();
        let mut r = s.solve(&set, &mut kps::solve::newton::no_progress).0;
        let mut total = r.iterations;
        for k in 2..=steps {
            s.set_design(&at(k)).unwrap();
            r = s.solve(&set, &mut kps::solve::newton::no_progress).0;
            total += r.iterations;
        }
        if steps > 1 {
            println!(
                "continuation: {total} iterations in all, E {:.10}, stable {}",
                r.energy, r.stable
            );
        }
        let z: Vec<f64> = s.positions.iter().flatten().copied().collect();
        (r, z, s.layout.len())
    };
    let (a, za, na) = run(1.0);
    for f in [1.0 + eps, 1.0 - eps] {
        let (b, zb, nb) = run(f);
        let dist = if na == nb {
            let part = vec![0; na];
            kps::align::aligned_distance_by_part(&zb, &za, &part).0
        } else {
            f64::NAN
        };
        println!(
            "factor {f}: E {:.10} vs {:.10}, {} vs {} iterations, vertices {na}/{nb}, rms {dist:.3e} mm",
            b.energy, a.energy, b.iterations, a.iterations
        );
        let mut shown = 0;
        for (i, (x, y)) in a.history.iter().zip(&b.history).enumerate() {
            let rel = (x.energy - y.energy).abs() / x.energy.abs().max(1e-30);
            if rel > 1e-7 || x.kind != y.kind || shown > 0 {
                println!(
                    "  {i}: dE/E {rel:.2e} | {:?} a {:.3e} mu {:.1e} res {:.2e} | {:?} a {:.3e} mu {:.1e} res {:.2e}",
                    x.kind, x.alpha, x.regularization, x.residual, y.kind, y.alpha, y.regularization, y.residual
                );
                shown += 1;
                if shown > 8 {
                    break;
                }
            }
        }
    }
}
