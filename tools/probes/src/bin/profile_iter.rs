//! Developer tool: cost split of one Newton iteration (assembly, factorization, solve).
use kps::linalg::cholesky::SparseCholesky;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let s = kps::Scene::new(&d).unwrap();
    let m = &s.model;
    let nd = m.n_dofs();
    let free: Vec<Option<usize>> = (0..nd)
        .map(|i| {
            if s.fixed.binary_search(&i).is_ok() {
                None
            } else {
                Some(i)
            }
        })
        .collect();
    let mut map = vec![None; nd];
    let mut k = 0;
    for i in 0..nd {
        if free[i].is_some() {
            map[i] = Some(k);
            k += 1;
        }
    }
    let t = std::time::Instant::now();
    let mut asm = kps::linalg::sparse::Assembler::new(&map, k, &m.element_dofs());
    let t_pattern = t.elapsed();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    let n = 20;
    let t = std::time::Instant::now();
    for _ in 0..n {
        m.assemble(&s.state, &mut g, &mut gabs, Some(&mut asm));
    }
    let t_asm = t.elapsed() / n;
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(m.energy_trial(&s.state, &s.state.z));
    }
    let t_e = t.elapsed() / n;
    let t = std::time::Instant::now();
    for _ in 0..n {
        m.assemble(&s.state, &mut g, &mut gabs, None);
    }
    let t_g = t.elapsed() / n;
    let t = std::time::Instant::now();
    for _ in 0..n {
        m.step_limits(&s.state, &s.state.z);
    }
    let t_l = t.elapsed() / n;
    let t = std::time::Instant::now();
    for _ in 0..n {
        m.accept(&s.state, &s.state.z);
    }
    let t_a = t.elapsed() / n;
    println!("grad-only {:?} step_limits {:?} accept {:?}", t_g, t_l, t_a);
    // make it PD for timing: add diag
    let vals = asm.mat.val_mut();
    for i in 0..k {
        vals[asm.diag[i]] += 1.0;
    }
    let t = std::time::Instant::now();
    let mut ch = SparseCholesky::analyze(asm.mat.symbolic(), faer::Par::Seq).unwrap();
    let t_sym = t.elapsed();
    let t = std::time::Instant::now();
    for _ in 0..n {
        assert!(ch.factorize(&asm.mat));
    }
    let t_fac = t.elapsed() / n;
    let mut b = vec![1.0; k];
    let t = std::time::Instant::now();
    for _ in 0..n {
        ch.solve_vec(&mut b).unwrap();
    }
    let t_solve = t.elapsed() / n;
    println!("{path}: dofs {nd} free {k} nnz {} | pattern {:?} symbolic {:?} | assemble {:?} energy {:?} factor {:?} solve {:?}", asm.mat.val().len(), t_pattern, t_sym, t_asm, t_e, t_fac, t_solve);
}
