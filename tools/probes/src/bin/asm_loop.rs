//! Developer probe: repeated Hessian assemblies at the flat layout (for perf): minimum and
//! median of N (argument 2, default 50) (the minimum is the least noisy on a shared machine).
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    s.ensure_solver_default().unwrap();
    let m = &s.model;
    let nd = m.n_dofs();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    let solver = s.solver.as_mut().unwrap();
    let runs: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(50);
    let mut t = Vec::with_capacity(runs);
    for _ in 0..runs {
        let t0 = std::time::Instant::now();
        m.assemble(&s.state, &mut g, &mut gabs, Some(&mut solver.asm));
        t.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    t.sort_by(f64::total_cmp);
    println!(
        "assembly: min {:.1} ms, median {:.1} ms ({runs} runs)",
        t[0],
        t[t.len() / 2]
    );
}
