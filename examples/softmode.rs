fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut sc = kps::Scene::new(&d).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        max_iterations: 400,
        ..Default::default()
    };
    let s_final = d.membrane.as_ref().map(|m| m.stretch).unwrap_or(1.0);
    for k in 1..=6 {
        let s = 1.0 + (s_final - 1.0) * k as f64 / 6.0;
        let l = sc.layout.clone();
        sc.model.set_fabric_stretch(&l, s);
        let (r, _) = sc.solve(&set, &mut kps::solve::newton::no_progress);
        println!("s {s:.3} iters {} stable {}", r.iterations, r.stable);
    }
    {
        let m = &sc.model;
        if let kps::model::system::Fabric::Stvk { csts, .. } = &m.fabric {
            let p = &sc.positions;
            let v3 = |i: usize| nalgebra::Vector3::new(p[i][0], p[i][1], p[i][2]);
            let mut mins: Vec<f64> = csts
                .iter()
                .map(|c| {
                    kps::model::fabric_stvk::principal_stretches(
                        &v3(c.v[0]),
                        &v3(c.v[1]),
                        &v3(c.v[2]),
                        &c.rest,
                    )
                    .1
                })
                .collect();
            mins.sort_by(|a, b| a.total_cmp(b));
            println!(
                "fabric min principal stretch: min {:.3} p1 {:.3} p10 {:.3} median {:.3}",
                mins[0],
                mins[mins.len() / 100],
                mins[mins.len() / 10],
                mins[mins.len() / 2]
            );
        }
    }
    let m = &sc.model;
    let nv = m.n_vertices;
    let nrod = sc.rod_vertex_count();
    let solver = sc.solver.as_mut().unwrap();
    let (lam, v) = solver.min_eigenpair(100);
    let mut parts = [0.0f64; 6];
    for (i, &dof) in solver.free_dofs.iter().enumerate() {
        let w = v[i] * v[i];
        if dof < 3 * nv {
            let vert = dof / 3;
            let k = dof % 3;
            let rod = vert < nrod;
            parts[(if rod { 0 } else { 2 }) + if k == 2 { 1 } else { 0 }] += w;
        } else if dof < 3 * nv + m.n_edges {
            parts[4] += w
        } else {
            parts[5] += w
        }
    }
    println!("lambda_min {lam:.3e}: rod xy {:.3} rod z {:.3} fabric xy {:.3} fabric z {:.3} twist {:.3} omega {:.3}", parts[0], parts[1], parts[2], parts[3], parts[4], parts[5]);
}
