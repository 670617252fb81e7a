//! Developer probe: where the softest mode of a converged equilibrium lives (share of its
//! squared amplitude on positions of rod vertices, fabric vertices, twists, junction
//! rotations) and its eigenvalue against the Hessian's diagonal scale.
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: 1000,
        ..Default::default()
    };
    let (r, _) = s.solve(&set, &mut kps::solve::newton::no_progress);
    println!(
        "{} iterations, stable {}, λ_min {:.3e}",
        r.iterations, r.stable, r.min_eigenvalue
    );
    let nrod = s.rod_vertex_count();
    let m = &s.model;
    let (nv, ne) = (m.n_vertices, m.n_edges);
    let solver = s.solver.as_mut().unwrap();
    solver.factor_at(m, &s.state);
    let diag: Vec<f64> = (0..solver.asm.n)
        .map(|i| solver.asm.mat.val()[solver.asm.diag[i]].abs())
        .collect();
    let (lambda, v) = solver.min_eigenpair(200);
    let mut share = [0.0f64; 4];
    let mut top = Vec::new();
    for (i, &dof) in solver.free_dofs.iter().enumerate() {
        let c = if dof < 3 * nv {
            if dof / 3 < nrod {
                0
            } else {
                1
            }
        } else if dof < 3 * nv + ne {
            2
        } else {
            3
        };
        share[c] += v[i] * v[i];
        top.push((v[i] * v[i], dof));
    }
    top.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mean_diag = diag.iter().sum::<f64>() / diag.len() as f64;
    println!(
        "λ_min {lambda:.3e} (mean |diag H| {mean_diag:.3e}); amplitude² share: rod vertices {:.3}, fabric vertices {:.3}, twists {:.3}, junction rotations {:.3}",
        share[0], share[1], share[2], share[3]
    );
    // Rigid part of the position components: least-squares t + ω × x.
    let mut u = vec![[0.0f64; 3]; nv];
    for (i, &dof) in solver.free_dofs.iter().enumerate() {
        if dof < 3 * nv {
            u[dof / 3][dof % 3] = v[i];
        }
    }
    let mut ata = nalgebra::SMatrix::<f64, 6, 6>::zeros();
    let mut atb = nalgebra::SVector::<f64, 6>::zeros();
    for (k, p) in s.positions.iter().enumerate() {
        // u = t + ω × x: rows of [I | −[x]×]
        let x = nalgebra::Vector3::from(*p);
        let sk = nalgebra::Matrix3::new(0.0, -x[2], x[1], x[2], 0.0, -x[0], -x[1], x[0], 0.0);
        let mut a = nalgebra::SMatrix::<f64, 3, 6>::zeros();
        a.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&nalgebra::Matrix3::identity());
        a.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sk));
        ata += a.transpose() * a;
        atb += a.transpose() * nalgebra::Vector3::from(u[k]);
    }
    let c = ata.cholesky().map(|ch| ch.solve(&atb)).unwrap_or_default();
    let (mut res, mut tot) = (0.0, 0.0);
    for (k, p) in s.positions.iter().enumerate() {
        let x = nalgebra::Vector3::from(*p);
        let t = nalgebra::Vector3::new(c[0], c[1], c[2]);
        let w = nalgebra::Vector3::new(c[3], c[4], c[5]);
        let fit = t + w.cross(&x);
        let uk = nalgebra::Vector3::from(u[k]);
        res += (uk - fit).norm_squared();
        tot += uk.norm_squared();
    }
    println!(
        "rigid fit: non-rigid share {:.3e}, t = ({:.2e}, {:.2e}, {:.2e}), ω = ({:.2e}, {:.2e}, {:.2e})",
        res / tot, c[0], c[1], c[2], c[3], c[4], c[5]
    );
    println!("fixed DOFs: {:?}", s.fixed);
    for (a, dof) in top.iter().take(8) {
        println!("  dof {dof}: {a:.3e}");
    }
}
