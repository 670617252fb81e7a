//! Developer probe: mesh sizes and meshing times of design files (arguments).
fn main() {
    for path in std::env::args().skip(1) {
        let text = std::fs::read_to_string(&path).unwrap();
        let d = match kps::design::from_json(&text) {
            Ok(d) => d,
            Err(e) => {
                println!("{path}: {e}");
                continue;
            }
        };
        let t = std::time::Instant::now();
        match kps::Scene::new(&d) {
            Ok(s) => {
                let mut mina = f64::INFINITY;
                for tr in s.triangles() {
                    for a in kps::mesh::angles(&s.layout, tr) {
                        mina = mina.min(a.to_degrees());
                    }
                }
                println!(
                    "{path}: {:?} min angle {mina:.2} in {:.1} ms",
                    s.info(),
                    t.elapsed().as_secs_f64() * 1e3
                )
            }
            Err(e) => println!("{path}: {e} ({:.1} ms)", t.elapsed().as_secs_f64() * 1e3),
        }
    }
}
