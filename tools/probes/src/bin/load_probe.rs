//! Developer probe: load designs (and build scenes), print the error or the sizes and times.
fn main() {
    for path in std::env::args().skip(1) {
        let t = std::time::Instant::now();
        match kps::design::from_json(&std::fs::read_to_string(&path).unwrap()) {
            Err(e) => println!(
                "{path}: {:?}: {} ({:.3} s)",
                e.kind,
                e.message,
                t.elapsed().as_secs_f64()
            ),
            Ok(d) => match kps::Scene::new(&d) {
                Err(e) => println!(
                    "{path}: scene {:?}: {} ({:.3} s)",
                    e.kind,
                    e.message,
                    t.elapsed().as_secs_f64()
                ),
                Ok(s) => println!(
                    "{path}: ok {:?} ({:.3} s)",
                    s.info(),
                    t.elapsed().as_secs_f64()
                ),
            },
        }
    }
}
