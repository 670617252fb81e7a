//! Set-ups shared by the probes.

use kps::Scene;

/// The Table 1 inverse edit of the benchmark (benches/report/main.rs `inverse_row`): the
/// layout region within 30 % of the diameter of control point 0 lifted by 2 mm (weights
/// 1 − d/r, at least 0.2), every other vertex kept with weight 0.2, in the frame of the
/// reported positions. Returns the goal's vertices (all), targets (3 per vertex) and weights.
pub fn table1_goal(s: &Scene) -> (Vec<u32>, Vec<f64>, Vec<f64>) {
    let c = s
        .control_point_vertex(0)
        .expect("control point 0 has a vertex");
    let r = 0.3 * s.diameter();
    let x0 = s.reported_positions();
    let (mut goal, mut w) = (Vec::new(), Vec::new());
    for (v, &p) in x0.iter().enumerate() {
        let d = (s.layout[v][0] - s.layout[c][0]).hypot(s.layout[v][1] - s.layout[c][1]);
        if d < r {
            goal.extend([p[0], p[1], p[2] + 2.0]);
            w.push((1.0 - d / r).max(0.2));
        } else {
            goal.extend(p);
            w.push(0.2);
        }
    }
    ((0..x0.len() as u32).collect(), goal, w)
}
