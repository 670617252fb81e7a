//! Other stable states (`Scene::find_states`) and the continuity of cold deploys: per design,
//! the default cold deploy, the states six probes find on its mesh, and cold deploys of the
//! design with a control point moved by ±1e-9 mm or the whole layout rotated, compared with
//! it directly (their own meshes; control points after rigid alignment).

use crate::drags::cases;
use kps::design::{FabricMaterial, Selection};
use kps::scene::StateSearch;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::{Design, Scene};
use std::fmt::Write;
use std::time::Instant;

/// Control-point positions (reported) of a solved scene, 3 per point.
fn control_points(s: &Scene) -> Vec<f64> {
    let x = s.reported_positions();
    (0..s.design.control_points.len())
        .filter_map(|i| s.control_point_vertex(i))
        .flat_map(|v| x[v])
        .collect()
}

/// The part of each control point's vertex (disconnected parts align separately).
fn control_point_parts(s: &Scene) -> Vec<usize> {
    (0..s.design.control_points.len())
        .filter_map(|i| s.control_point_vertex(i))
        .map(|v| s.model.component[v])
        .collect()
}

/// The design turned by `deg` about the origin in the layout plane: control points, hole
/// seeds, region selections, anchor offsets and an orthotropic fabric's direction.
fn rotated(d: &Design, deg: f64) -> Design {
    let (sn, cs) = deg.to_radians().sin_cos();
    let rot = |p: &mut [f64; 2]| *p = [cs * p[0] - sn * p[1], sn * p[0] + cs * p[1]];
    let mut e = d.clone();
    e.control_points.iter_mut().for_each(rot);
    if let Some(m) = e.membrane.as_mut() {
        m.holes.iter_mut().for_each(rot);
        if let FabricMaterial::Stvk {
            direction: Some(a), ..
        } = &mut m.material
        {
            *a += deg;
        }
    }
    let region = |s: &mut Selection| {
        if let Selection::Region(r) = s {
            r.iter_mut().for_each(rot);
        }
    };
    for a in &mut e.anchors {
        region(&mut a.selection);
        let mut o = [a.offset[0], a.offset[1]];
        rot(&mut o);
        a.offset = [o[0], o[1], a.offset[2]];
    }
    e.constraints.iter_mut().for_each(region);
    e
}

fn moved(d: &Design, cp: usize, dx: f64) -> Design {
    let mut p = d.parameters();
    p[2 * cp] += dx;
    d.with_parameters(&p).unwrap()
}

pub fn states(md: &mut String, quick: bool) {
    let search = StateSearch::default();
    let _ = writeln!(md, "\n## Other stable states and continuity\n");
    let _ = writeln!(
        md,
        "Per design: the default cold deploy (iterations, seconds, energy N·mm); `find_states` with {} probes (each a cold deploy of the design with one control point moved by {:e} mm, or the opposite `initial` where the problem is not mirror-symmetric, re-solved on the deploy's own mesh): the probes that came back to the deployed state and their spread (largest control-point RMS distance, mm: drift along near-zero-energy modes), the other distinct stable states (more than {} mm apart at the control points after rigid alignment of each part and more than {:e} apart in relative energy) with energy and distance, and the search's seconds. Continuity: cold deploys with control point 0 moved by +1e-9 and −1e-9 mm and control point ⌊n/2⌋ by +1e-9 mm, each on its own mesh (vertex count), compared directly with the default deploy (control-point RMS after rigid alignment of each part, mm; energy); the same for the whole layout rotated by 30°, 45° and 90°.\n",
        search.probes, search.perturbation, search.distinct, search.same_energy
    );
    let _ = writeln!(md, "| design | V | cold: it / s / E | back (spread mm) | other states: E @ RMS mm (hits) | search s | ±1e-9 continuity: V / E / RMS mm | rotated 30° / 45° / 90°: V / E / RMS mm |\n|---|---|---|---|---|---|---|---|");
    for case in cases(quick) {
        eprintln!("states: {}", case.name);
        let newton = NewtonSettings::default();
        let mut s = Scene::new(&case.design).unwrap();
        let (r, res) = s.solve(&newton, &mut no_progress);
        if res.is_err() || !r.stable {
            let _ = writeln!(
                md,
                "| {} | {} | cold solve failed | | | | | |",
                case.name,
                s.layout.len()
            );
            continue;
        }
        let base = control_points(&s);
        let parts = control_point_parts(&s);
        let t = Instant::now();
        let found = s.find_states(&newton, &search, &mut |_, _| false);
        let secs = t.elapsed().as_secs_f64();
        let (back, others) = match &found {
            Ok(rep) => (
                format!(
                    "{} of {} ({:.3})",
                    rep.current, rep.probes, rep.current_spread
                ),
                if s.found_states().is_empty() {
                    "none".to_string()
                } else {
                    s.found_states()
                        .iter()
                        .map(|f| format!("{:.5} @ {:.2} ({})", f.energy, f.rms, f.hits))
                        .collect::<Vec<_>>()
                        .join(", ")
                },
            ),
            Err(e) => (format!("error: {e}"), String::new()),
        };
        let n = case.design.control_points.len();
        let compare = |d: &Design| {
            let mut p = Scene::new(d).unwrap();
            let (pr, pres) = p.solve(&newton, &mut no_progress);
            if pres.is_ok() && pr.stable {
                format!(
                    "{} / {:.5} / {:.3}",
                    p.layout.len(),
                    pr.energy,
                    kps::align::aligned_distance_by_part(&control_points(&p), &base, &parts).0
                )
            } else {
                format!("{} / not converged", p.layout.len())
            }
        };
        let cont: Vec<String> = [(0, 1e-9), (0, -1e-9), (n / 2, 1e-9)]
            .iter()
            .map(|&(cp, dx)| compare(&moved(&case.design, cp, dx)))
            .collect();
        let turned: Vec<String> = [30.0, 45.0, 90.0]
            .iter()
            .map(|&a| compare(&rotated(&case.design, a)))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} / {:.2} / {:.5} | {} | {} | {:.1} | {} | {} |",
            case.name,
            s.layout.len(),
            r.iterations,
            r.seconds,
            r.energy,
            back,
            others,
            secs,
            cont.join("; "),
            turned.join("; ")
        );
    }
}
