//! Developer tool: time the inverse-design steps on a design (the benchmark's Table 1 edit,
//! `kps_probes::table1_goal`).
use kps::inverse::edit::Edit;
use kps::inverse::result::{optimize, ResultSettings};
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let (rep, _) = s.solve(&Default::default(), &mut kps::solve::newton::no_progress);
    println!("solve {} it {:.2} s", rep.iterations, rep.seconds);
    let t = Instant::now();
    let mut e = Edit::new(&mut s).unwrap();
    println!("edit new {:.3} s", t.elapsed().as_secs_f64());
    // (the goal in the frame of the reported positions, as the benchmark gives it)
    let (vs, goal, w) = kps_probes::table1_goal(&s);
    e.set_goal(&vs, &goal, &w).unwrap();
    let tr = e.target(&mut s).unwrap();
    println!(
        "target {:.2} ms force {:.2} ms residual {:.2e} predicted {:.3}",
        1e3 * tr.seconds,
        1e3 * tr.force_seconds,
        tr.force_residual,
        tr.predicted_error
    );
    let tr2 = e.target(&mut s).unwrap();
    println!("target again {:.2} ms", 1e3 * tr2.seconds);
    let set = ResultSettings {
        max_iterations: std::env::var("KPS_SQP_IT")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(5),
        ..Default::default()
    };
    let (rr, res) = optimize(&e, &mut s, &tr.x_star, &set, &mut |it, f| {
        println!("  it {it} F {f:.4e}");
        false
    });
    println!(
        "result {:?}: {} it {} solves {:.2} s F {:.3e} -> {:.3e}",
        res.err().map(|e| e.kind),
        rr.iterations,
        rr.solves,
        rr.seconds,
        rr.initial_objective,
        rr.objective
    );
}
