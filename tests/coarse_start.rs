//! The coarse start of a solve from the flat layout (NewtonSettings::coarse_start_vertices):
//! the same equilibrium as the direct solve, progress numbering, cancel, and the opt-out.
mod common;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::Scene;

/// Settings with the coarse start from `vertices` (the default 2000 is above every bundled
/// design without anchors, the anchored catenoid has 2 639 vertices; the square frame has ≈ 1 800 vertices, its coarse levels ≈ 500 and ≈ 150).
fn with_coarse(vertices: usize) -> NewtonSettings {
    NewtonSettings {
        coarse_start_vertices: vertices,
        ..Default::default()
    }
}

fn flat_positions(s: &Scene) -> Vec<f64> {
    s.positions.iter().flatten().copied().collect()
}

#[test]
fn coarse_start_reaches_the_direct_solves_equilibrium() {
    let d = common::load("square-frame");
    let mut direct = Scene::new(&d).unwrap();
    let (rd, res) = direct.solve(&with_coarse(0), &mut no_progress);
    res.unwrap();
    assert!(rd.stable && !rd.message.contains("coarse start"));

    let mut coarse = Scene::new(&d).unwrap();
    assert!(coarse.positions.len() >= 1000);
    let mut calls: Vec<u32> = Vec::new();
    let (rc, res) = coarse.solve(&with_coarse(1000), &mut |it, _, _| {
        calls.push(it);
        false
    });
    res.unwrap();
    assert!(rc.stable, "{}", rc.message);
    assert!(
        rc.message.starts_with("coarse start seeded the solve"),
        "{}",
        rc.message
    );
    // Numbers run 0, 1, …, iterations across the levels (one call per iterate), and the
    // history holds every level's iterates.
    assert_eq!(calls, (0..=rc.iterations).collect::<Vec<u32>>());
    assert_eq!(rc.history.len(), rc.iterations as usize + 2);
    assert_eq!(rd.coarse_records, 0);
    // Within each level the iterates that stand (`common::standing`) never increase the
    // energy.
    let (levels, last) = rc.history.split_at(rc.coarse_records);
    for part in [levels, last] {
        assert!(!part.is_empty());
        for w in common::standing(part).windows(2) {
            assert!(w[1].energy <= w[0].energy * (1.0 + 1e-10), "{w:?}");
        }
    }

    // Same equilibrium: energies to the solver tolerance, shapes after the rigid alignment
    // (the two gauges differ) to 1e-6 of the diameter (residual 1e-9 with λ_min ≈ 6e-7 in
    // DOF units bounds the distance between the two converged iterates well below that).
    let rel = (rc.energy - rd.energy).abs() / rd.energy.abs();
    assert!(rel < 1e-9, "energies {} vs {}", rc.energy, rd.energy);
    let a = common::aligned(&flat_positions(&coarse), &flat_positions(&direct));
    let b = flat_positions(&direct);
    let dmax = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(
        dmax < 1e-6 * direct.diameter(),
        "max distance {dmax:.3e} mm (diameter {:.1} mm)",
        direct.diameter()
    );
    // Both land on the `initial: up` branch.
    let zsum = |s: &Scene| s.positions.iter().map(|p| p[2]).sum::<f64>();
    assert!(zsum(&coarse) > 0.0 && zsum(&direct) > 0.0);
}

#[test]
fn cancel_during_the_coarse_levels_leaves_the_scene_flat() {
    let d = common::load("square-frame");
    let mut s = Scene::new(&d).unwrap();
    let before = flat_positions(&s);
    let mut n = 0;
    let (rep, res) = s.solve(&with_coarse(1000), &mut |_, _, _| {
        n += 1;
        n >= 10
    });
    assert_eq!(res.unwrap_err().kind, kps::ErrorKind::Cancelled);
    assert!(!rep.stable);
    assert!(rep.message.contains("coarse start"), "{}", rep.message);
    assert_eq!(
        flat_positions(&s),
        before,
        "a cancelled coarse start moved the scene"
    );
    // The scene still solves afterwards (the same as a fresh one would).
    let (rep, res) = s.solve(&with_coarse(1000), &mut no_progress);
    res.unwrap();
    assert!(rep.stable);
}

#[test]
fn anchored_designs_and_scenes_below_the_threshold_solve_directly() {
    // The elastica is anchored (its supports move by continuation stages).
    let mut s = Scene::new(&common::load("elastica")).unwrap();
    let (rep, res) = s.solve(&with_coarse(100), &mut no_progress);
    res.unwrap();
    assert!(!rep.message.contains("coarse start"), "{}", rep.message);
    // disk-cross (≈ 1 400 vertices) is below the default threshold.
    let mut s = Scene::new(&common::load("disk-cross")).unwrap();
    assert!(s.positions.len() < NewtonSettings::default().coarse_start_vertices);
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(!rep.message.contains("coarse start"), "{}", rep.message);
}

#[test]
fn seeding_a_scene_from_its_own_equilibrium_reproduces_it() {
    // Same design and mesh: every vertex lands on itself, junction rotations are copied and
    // the twists are recovered from the old material frames (on the branches that keep each
    // stencil's twist within ±π), so the seed is the old equilibrium again: same energy
    // (round-off of the re-transported reference frames, ≪ 1e-9 relative) and a re-solve
    // that is converged from the start. Disk-cross has junctions (T and X) and rods that
    // twist, where zero twists gave a seed energy far above the equilibrium's.
    let d = common::load("disk-cross");
    let mut old = Scene::new(&d).unwrap();
    let (rep, res) = old.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(rep.stable);
    let mut s = Scene::new(&d).unwrap();
    assert!(s.seed_from(&old));
    let e_old: f64 = old.model.energy_terms(&old.state).iter().sum();
    let terms = s.model.energy_terms(&s.state);
    let e_seed: f64 = terms.iter().sum();
    assert!(
        (e_seed - e_old).abs() <= 1e-9 * e_old,
        "seed energy {e_seed} ({terms:?}) vs equilibrium {e_old}"
    );
    let (rep2, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(
        rep2.stable && rep2.iterations <= 2,
        "{} iterations",
        rep2.iterations
    );
}

/// What the C callbacks saw: (phase, level, levels, stage, stages, iteration, fraction) from
/// `progress_info` and the iteration numbers of `progress`.
#[derive(Default)]
struct Seen {
    info: Vec<(u32, u32, u32, u32, u32, u32, f64)>,
    plain: Vec<u32>,
}

extern "C" fn on_info(p: *const kps::ffi::KpsProgress, user: *mut std::ffi::c_void) -> i32 {
    // SAFETY: `user` is the &mut Seen passed in the options; `p` is valid during the call.
    let (seen, p) = unsafe { (&mut *(user as *mut Seen), &*p) };
    seen.info.push((
        p.phase,
        p.level,
        p.levels,
        p.stage,
        p.stages,
        p.iteration,
        p.fraction,
    ));
    0
}

extern "C" fn on_plain(it: u32, _r: f64, _e: f64, user: *mut std::ffi::c_void) -> i32 {
    // SAFETY: as in `on_info`.
    unsafe { (*(user as *mut Seen)).plain.push(it) };
    0
}

/// `progress_info` through the C API: the coarse start's levels come first (coarsest = 1),
/// then the scene's own mesh; anchored designs report their support stages in order; the
/// iteration numbers are the plain callback's; the fraction stays in [0, 1], never decreases,
/// is 1 at the converged end, and gives the coarsest level the first 70 %.
#[test]
fn progress_reports_phases_and_a_monotone_fraction() {
    use kps::ffi::*;
    for (name, coarse) in [("square-frame", 1000u32), ("elastica", 2000)] {
        let s = common::abi::scene(&common::load(name));
        let mut o = std::mem::MaybeUninit::<KpsSolveOptions>::uninit();
        assert_eq!(kps_solve_options_default(o.as_mut_ptr()), KpsStatus::KPS_OK);
        // SAFETY: initialized by kps_solve_options_default.
        let mut o = unsafe { o.assume_init() };
        let mut seen = Seen::default();
        o.coarse_start_vertices = coarse;
        o.progress = Some(on_plain);
        o.progress_info = Some(on_info);
        o.user_data = &mut seen as *mut Seen as *mut std::ffi::c_void;
        let mut r = std::mem::MaybeUninit::<KpsSolveReport>::uninit();
        assert_eq!(kps_scene_solve(s.0, &o, r.as_mut_ptr()), KpsStatus::KPS_OK);
        let its: Vec<u32> = seen.info.iter().map(|i| i.5).collect();
        assert_eq!(
            its, seen.plain,
            "{name}: both callbacks see the same iterates"
        );
        let f: Vec<f64> = seen.info.iter().map(|i| i.6).collect();
        assert!(
            f.windows(2).all(|w| w[1] >= w[0]),
            "{name}: fraction decreased"
        );
        assert!(f.iter().all(|&x| (0.0..=1.0).contains(&x)));
        assert_eq!(*f.last().unwrap(), 1.0, "{name}: converged end");
        // Phases in order, levels and stages nondecreasing, consistent counts.
        let key = |i: &(u32, u32, u32, u32, u32, u32, f64)| {
            (
                i.1,
                if i.0 == KPS_PHASE_FINAL {
                    u32::MAX
                } else {
                    i.3
                },
            )
        };
        assert!(
            seen.info.windows(2).all(|w| key(&w[1]) >= key(&w[0])),
            "{name}: phases out of order"
        );
        let last = seen.info.last().unwrap();
        assert_eq!(
            (last.0, last.1),
            (KPS_PHASE_FINAL, last.2),
            "{name}: ends on the own mesh"
        );
        let levels = last.2;
        let phases: std::collections::BTreeSet<u32> = seen.info.iter().map(|i| i.0).collect();
        eprintln!(
            "{name}: {} reports, {levels} levels, phases {phases:?}, fraction at half the iterations {:.2}",
            seen.info.len(),
            f[f.len() / 2]
        );
        if name == "square-frame" {
            assert!(levels >= 2, "a coarse start from 1000 vertices");
            // The coarsest level is the first 70 % of the bar (it takes most of the time).
            for i in &seen.info {
                if i.1 == 1 {
                    assert!(i.6 <= 0.7 + 1e-12, "coarsest level at {}", i.6);
                } else {
                    assert!(i.6 >= 0.7 - 1e-12, "level {} at {}", i.1, i.6);
                }
            }
            assert!(seen
                .info
                .iter()
                .any(|i| i.0 == KPS_PHASE_COARSE && i.1 == 1));
        } else {
            assert_eq!(levels, 1, "anchored designs solve directly");
            let stages = seen.info[0].4;
            assert!(stages >= 2 && seen.info.iter().any(|i| i.0 == KPS_PHASE_STAGE));
        }
    }
}

/// The fraction done tracks the iterations, not the residual's first fast decades: on
/// square-frame solved directly (106 iterations), the fraction after 2 iterations stays below
/// 0.1 (measured 0.05; the former log-residual rule said 0.41) and the mean |fraction − i/N|
/// over the solve is at most 0.2 (measured 0.12; the former rule 0.24).
#[test]
fn progress_fraction_follows_the_iterations() {
    let mut s = kps::Scene::new(&common::load("square-frame")).unwrap();
    let set = kps::solve::newton::NewtonSettings {
        coarse_start_vertices: 0,
        ..Default::default()
    };
    let mut f: Vec<f64> = Vec::new();
    let (rep, res) = s.solve_phased(&set, &mut |p| {
        f.push(p.fraction);
        false
    });
    assert!(res.is_ok() && rep.stable, "{}", rep.message);
    let n = f.len();
    let dev = f
        .iter()
        .enumerate()
        .map(|(i, x)| (x - i as f64 / (n - 1) as f64).abs())
        .sum::<f64>()
        / n as f64;
    eprintln!(
        "square-frame: {} iterations, fraction after 2: {:.3}, mean |f - i/N| {dev:.3}",
        rep.iterations, f[2]
    );
    assert!(f[2] < 0.1, "fraction after 2 iterations: {}", f[2]);
    assert!(dev <= 0.2, "mean deviation {dev}");
    assert_eq!(*f.last().unwrap(), 1.0);
}
