//! Developer probe: print the design report of a solved bundled design.
fn main() {
    for path in std::env::args().skip(1) {
        let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let mut s = kps::Scene::new(&d).unwrap();
        let _ = s.solve(&Default::default(), &mut kps::solve::newton::no_progress);
        let r = kps::export::report::design_report(&s);
        println!("{path}: {}", &r[..r.len().min(1500)]);
    }
}
