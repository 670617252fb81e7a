//! Developer probe: `Scene::find_states` on one design (cold deploy, then the probes), with
//! each found state's energy and distance. Usage: states_probe design.json [probes]
fn main() {
    let path = std::env::args().nth(1).expect("design path");
    let probes: u32 = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(6);
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let set = kps::solve::newton::NewtonSettings::default();
    let (r, res) = s.solve(&set, &mut kps::solve::newton::no_progress);
    println!(
        "deploy: {:?} E {:.12} {} iterations, {} vertices",
        res.is_ok(),
        r.energy,
        r.iterations,
        s.layout.len()
    );
    let search = kps::scene::StateSearch {
        probes,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    match s.find_states(&set, &search, &mut |_, _| false) {
        Ok(rep) => println!("{} ({:.1} s)", rep.message, t.elapsed().as_secs_f64()),
        Err(e) => println!("error: {e}"),
    }
    for (i, f) in s.found_states().iter().enumerate() {
        println!(
            "  state {i}: E {:.12} rms {:.3} mm max {:.3} mm probe {} hits {} spread {:.3} λmin {:.2e}",
            f.energy, f.rms, f.max, f.probe, f.hits, f.spread, f.min_eigenvalue
        );
    }
}
