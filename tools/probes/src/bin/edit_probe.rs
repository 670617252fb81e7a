//! Developer probe: forward edits (ghost, split, stretch) on a bundled design — strains,
//! curvature and re-solve iterations.
use kps::design::{self, edit};
use kps::export::fields;
use kps::scene::Scene;
use kps::solve::newton::NewtonSettings;

fn solve(s: &mut Scene) -> u32 {
    let (r, res) = s.solve(&NewtonSettings::default(), &mut |_, _, _| false);
    println!(
        "  solve: {} it, stable {}, {:?} {}",
        r.iterations,
        r.stable,
        res.is_ok(),
        r.message
    );
    r.iterations
}
fn strains(s: &Scene) {
    for (r, st) in fields::rod_strains(s).iter().enumerate() {
        if let Some(st) = st {
            println!(
                "  rod {r}: min {:.3e} mean {:.3e} max {:.3e}",
                st.min, st.mean, st.max
            );
        }
    }
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).unwrap();
    let d = design::from_json(&text).unwrap();
    let mut s = Scene::new(&d).unwrap();
    solve(&mut s);
    strains(&s);
    let op = args.get(2).map(|s| s.as_str()).unwrap_or("ghost");
    let arg: f64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(0.0);
    let e = match op {
        "ghost" => edit::set_ghost(&d, arg as usize, true).unwrap(),
        "split" => edit::set_split(&d, arg as usize, true).unwrap(),
        "splitat" => edit::split_rod_at(&d, 0, arg).unwrap().0,
        "stretch" => edit::set_stretch(&d, arg).unwrap(),
        _ => panic!("op"),
    };
    let t = std::time::Instant::now();
    let warm = s.set_design(&e).unwrap();
    println!(
        "{op} {arg}: warm path {warm}, set_design {:.3} s",
        t.elapsed().as_secs_f64()
    );
    let it_seeded = solve(&mut s);
    strains(&s);
    let mut c = Scene::new(&e).unwrap();
    let it_cold = solve(&mut c);
    println!("seeded {it_seeded} it vs cold {it_cold} it");
    let de =
        (s.last_report.as_ref().unwrap().energy - c.last_report.as_ref().unwrap().energy).abs();
    println!(
        "energy diff {de:.3e} (seeded {:.6e})",
        s.last_report.as_ref().unwrap().energy
    );
}
