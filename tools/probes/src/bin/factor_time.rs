//! Developer probe: numeric factorization and 1-RHS solve time of a scene's Hessian
//! (flat layout, diagonal shifted by its mean so that it factors), medians of 11.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let t = std::time::Instant::now();
    s.ensure_solver_default().unwrap();
    let t_build = t.elapsed().as_secs_f64() * 1e3;
    let nd = s.model.n_dofs();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    let solver = s.solver.as_mut().unwrap();
    s.model
        .assemble(&s.state, &mut g, &mut gabs, Some(&mut solver.asm));
    let n = solver.asm.n;
    let mean = (0..n)
        .map(|i| solver.asm.mat.val()[solver.asm.diag[i]].abs())
        .sum::<f64>()
        / n as f64;
    for i in 0..n {
        let k = solver.asm.diag[i];
        solver.asm.mat.val_mut()[k] += mean;
    }
    let mut tf = Vec::new();
    for _ in 0..11 {
        let t = std::time::Instant::now();
        assert!(solver.refactor());
        tf.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let mut ts = Vec::new();
    let mut b = faer::Mat::<f64>::zeros(n, 1);
    for _ in 0..11 {
        b.col_mut(0).iter_mut().for_each(|x| *x = 1.0);
        let t = std::time::Instant::now();
        solver.solve_free(b.as_mut()).unwrap();
        ts.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let dofs: Vec<(usize, f64)> = solver
        .free_dofs
        .iter()
        .zip(b.col(0).iter())
        .map(|(&d, &x)| (d, x))
        .collect();
    let mut sorted = dofs.clone();
    sorted.sort_by_key(|a| a.0);
    let chk: f64 = sorted
        .iter()
        .enumerate()
        .map(|(i, a)| a.1 * (1.0 + (i % 7) as f64))
        .sum();
    let amd =
        kps::linalg::cholesky::SparseCholesky::analyze(solver.asm.mat.symbolic(), faer::Par::Seq)
            .unwrap();
    println!(
        "factor values: ours {}, AMD on the DOF pattern {}",
        solver.factor_len(),
        amd.factor_len()
    );
    println!(
        "solver build {t_build:.1} ms, factor {:.2} ms, solve {:.2} ms, checksum {chk:.12e}",
        median(tf),
        median(ts)
    );
}
