//! Developer probe: hashes of S = dz/dp and of ∂g/∂s at the cold equilibrium (refactors of the
//! sensitivity must leave them bit for bit).
fn hash(v: impl Iterator<Item = f64>) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for x in v {
        h = (h ^ x.to_bits()).wrapping_mul(0x100000001b3);
    }
    h
}

fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = kps::Scene::new(&d).unwrap();
    let (_, r) = s.solve(
        &kps::solve::newton::NewtonSettings::default(),
        &mut kps::solve::newton::no_progress,
    );
    r.unwrap();
    let gs =
        kps::sensitivity::mixed::force_stretch_derivative(&s.model, &s.state, &s.design, &s.layout);
    let hs = hash(gs.iter().copied());
    let dz = &s.sensitivity().unwrap().dz;
    let h = hash((0..dz.ncols()).flat_map(|j| (0..dz.nrows()).map(move |i| dz[(i, j)])));
    println!("{path}: S {h:016x} dg/ds {hs:016x}");
}
