//! Developer probe: energy by term (stretch, bend+twist, junctions, fabric, hinges) of the
//! coarse start's seed against the converged fine state.
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: 1000,
        ..Default::default()
    };
    let mut dc = d.clone();
    dc.resolution.rod_edge *= 2.0;
    dc.resolution.membrane_edge *= 2.0;
    let mut coarse = kps::Scene::new(&dc).unwrap();
    let (r, _) = coarse.solve(&set, &mut kps::solve::newton::no_progress);
    let show = |name: &str, t: [f64; 5]| {
        println!(
            "{name}: total {:.4} = stretch {:.4} + bend/twist {:.4} + junctions {:.4} + fabric {:.4} + hinges {:.4}",
            t.iter().sum::<f64>(),
            t[0],
            t[1],
            t[2],
            t[3],
            t[4]
        )
    };
    println!(
        "coarse: {} iterations, {} vertices",
        r.iterations,
        coarse.layout.len()
    );
    show("coarse", coarse.model.energy_terms(&coarse.state));
    let mut fine = kps::Scene::new(&d).unwrap();
    let seeded = fine.seed_from(&coarse);
    println!("fine: {} vertices, seeded {seeded}", fine.layout.len());
    show("seed", fine.model.energy_terms(&fine.state));
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: 1000,
        coarse_start_vertices: 0,
        ..Default::default()
    };
    let (r, _) = fine.solve(&set, &mut kps::solve::newton::no_progress);
    println!("fine solve from the seed: {} iterations", r.iterations);
    show("fine", fine.model.energy_terms(&fine.state));
}
