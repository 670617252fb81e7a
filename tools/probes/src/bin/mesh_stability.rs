//! Developer probe: does the mesh follow the design continuously? Vertex and triangle counts
//! of a design's mesh with control points moved by ±1e-9 and 1e-6 mm and rotated layouts, and
//! for equal counts the largest layout vertex move. Usage: mesh_stability design.json...
fn moved(d: &kps::Design, cp: usize, dx: f64) -> kps::Design {
    let mut p = d.parameters();
    p[2 * cp] += dx;
    d.with_parameters(&p).unwrap()
}

fn main() {
    for path in std::env::args().skip(1) {
        let d = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let s0 = kps::Scene::new(&d).unwrap();
        let n = d.control_points.len();
        print!(
            "{}: V {} T {} |",
            d.name,
            s0.layout.len(),
            s0.triangles().len()
        );
        let mut same = 0;
        let cases = [
            (0, 1e-9),
            (0, -1e-9),
            (n / 2, 1e-9),
            (0, 1e-6),
            (n - 1, -1e-6),
        ];
        for (cp, dx) in cases {
            let s = kps::Scene::new(&moved(&d, cp, dx)).unwrap();
            if s.layout.len() == s0.layout.len() && s.triangles() == s0.triangles() {
                same += 1;
                let m = s
                    .layout
                    .iter()
                    .zip(&s0.layout)
                    .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
                    .fold(0.0, f64::max);
                print!(" cp{cp}{dx:+e}: same, move {m:.1e} |");
            } else if s.layout.len() == s0.layout.len() {
                // Same count: how many triangles differ as sets of (rounded) vertex positions?
                let key = |sc: &kps::Scene| {
                    let mut v: Vec<[i64; 6]> = sc
                        .triangles()
                        .iter()
                        .map(|t| {
                            let mut c: Vec<[i64; 2]> = t
                                .iter()
                                .map(|&i| {
                                    [
                                        (sc.layout[i][0] * 1e4).round() as i64,
                                        (sc.layout[i][1] * 1e4).round() as i64,
                                    ]
                                })
                                .collect();
                            c.sort();
                            [c[0][0], c[0][1], c[1][0], c[1][1], c[2][0], c[2][1]]
                        })
                        .collect();
                    v.sort();
                    v
                };
                let (a, b) = (key(&s0), key(&s));
                let common = a.iter().filter(|t| b.binary_search(t).is_ok()).count();
                print!(
                    " cp{cp}{dx:+e}: V same, {} triangles differ |",
                    a.len() - common
                );
            } else {
                print!(" cp{cp}{dx:+e}: V {} |", s.layout.len());
            }
        }
        println!(" same topology {same}/{}", cases.len());
    }
}
