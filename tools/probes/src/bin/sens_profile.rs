//! Developer tool: time the parts of the sensitivity computation on a design file.
use kps::solve::newton::{no_progress, NewtonSettings};
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let (rep, _) = s.solve(&NewtonSettings::default(), &mut no_progress);
    println!("solve {} it {:.2} s", rep.iterations, rep.seconds);
    s.ensure_rest_jacobian().unwrap();
    let (wn, wb) = s.rod_vertex_widths();
    let mut pattern = None;
    for pass in 0..3 {
        let t = Instant::now();
        let g = kps::sensitivity::mixed::force_parameter_derivative(
            &s.model,
            &s.state,
            &s.design,
            &s.layout,
            &wn,
            &wb,
            s.rest_jacobian().unwrap(),
            &mut pattern,
        );
        println!(
            "pass {pass}: dg/dp {:.1} ms ({} x {})",
            1e3 * t.elapsed().as_secs_f64(),
            g.nrows(),
            g.ncols()
        );
    }
    let t = Instant::now();
    let z = faer::Mat::<f64>::zeros(s.model.n_dofs(), 4 * d.control_points.len());
    println!(
        "zeros {:.1} ms {}",
        1e3 * t.elapsed().as_secs_f64(),
        z.nrows()
    );
    let t = Instant::now();
    let st = s.sensitivity().unwrap().timings;
    println!(
        "S total {:.1} ms: {:?} (outer {:.1})",
        1e3 * st.total,
        st,
        1e3 * t.elapsed().as_secs_f64()
    );
}
