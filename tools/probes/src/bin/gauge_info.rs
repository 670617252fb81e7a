//! Developer tool: the fixed DOFs (anchors + gauge) of a design, with `anchors` overridden.
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    if let Some(a) = std::env::args().nth(2) {
        v["anchors"] = serde_json::from_str(&a).unwrap();
    }
    let d = kps::design::from_json(&v.to_string()).unwrap();
    let s = kps::Scene::new(&d).unwrap();
    let nv = s.layout.len();
    let desc: Vec<String> = s
        .fixed
        .iter()
        .map(|&f| {
            if f < 3 * nv {
                format!("v{}.{}", f / 3, ["x", "y", "z"][f % 3])
            } else {
                format!("dof{f}")
            }
        })
        .collect();
    println!("{} vertices, fixed: {}", nv, desc.join(" "));
}
