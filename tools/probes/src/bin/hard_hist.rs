//! Developer tool: Newton history of one hard case (tests/hard_cases/cases.rs).
#[path = "../../../../tests/hard_cases/cases.rs"]
mod cases;
fn main() {
    let name = std::env::args().nth(1).unwrap();
    let c = cases::cases().into_iter().find(|c| c.name == name).unwrap();
    let mut s = kps::Scene::new(&c.design).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: c.max_iterations,
        ..Default::default()
    };
    let (rep, _) = s.solve(&set, &mut kps::solve::newton::no_progress);
    for (i, h) in rep.history.iter().enumerate() {
        println!(
            "{i}: res {:.3e} E {:.12e} alpha {:.2e} mu {:.1e} {:?}",
            h.residual, h.energy, h.alpha, h.regularization, h.kind
        );
    }
    println!("{}", rep.message);
}
