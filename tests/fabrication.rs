//! Fabrication output (issue 8 item 4) through the C ABI, called from Rust: the print sheet SVG
//! (`kps_scene_write_svg_layout`) and the print paths (`kps_scene_write_print_paths`, G-code and
//! polylines). Files are written by the C functions and parsed back here; every geometric
//! expectation is computed independently from a `kps::Scene` built from the same design (the
//! layout positions, rod vertex lists and per-vertex widths), not from the writers' code.
//!
//! Tolerances: coordinates are written with 7 decimals (rounding ≤ 5e-8 mm), so geometry is
//! compared to 1e-6 mm; filament E with 9 decimals (≤ 5e-10 mm per layer on ≥ 50 mm of filament
//! per layer), so volumes to 1e-9 relative. `xmllint` is required (installed by .ci/run).

mod common;
use kps::design::Widths;
use kps::ffi::*;
use kps::Scene;
use std::ffi::CString;
use std::path::PathBuf;
use std::process::Command;

/// A C-ABI scene of `design` (a design file name or a design) and the Rust reference scene.
struct Both {
    c: *mut KpsScene,
    r: Scene,
}

impl Drop for Both {
    fn drop(&mut self) {
        assert_eq!(kps_scene_free(self.c), KpsStatus::KPS_OK);
    }
}

fn both(d: &kps::Design) -> Both {
    let json = CString::new(kps::design::to_json(d)).unwrap();
    let mut dh: *mut KpsDesign = std::ptr::null_mut();
    let len = json.as_bytes().len();
    assert_eq!(
        kps_design_from_json(json.as_ptr(), len, &mut dh),
        KpsStatus::KPS_OK
    );
    let mut c: *mut KpsScene = std::ptr::null_mut();
    assert_eq!(kps_scene_new(dh, &mut c), KpsStatus::KPS_OK);
    assert_eq!(kps_design_free(dh), KpsStatus::KPS_OK);
    Both {
        c,
        r: Scene::new(d).unwrap(),
    }
}

/// disk-cross with w_b varying from 1.5 to 4.5 mm and w_n from 0.3 to 0.9 mm over the points.
fn varying_disk() -> kps::Design {
    let mut d = common::load("disk-cross");
    let q = d.control_points.len();
    let t = |i: usize| i as f64 / (q - 1) as f64;
    d.width_binormal = Widths::PerPoint((0..q).map(|i| 1.5 + 3.0 * t(i)).collect());
    d.width_normal = Widths::PerPoint((0..q).map(|i| 0.3 + 0.6 * t(i)).collect());
    d.name = "disk-cross-varying".into();
    d
}

fn designs() -> Vec<kps::Design> {
    let mut v: Vec<kps::Design> = ["square-frame", "disk-cross", "square-ghost-split"]
        .iter()
        .map(|n| common::load(n))
        .collect();
    v.push(varying_disk());
    v
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kps-fabrication-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn cpath(p: &std::path::Path) -> CString {
    CString::new(p.to_str().unwrap()).unwrap()
}

fn last_error() -> String {
    let n = kps_last_error_message(std::ptr::null_mut(), 0);
    let mut buf = vec![0u8; n];
    kps_last_error_message(buf.as_mut_ptr() as *mut _, n);
    String::from_utf8_lossy(&buf[..n - 1]).into_owned()
}

// ---------------------------------------------------------------------------------------------
// SVG
// ---------------------------------------------------------------------------------------------

/// The value of attribute `name` in the element text `el`.
fn attr<'a>(el: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = el.find(&key)? + key.len();
    Some(&el[i..i + el[i..].find('"')?])
}

/// The opening tag of the first element containing `needle`.
fn element<'a>(svg: &'a str, needle: &str) -> Option<&'a str> {
    let i = svg.find(needle)?;
    let start = svg[..i].rfind('<')?;
    Some(&svg[start..i + svg[i..].find('>')?])
}

/// Subpaths of an `M x yL x y…Z` path as point lists.
fn subpaths(d: &str) -> Vec<Vec<[f64; 2]>> {
    d.split('M')
        .filter(|s| !s.is_empty())
        .map(|sp| {
            assert!(sp.ends_with('Z'), "open subpath {sp:.40}");
            sp.trim_end_matches('Z')
                .split('L')
                .map(|p| {
                    let v: Vec<f64> = p.split(' ').map(|x| x.parse().unwrap()).collect();
                    assert_eq!(v.len(), 2);
                    [v[0], v[1]]
                })
                .collect()
        })
        .collect()
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}
/// Unit normal of the edge a → b.
fn unit_normal(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let t = sub(b, a);
    let l = norm(t);
    [-t[1] / l, t[0] / l]
}

/// Checks the pair (a, b) of offset points of centreline vertex k of `c` (sheet coordinates)
/// with width w: midpoint = vertex, and (a − b) projected on each adjacent edge normal = ±w
/// (same sign), unless the turn is sharper than the mitre cap (1/cos(θ/2) > 4). Returns whether
/// the vertex is on a straight part (then also |a − b| = w is checked).
fn check_pair(c: &[[f64; 2]], closed: bool, k: usize, a: [f64; 2], b: [f64; 2], w: f64) -> bool {
    let n = c.len();
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    assert!(
        norm(sub(mid, c[k])) < 1e-6,
        "vertex {k}: midpoint {mid:?} ≠ {:?}",
        c[k]
    );
    let mut normals = Vec::new();
    if k > 0 || closed {
        normals.push(unit_normal(c[(k + n - 1) % n], c[k]));
    }
    if k + 1 < n || closed {
        normals.push(unit_normal(c[k], c[(k + 1) % n]));
    }
    let d = sub(a, b);
    if normals.len() == 2 {
        let cos_half = ((1.0 + dot(normals[0], normals[1])) / 2.0).sqrt();
        if cos_half < 0.25 {
            return false; // capped mitre: width not kept (documented)
        }
    }
    let p: Vec<f64> = normals.iter().map(|&m| dot(d, m)).collect();
    for &x in &p {
        assert!((x.abs() - w).abs() < 1e-6, "vertex {k}: width {x} ≠ {w}");
        assert!(x * p[0] > 0.0, "vertex {k}: offset points cross the rod");
    }
    let straight = normals.len() == 1 || dot(normals[0], normals[1]) > 1.0 - 1e-12;
    if straight {
        assert!(
            (norm(d) - w).abs() < 1e-6,
            "vertex {k}: |a−b| = {} ≠ {w}",
            norm(d)
        );
    }
    straight
}

#[test]
fn print_sheet_is_valid_svg_and_rod_outlines_match_the_layout() {
    let lint = Command::new("xmllint").arg("--version").output();
    assert!(
        lint.map(|o| o.status.success()).unwrap_or(false),
        "xmllint is required (apt-get install libxml2-utils; .ci/run installs it)"
    );
    for d in designs() {
        let s = both(&d);
        let path = tmp(&format!("{}.svg", d.name));
        assert_eq!(
            kps_scene_write_svg_layout(s.c, cpath(&path).as_ptr()),
            KpsStatus::KPS_OK
        );
        let o = Command::new("xmllint")
            .arg("--noout")
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            o.status.success() && o.stderr.is_empty(),
            "{}: xmllint: {}",
            d.name,
            String::from_utf8_lossy(&o.stderr)
        );
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<?xml") && svg.trim_end().ends_with("</svg>"));
        let root = element(&svg, "<svg ").unwrap();
        let m: Vec<f64> = attr(root, "data-layout-to-sheet")
            .unwrap()
            .split(' ')
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(
            &m[..4],
            &[1.0, 0.0, 0.0, -1.0],
            "a translation with y flipped"
        );
        let (tx, ty) = (m[4], m[5]);
        let sheet = |p: [f64; 2]| [p[0] + tx, ty - p[1]];
        let dims: Vec<f64> = ["width", "height"]
            .iter()
            .map(|k| {
                attr(root, k)
                    .unwrap()
                    .trim_end_matches("mm")
                    .parse()
                    .unwrap()
            })
            .collect();
        let view: Vec<f64> = attr(root, "viewBox")
            .unwrap()
            .split(' ')
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(view, vec![0.0, 0.0, dims[0], dims[1]], "1 user unit = 1 mm");

        let r = &s.r;
        let (_, wb) = r.rod_vertex_widths();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut grow = |q: [f64; 2]| {
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        };
        r.layout.iter().for_each(|&p| grow(sheet(p)));
        let (mut straight, mut checked) = (0, 0);
        for (ri, rod) in d.rods.iter().enumerate() {
            let vs = r.rod_vertices(ri).unwrap();
            let id = format!("id=\"rod-{ri}\"");
            let el = element(&svg, &id).unwrap_or_else(|| panic!("{}: no {id}", d.name));
            if rod.ghost {
                assert!(el.starts_with("<polyline"), "{el:.80}");
                assert_eq!(attr(el, "class"), Some("ghost"));
                assert_eq!(attr(el, "data-print"), Some("no"));
                assert!(attr(el, "stroke-dasharray").is_some());
                continue;
            }
            let class = if rod.closed {
                "rod-outline closed"
            } else {
                "rod-outline open"
            };
            assert_eq!(attr(el, "class"), Some(class));
            let listed: Vec<usize> = attr(el, "data-vertices")
                .unwrap()
                .split(' ')
                .map(|x| x.parse().unwrap())
                .collect();
            assert_eq!(listed, vs, "{}: rod {ri} vertices", d.name);
            let rings = subpaths(attr(el, "d").unwrap());
            let n = vs.len();
            let pairs: Vec<([f64; 2], [f64; 2])> = if rod.closed {
                assert_eq!(attr(el, "fill-rule"), Some("evenodd"));
                assert_eq!((rings.len(), rings[0].len(), rings[1].len()), (2, n, n));
                (0..n).map(|k| (rings[0][k], rings[1][k])).collect()
            } else {
                assert_eq!((rings.len(), rings[0].len()), (1, 2 * n));
                (0..n)
                    .map(|k| (rings[0][k], rings[0][2 * n - 1 - k]))
                    .collect()
            };
            let c: Vec<[f64; 2]> = vs.iter().map(|&v| sheet(r.layout[v])).collect();
            for (k, &(a, b)) in pairs.iter().enumerate() {
                grow(a);
                grow(b);
                if check_pair(&c, rod.closed, k, a, b, wb[vs[k]]) {
                    straight += 1;
                }
                checked += 1;
            }
        }
        assert!(
            checked > 100 && straight > 0,
            "{}: {checked} vertices, {straight} straight",
            d.name
        );

        // Registration marks: four, outside the content (layout and outlines) by ≥ 3 mm, on the sheet.
        let marks: Vec<&str> = svg
            .match_indices("class=\"registration-mark\"")
            .map(|(i, _)| element(&svg[i - 30..], "registration-mark").unwrap())
            .collect();
        assert_eq!(marks.len(), 4);
        for el in marks {
            let x: f64 = attr(el, "data-x").unwrap().parse().unwrap();
            let y: f64 = attr(el, "data-y").unwrap().parse().unwrap();
            let (dx, dy) = ((lo[0] - x).max(x - hi[0]), (lo[1] - y).max(y - hi[1]));
            assert!(
                dx >= 8.0 - 1e-9 && dy >= 8.0 - 1e-9,
                "mark at {x},{y} not outside"
            );
            assert!(x - 5.0 > 0.0 && y - 5.0 > 0.0 && x + 5.0 < dims[0] && y + 5.0 < dims[1]);
        }
        let bar = element(&svg, "id=\"scale-bar\"").unwrap();
        assert_eq!(attr(bar, "data-length-mm"), Some("10"));
        let bx: f64 = attr(bar, "data-x").unwrap().parse().unwrap();
        assert!(svg.contains(&format!("H{:.7}", bx + 10.0)), "10 mm bar");
        assert!(svg.contains(">10 mm</text>"));
        // Information block.
        let info = &svg[svg.find("<g id=\"info\"").unwrap()..];
        assert!(info.contains("PRINT AT 100 % (1:1 mm)"));
        assert!(info.contains(&d.name));
        let m = d.membrane.as_ref().unwrap();
        assert!(info.contains(&format!("pre-stretch s = {}", m.stretch)));
        assert!(info.contains(&format!("thickness {} mm", m.thickness)));
        assert!(info.contains(&format!(
            "E = {} MPa, ν = {}",
            d.rod_material.young, d.rod_material.poisson
        )));
        let printed = r.design.rods.iter().enumerate().filter(|(_, x)| !x.ghost);
        let w: Vec<f64> = printed
            .flat_map(|(i, _)| r.rod_vertices(i).unwrap().iter().map(|&v| wb[v]))
            .collect();
        let (wlo, whi) = w
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let expect = if whi - wlo < 5e-4 {
            format!("w_b {wlo:.3} mm")
        } else {
            format!("w_b {wlo:.3}–{whi:.3} mm")
        };
        assert!(info.contains(&expect), "{}: no {expect}", d.name);
        // Junctions and split pins.
        assert_eq!(
            svg.matches("class=\"junction\"").count(),
            r.network.junctions.len()
        );
        assert_eq!(
            svg.matches("class=\"split-pin\"").count(),
            r.network.pins.len()
        );
        assert!(svg.contains("id=\"fabric-outline\""));
        let _ = std::fs::remove_file(&path);
        eprintln!(
            "{}: svg {} bytes, {checked} outline vertices checked ({straight} straight)",
            d.name,
            svg.len()
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Print paths
// ---------------------------------------------------------------------------------------------

fn default_options() -> KpsPrintOptions {
    let mut o = std::mem::MaybeUninit::<KpsPrintOptions>::uninit();
    assert_eq!(kps_print_options_default(o.as_mut_ptr()), KpsStatus::KPS_OK);
    // SAFETY: written on KPS_OK.
    unsafe { o.assume_init() }
}

fn write_paths(s: &Both, o: Option<&KpsPrintOptions>, name: &str) -> String {
    let path = tmp(name);
    let op = o.map_or(std::ptr::null(), |o| o as *const KpsPrintOptions);
    let st = kps_scene_write_print_paths(s.c, op, cpath(&path).as_ptr());
    assert_eq!(st, KpsStatus::KPS_OK, "{}", last_error());
    let t = std::fs::read_to_string(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    t
}

/// Commands the writer may use.
const KNOWN: &[&str] = &[
    "G0", "G1", "G21", "G28", "G90", "G92", "M82", "M84", "M104", "M106", "M107", "M109", "M140",
    "M190",
];

fn is_word(w: &str) -> bool {
    let mut c = w.chars();
    let Some(l) = c.next() else { return false };
    let rest = c.as_str();
    let digits = rest.strip_prefix('-').unwrap_or(rest);
    l.is_ascii_uppercase()
        && !digits.is_empty()
        && digits.chars().all(|c| c.is_ascii_digit() || c == '.')
        && digits.matches('.').count() <= 1
        && !digits.starts_with('.')
        && !digits.ends_with('.')
}

/// One extruding path read back from G-code: start point, then (endpoint, cumulative E).
#[derive(Default, Debug)]
struct GPath {
    rod: usize,
    passes: usize,
    layer: usize,
    z: f64,
    start: [f64; 2],
    /// E when the path starts (E is absolute and restarts only at a layer change).
    e0: f64,
    moves: Vec<([f64; 2], f64)>,
}

/// Check every line and read the paths; returns (paths, filament per layer).
fn parse_gcode(g: &str) -> (Vec<GPath>, Vec<f64>) {
    let mut paths: Vec<GPath> = Vec::new();
    let mut layer_e: Vec<f64> = Vec::new();
    let (mut pos, mut z, mut e) = ([f64::NAN; 2], f64::NAN, 0.0);
    let mut pending: Option<GPath> = None;
    for (i, line) in g.lines().enumerate() {
        if line.is_empty() || line.starts_with(';') {
            let t: Vec<&str> = line.split(' ').collect();
            if t.len() >= 5 && t[1] == "rod" && t[3] == "pass" {
                let t = &t[2..];
                let (j, n) = t[2].split_once('/').unwrap();
                assert!(j.parse::<usize>().unwrap() >= 1);
                pending = Some(GPath {
                    rod: t[0].parse().unwrap(),
                    passes: n.parse().unwrap(),
                    layer: layer_e.len(),
                    ..Default::default()
                });
            }
            continue;
        }
        let words: Vec<&str> = line.split(' ').collect();
        assert!(
            KNOWN.contains(&words[0]),
            "line {}: unknown command {line}",
            i + 1
        );
        for w in &words[1..] {
            assert!(is_word(w), "line {}: malformed word {w:?} in {line}", i + 1);
        }
        let get = |c: char| {
            words[1..]
                .iter()
                .find(|w| w.starts_with(c))
                .map(|w| w[1..].parse::<f64>().unwrap())
        };
        match words[0] {
            "G92" => {
                assert_eq!(get('E'), Some(0.0));
                layer_e.push(0.0);
                e = 0.0;
            }
            "G0" => {
                assert!(get('E').is_none(), "travel must not extrude");
                if let Some(v) = get('Z') {
                    z = v;
                }
                if let Some(x) = get('X') {
                    pos = [x, get('Y').unwrap()];
                }
            }
            "G1" => {
                let ne = get('E').expect("G1 extrudes");
                assert!(ne > e, "line {}: E not increasing within a layer", i + 1);
                let before = e;
                e = ne;
                *layer_e.last_mut().unwrap() = e;
                let q = [get('X').unwrap(), get('Y').unwrap()];
                if let Some(mut p) = pending.take() {
                    p.z = z;
                    p.start = pos;
                    p.e0 = before;
                    paths.push(p);
                }
                paths.last_mut().unwrap().moves.push((q, e));
                pos = q;
            }
            _ => {}
        }
    }
    (paths, layer_e)
}

/// Reference per rod: (rod, closed, centreline bed points, per-segment (w_b, layers, length)).
type RodRef = (usize, bool, Vec<[f64; 2]>, Vec<(f64, usize, f64)>);

fn reference(s: &Scene, h: f64, origin: [f64; 2]) -> Vec<RodRef> {
    let (wn, wb) = s.rod_vertex_widths();
    let mut out = Vec::new();
    for (r, rod) in s.design.rods.iter().enumerate() {
        if rod.ghost {
            continue;
        }
        let vs = s.rod_vertices(r).unwrap();
        let n = vs.len();
        let m = if rod.closed { n } else { n - 1 };
        let pts: Vec<[f64; 2]> = vs
            .iter()
            .map(|&v| [s.layout[v][0] + origin[0], s.layout[v][1] + origin[1]])
            .collect();
        let segs = (0..m)
            .map(|k| {
                let (a, b) = (vs[k], vs[(k + 1) % n]);
                let layers = ((wn[a] + wn[b]) / 2.0 / h).round().max(1.0) as usize;
                let len = norm(sub(s.layout[b], s.layout[a]));
                ((wb[a] + wb[b]) / 2.0, layers, len)
            })
            .collect();
        out.push((r, rod.closed, pts, segs));
    }
    out
}

/// Σ width × height × length over the reference centrelines (exact for one pass, and for
/// several passes of constant width: offset lengths are affine in the offset).
fn reference_volume(refs: &[RodRef], h: f64) -> f64 {
    refs.iter()
        .flat_map(|r| r.3.iter())
        .map(|&(w, l, len)| w * h * len * l as f64)
        .sum()
}

#[test]
fn gcode_is_well_formed_and_follows_the_layout() {
    for d in designs() {
        let s = both(&d);
        let varying = d.name.ends_with("varying");
        for single in [false, true] {
            let mut o = default_options();
            o.origin_x = 100.0;
            o.origin_y = 80.5;
            if single {
                o.max_line_width = 5.0;
            }
            let t = std::time::Instant::now();
            let g = write_paths(&s, Some(&o), &format!("{}.gcode", d.name));
            let secs = t.elapsed().as_secs_f64();
            let (paths, layer_e) = parse_gcode(&g);
            for cmd in [
                "G21\n",
                "G90\n",
                "M82\n",
                "M104 S210.0\n",
                "M109 S210.0\n",
                "M140 S60.0\n",
                "M190 S60.0\n",
                "G28\n",
            ] {
                assert!(g.contains(cmd), "{}: no {cmd}", d.name);
            }
            let h = o.layer_height;
            let refs = reference(&s.r, h, [o.origin_x, o.origin_y]);
            let top = refs
                .iter()
                .flat_map(|r| r.3.iter().map(|x| x.1))
                .max()
                .unwrap();
            assert_eq!(layer_e.len(), top, "{}: layers", d.name);
            if !varying {
                assert_eq!(top, 6, "w_n 0.6 / h 0.1");
            }
            let base = d.membrane.as_ref().unwrap().thickness;
            for p in &paths {
                assert!(
                    (p.z - (base + p.layer as f64 * h)).abs() < 1e-9,
                    "z of layer {}",
                    p.layer
                );
                assert!(
                    refs.iter().any(|r| r.0 == p.rod),
                    "ghost rods are not printed"
                );
            }
            // Passes: ceil(max vertex w_b / max line width).
            let (_, wb) = s.r.rod_vertex_widths();
            for r in &refs {
                let wmax =
                    s.r.rod_vertices(r.0)
                        .unwrap()
                        .iter()
                        .map(|&v| wb[v])
                        .fold(0.0, f64::max);
                let n = (wmax / o.max_line_width - 1e-9).ceil() as usize;
                assert!(paths
                    .iter()
                    .filter(|p| p.rod == r.0)
                    .all(|p| p.passes == n.max(1)));
            }
            let area = std::f64::consts::PI * o.filament_diameter.powi(2) / 4.0;
            let vol: f64 = layer_e.iter().sum::<f64>() * area;
            if single || !varying {
                let want = reference_volume(&refs, h);
                assert!(
                    ((vol - want) / want).abs() < 1e-9,
                    "{}: volume {vol} vs {want}",
                    d.name
                );
            }
            if single {
                // Every extruding path: consecutive rod vertices (+ origin), E per segment.
                let mut segs = 0;
                for p in &paths {
                    let r = refs.iter().find(|r| r.0 == p.rod).unwrap();
                    let pts = &r.2;
                    let n = pts.len();
                    let k0 = (0..n)
                        .find(|&k| norm(sub(pts[k], p.start)) < 1e-6)
                        .expect("path starts at a rod vertex");
                    let mut prev_e = p.e0;
                    let mut prev = p.start;
                    for (i, &(q, e)) in p.moves.iter().enumerate() {
                        let k = (k0 + i) % n;
                        let want = pts[(k + 1) % n];
                        assert!(norm(sub(q, want)) < 1e-6, "{}: {q:?} ≠ {want:?}", d.name);
                        let (w, layers, len) = r.3[k];
                        assert!(layers >= p.layer);
                        assert!((norm(sub(q, prev)) - len).abs() < 2e-6);
                        let de = w * h * len / area;
                        assert!(
                            (e - prev_e - de).abs() < 2e-9,
                            "E step {} vs {de}",
                            e - prev_e
                        );
                        prev_e = e;
                        prev = q;
                        segs += 1;
                    }
                }
                let want: usize = refs.iter().flat_map(|r| r.3.iter().map(|x| x.1)).sum();
                assert_eq!(segs, want, "{}: every segment once per layer", d.name);
            }
            eprintln!(
                "{} ({}): G-code {} bytes, {} paths, {} layers, {:.3} mm³, {:.1} ms",
                d.name,
                if single {
                    "1 pass"
                } else {
                    "passes of ≤ 0.4 mm"
                },
                g.len(),
                paths.len(),
                layer_e.len(),
                vol,
                1e3 * secs
            );
        }
    }
}

/// One path read back from the polylines format.
struct PPath {
    rod: usize,
    pass: usize,
    passes: usize,
    layer: usize,
    z: f64,
    closed: bool,
    points: Vec<[f64; 2]>,
    wh: Vec<(f64, f64)>,
}

fn parse_polylines(t: &str) -> (f64, usize, Vec<PPath>) {
    let mut lines = t.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(lines.next(), Some("kps-print-paths 1"));
    assert_eq!(lines.next(), Some("units mm"));
    let mut kv = |key: &str| -> String {
        let l = lines.next().unwrap();
        l.strip_prefix(key)
            .unwrap_or_else(|| panic!("{key}: {l}"))
            .trim()
            .to_string()
    };
    let h: f64 = kv("layer_height").parse().unwrap();
    let layers: usize = kv("layers").parse().unwrap();
    let count: usize = kv("paths").parse().unwrap();
    let mut paths = Vec::new();
    loop {
        let l = lines.next().unwrap();
        if l == "end" {
            break;
        }
        let f: std::collections::HashMap<&str, &str> = l
            .strip_prefix("path ")
            .unwrap()
            .split(' ')
            .map(|kv| kv.split_once('=').unwrap())
            .collect();
        let m: usize = f["points"].parse().unwrap();
        let mut p = PPath {
            rod: f["rod"].parse().unwrap(),
            pass: f["pass"].parse().unwrap(),
            passes: f["passes"].parse().unwrap(),
            layer: f["layer"].parse().unwrap(),
            z: f["z"].parse().unwrap(),
            closed: f["closed"] == "1",
            points: Vec::new(),
            wh: Vec::new(),
        };
        for i in 0..m {
            let v: Vec<f64> = lines
                .next()
                .unwrap()
                .split(' ')
                .map(|x| x.parse().unwrap())
                .collect();
            assert_eq!(v.len(), if i == 0 { 2 } else { 4 });
            p.points.push([v[0], v[1]]);
            if i > 0 {
                p.wh.push((v[2], v[3]));
            }
        }
        assert_eq!(lines.next(), Some("endpath"));
        paths.push(p);
    }
    assert!(lines.next().is_none());
    assert_eq!(paths.len(), count);
    (h, layers, paths)
}

#[test]
fn polylines_parse_back_to_the_layout_geometry() {
    for d in designs() {
        let s = both(&d);
        let mut o = default_options();
        o.format = KPS_PRINT_POLYLINES;
        o.origin_x = -20.0;
        o.on_fabric = false;
        o.z_offset = 0.25;
        let t = write_paths(&s, Some(&o), &format!("{}.txt", d.name));
        let (h, layers, paths) = parse_polylines(&t);
        assert_eq!(h, o.layer_height);
        let refs = reference(&s.r, h, [o.origin_x, o.origin_y]);
        let (_, wb) = s.r.rod_vertex_widths();
        assert_eq!(
            layers,
            refs.iter()
                .flat_map(|r| r.3.iter().map(|x| x.1))
                .max()
                .unwrap()
        );
        let mut vol = 0.0;
        let mut pairs = 0;
        for p in &paths {
            assert!((p.z - (0.25 + p.layer as f64 * h)).abs() < 1e-9);
            for (k, &(w, hh)) in p.wh.iter().enumerate() {
                assert_eq!(hh, h);
                vol += w * hh * norm(sub(p.points[k + 1], p.points[k]));
            }
            if p.closed {
                assert_eq!(p.points[0], *p.points.last().unwrap());
            }
            // The mirrored pass of the same layer: midpoints on the centreline.
            if p.pass < p.passes - 1 - p.pass || p.passes == 1 {
                let r = refs.iter().find(|r| r.0 == p.rod).unwrap();
                let vs = s.r.rod_vertices(p.rod).unwrap();
                let twin = paths
                    .iter()
                    .find(|q| {
                        q.rod == p.rod
                            && q.layer == p.layer
                            && q.pass == p.passes - 1 - p.pass
                            && q.points.len() == p.points.len()
                    })
                    .unwrap();
                let mut tp = twin.points.clone();
                let mut tw: Vec<f64> = twin.wh.iter().map(|x| x.0).collect();
                if !r.1 && (p.pass % 2) != (twin.pass % 2) {
                    tp.reverse(); // odd passes of open rods run backwards
                    tw.reverse();
                }
                for (i, (&a, &b)) in p.points.iter().zip(&tp).enumerate() {
                    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                    let k = r.2.iter().position(|c| norm(sub(*c, mid)) < 1e-6);
                    assert!(
                        k.is_some(),
                        "{}: point {i} midpoint {mid:?} not on the centreline",
                        d.name
                    );
                    pairs += 1;
                }
                // Segment widths: mean w_b / passes, same for the twin.
                for (k, &(w, _)) in p.wh.iter().enumerate() {
                    assert!((w - tw[k]).abs() < 1e-9);
                    let w_all = w * p.passes as f64;
                    let wmax = vs.iter().map(|&v| wb[v]).fold(0.0, f64::max);
                    assert!(w_all <= wmax + 1e-9 && w <= o.max_line_width + 1e-9);
                }
            }
        }
        assert!(pairs > 100);
        if !d.name.ends_with("varying") {
            let want = reference_volume(&refs, h);
            assert!(
                ((vol - want) / want).abs() < 1e-9,
                "{}: {vol} vs {want}",
                d.name
            );
        }
        eprintln!(
            "{}: polylines {} bytes, {} paths",
            d.name,
            t.len(),
            paths.len()
        );
    }
}

#[test]
fn print_options_defaults_and_argument_errors() {
    let o = default_options();
    assert_eq!(
        (
            o.max_line_width,
            o.layer_height,
            o.filament_diameter,
            o.print_speed,
            o.travel_speed
        ),
        (0.4, 0.1, 1.75, 30.0, 120.0)
    );
    assert_eq!(
        (o.nozzle_temperature, o.bed_temperature, o.z_offset, o.z_hop),
        (210.0, 60.0, 0.0, 1.0)
    );
    assert_eq!((o.origin_x, o.origin_y, o.fan_speed), (0.0, 0.0, 100.0));
    assert!(o.on_fabric && o.home && o.format == KPS_PRINT_GCODE);
    assert_eq!(
        kps_print_options_default(std::ptr::null_mut()),
        KpsStatus::KPS_ERROR_NULL_ARGUMENT
    );

    let s = both(&common::load("square-frame"));
    let path = tmp("errors.gcode");
    let cp = cpath(&path);
    // NULL options = defaults.
    let with_null = write_paths(&s, None, "null.gcode");
    assert_eq!(with_null, write_paths(&s, Some(&o), "default.gcode"));
    assert_eq!(
        kps_scene_write_print_paths(s.c, &o, std::ptr::null()),
        KpsStatus::KPS_ERROR_NULL_ARGUMENT
    );
    assert!(last_error().contains("path"));
    assert_eq!(
        kps_scene_write_print_paths(std::ptr::null(), &o, cp.as_ptr()),
        KpsStatus::KPS_ERROR_NULL_ARGUMENT
    );
    let garbage = 0x1234usize as *const KpsScene;
    assert_eq!(
        kps_scene_write_print_paths(garbage, &o, cp.as_ptr()),
        KpsStatus::KPS_ERROR_INVALID_HANDLE
    );
    let bad = cpath(&tmp("no-such-dir/x/p.gcode"));
    assert_eq!(
        kps_scene_write_print_paths(s.c, &o, bad.as_ptr()),
        KpsStatus::KPS_ERROR_IO
    );
    type Edit = fn(&mut KpsPrintOptions);
    let cases: &[(&str, Edit)] = &[
        ("opts.max_line_width: must be > 0", |o| {
            o.max_line_width = 0.0
        }),
        ("opts.layer_height: must be > 0 and finite (got -1)", |o| {
            o.layer_height = -1.0
        }),
        ("opts.layer_height: must be > 0 and finite (got NaN)", |o| {
            o.layer_height = f64::NAN
        }),
        ("opts.filament_diameter", |o| {
            o.filament_diameter = f64::INFINITY
        }),
        ("opts.print_speed", |o| o.print_speed = 0.0),
        ("opts.travel_speed", |o| o.travel_speed = -5.0),
        ("opts.nozzle_temperature", |o| o.nozzle_temperature = -1.0),
        ("opts.bed_temperature", |o| o.bed_temperature = f64::NAN),
        ("opts.z_offset", |o| o.z_offset = f64::INFINITY),
        ("opts.origin_x", |o| o.origin_x = f64::NAN),
        ("opts.origin_y", |o| o.origin_y = f64::NEG_INFINITY),
        ("opts.z_hop", |o| o.z_hop = -0.1),
        ("opts.fan_speed", |o| o.fan_speed = 101.0),
        (
            "opts.format: must be KPS_PRINT_GCODE (0) or KPS_PRINT_POLYLINES (1) (got 7)",
            |o| o.format = 7,
        ),
        ("opts.layer_height: 0.00001 mm needs", |o| {
            o.layer_height = 1e-5
        }),
        ("opts.max_line_width: 0.0001 mm needs", |o| {
            o.max_line_width = 1e-4
        }),
    ];
    for (want, edit) in cases {
        let mut b = o;
        edit(&mut b);
        let _ = std::fs::remove_file(&path);
        assert_eq!(
            kps_scene_write_print_paths(s.c, &b, cp.as_ptr()),
            KpsStatus::KPS_ERROR_INVALID_ARGUMENT,
            "{want}"
        );
        let msg = last_error();
        assert!(msg.contains(want), "{msg:?} lacks {want:?}");
        assert!(!path.exists(), "no file on error");
    }
}
