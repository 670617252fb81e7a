//! Developer probe: stretch compensation s → s + Δs of one design. Per Δs: the first-order
//! prediction against the warm re-solve (iterations, RMS change after rigid alignment),
//! bare and compensated; with KPS_FULL also the library's nonlinear compensation to s + 0.1.
fn rms(x: &[f64], x0: &[f64]) -> f64 {
    let a = kps::align::aligned(x, x0);
    let n = x0.len() / 3;
    (a.iter()
        .zip(x0)
        .map(|(p, q)| (p - q) * (p - q))
        .sum::<f64>()
        / n as f64)
        .sqrt()
}
fn flat(s: &kps::Scene) -> Vec<f64> {
    s.positions.iter().flatten().copied().collect()
}
fn main() {
    let path = std::env::args().nth(1).expect("design path");
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let set = kps::solve::newton::NewtonSettings::default();
    let no = &mut kps::solve::newton::no_progress;
    let t = std::time::Instant::now();
    let (r, res) = s.solve(&set, no);
    println!(
        "cold: {} it, {:.2} s, {:?}",
        r.iterations,
        t.elapsed().as_secs_f64(),
        res.is_ok()
    );
    let (d0, st0) = (s.design.clone(), s.state.clone());
    let x0 = flat(&s);
    let s0 = d.membrane.as_ref().map_or(1.0, |m| m.stretch);
    let steps: Vec<f64> = std::env::args()
        .skip(2)
        .filter_map(|a| a.parse().ok())
        .collect();
    for ds in steps {
        let fo = kps::inverse::stretch::first_order(&mut s, s0 + ds).unwrap();
        let bare = kps::design::edit::set_stretch(&d0, s0 + ds).unwrap();
        for (name, dd) in [("bare", &bare), ("comp", &fo.design)] {
            s.restore(&d0, st0.clone(), true).unwrap();
            s.set_design(dd).unwrap();
            let t = std::time::Instant::now();
            let (r, res) = s.solve(&set, no);
            println!(
                "ds {ds}: {name}: predicted {:.4} mm (max dw/w {:.3}), re-solved {:.4} mm in {} it {:.2} s ok {} E {:.6}",
                if name == "bare" { fo.predicted_uncompensated } else { fo.predicted_compensated },
                fo.max_relative_width_change,
                rms(&flat(&s), &x0),
                r.iterations,
                t.elapsed().as_secs_f64(),
                res.is_ok(),
                r.energy
            );
        }
        s.restore(&d0, st0.clone(), true).unwrap();
    }
    // KPS_CONT="h1:until1,h2:until2,…": continuation steps of h1 up to s0 + until1, then h2 …
    if let Ok(plan) = std::env::var("KPS_CONT") {
        let mut sk = s0;
        for seg in plan.split(',') {
            let (h, until) = seg.split_once(':').unwrap();
            let (h, until): (f64, f64) = (h.parse().unwrap(), until.parse().unwrap());
            while sk < s0 + until - 1e-12 {
                sk += h;
                let xp = flat(&s);
                let fo = kps::inverse::stretch::first_order(&mut s, sk).unwrap();
                s.set_design(&fo.design).unwrap();
                let t = std::time::Instant::now();
                let (r, res) = s.solve(&set, no);
                println!(
                    "cont {sk:.4}: predicted {:.4}, change vs x0 {:.4} mm, step moved {:.4} mm, {} it {:.2} s ok {} min λ {:.2e}",
                    fo.predicted_compensated,
                    rms(&flat(&s), &x0),
                    rms(&flat(&s), &xp),
                    r.iterations,
                    t.elapsed().as_secs_f64(),
                    res.is_ok(),
                    r.min_eigenvalue
                );
            }
        }
        s.restore(&d0, st0.clone(), true).unwrap();
    }
    if std::env::var("KPS_FULL").is_ok() {
        let (rep, _, res) = kps::inverse::stretch::compensate(
            &mut s,
            s0 + 0.1,
            &kps::inverse::stretch::CompensationSettings::default(),
        );
        println!("{rep:#?}");
        println!("{:?}", res.err().map(|e| e.message));
    }
}
