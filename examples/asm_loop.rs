//! Developer probe: repeated Hessian assemblies at the flat layout (for perf).
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    s.ensure_solver_default().unwrap();
    let m = &s.model;
    let nd = m.n_dofs();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    let solver = s.solver.as_mut().unwrap();
    let t = std::time::Instant::now();
    for _ in 0..50 {
        m.assemble(&s.state, &mut g, &mut gabs, Some(&mut solver.asm));
    }
    println!(
        "{:.1} ms per assembly",
        t.elapsed().as_secs_f64() * 1e3 / 50.0
    );
}
