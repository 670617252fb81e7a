//! Forward design edits (paper §5.1; issue 8): each returns a new, fully validated design and
//! never modifies its input, so a rejected edit changes nothing. Moving control points and
//! changing widths go through `Design::with_parameters`.
//!
//! Index bookkeeping: removing a control point or a rod renumbers every later index in rods,
//! splits, anchors, constraints and `initial.z`; an anchor or constraint that names a removed
//! item is an error naming it (dropping a support silently would change the problem).

use super::spline;
use super::{Design, Initial, Rod, Selection, Widths};
use crate::error::{Error, Result};

/// Where a new rod's point comes from (`add_rod`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RodPoint {
    /// An existing control point.
    Existing(usize),
    /// A new control point at this layout position (widths: the mean of the design's).
    New([f64; 2]),
}

fn rod_index(d: &Design, rod: usize) -> Result<()> {
    if rod >= d.rods.len() {
        return Err(Error::invalid_argument(format!(
            "rod: {rod} does not exist ({} rods)",
            d.rods.len()
        )));
    }
    Ok(())
}

fn point_index(d: &Design, i: usize, what: &str) -> Result<()> {
    if i >= d.control_points.len() {
        return Err(Error::invalid_argument(format!(
            "{what}: control point {i} does not exist ({} control points)",
            d.control_points.len()
        )));
    }
    Ok(())
}

/// Validate and wrap an edit's result, prefixing the reason with what was tried.
fn checked(d: Design, what: &str) -> Result<Design> {
    d.validate().map_err(|e| {
        Error::new(
            e.kind,
            format!("{what} makes the design invalid: {}", e.message),
        )
    })?;
    Ok(d)
}

/// Append one control point with widths `wn`, `wb` (keeps uniform widths uniform when equal).
fn push_point(d: &mut Design, p: [f64; 2], wn: f64, wb: f64) -> usize {
    let q = d.control_points.len();
    for (w, v) in [(&mut d.width_normal, wn), (&mut d.width_binormal, wb)] {
        match w {
            Widths::Uniform(u) if *u == v => {}
            _ => {
                let mut all = w.expand(q);
                all.push(v);
                *w = Widths::PerPoint(all);
            }
        }
    }
    if let Initial::Z(z) = &mut d.initial {
        z.push(0.0);
    }
    d.control_points.push(p);
    q
}

fn mean(w: &Widths) -> f64 {
    match w {
        Widths::Uniform(u) => *u,
        Widths::PerPoint(v) => v.iter().sum::<f64>() / v.len().max(1) as f64,
    }
}

/// Membrane pre-stretch s (paper §4.3: fabric rest = layout / s).
pub fn set_stretch(d: &Design, stretch: f64) -> Result<Design> {
    if !(stretch.is_finite() && stretch > 0.0) {
        return Err(Error::invalid_argument(format!(
            "stretch: must be a finite number > 0 (got {stretch})"
        )));
    }
    let mut e = d.clone();
    match e.membrane.as_mut() {
        None => {
            return Err(Error::invalid_argument(
                "stretch: the design has no membrane (a rod-only scene)",
            ))
        }
        Some(m) => {
            if matches!(m.material, super::FabricMaterial::Tension { .. }) {
                return Err(Error::invalid_argument(
                    "stretch: a `tension` film has no pre-stretch",
                ));
            }
            m.stretch = stretch;
        }
    }
    checked(e, "setting the stretch")
}

/// Turn rod `rod` into a ghost rod (membrane boundary only; paper §5.1 rod removal) or back.
pub fn set_ghost(d: &Design, rod: usize, ghost: bool) -> Result<Design> {
    rod_index(d, rod)?;
    let mut e = d.clone();
    e.rods[rod].ghost = ghost;
    checked(
        e,
        &format!(
            "making rod {rod} {}",
            if ghost { "a ghost" } else { "simulated" }
        ),
    )
}

/// Add (`pin = true`) or remove a split pin at control point `point` (paper §5.1 rod
/// splitting: rods meeting there share the position only, no moment).
pub fn set_split(d: &Design, point: usize, pin: bool) -> Result<Design> {
    point_index(d, point, "point")?;
    let mut e = d.clone();
    let at = e.splits.iter().position(|&c| c == point);
    match (pin, at) {
        (true, None) => e.splits.push(point),
        (false, Some(k)) => {
            e.splits.remove(k);
        }
        _ => return Ok(e), // already as asked
    }
    checked(
        e,
        &format!(
            "{} a split at control point {point}",
            if pin { "adding" } else { "removing" }
        ),
    )
}

/// Insert a new control point into rod `rod` on its spline at parameter `t` (segment
/// ⌊t⌋, local u = t − ⌊t⌋; 0 < t < segments), widths from the same Catmull-Rom basis.
/// The curve is re-interpolated through the new point, so the adjacent segments change
/// slightly (Catmull-Rom is not refinable). Returns (design, new control point index).
pub fn insert_point(d: &Design, rod: usize, t: f64) -> Result<(Design, usize)> {
    rod_index(d, rod)?;
    let r = &d.rods[rod];
    let segs = spline::segment_count(r.points.len(), r.closed);
    if !(t.is_finite() && t > 0.0 && t < segs as f64) {
        return Err(Error::invalid_argument(format!(
            "t: spline parameter {t} is outside (0, {segs}) for rod {rod}"
        )));
    }
    let k = (t.floor() as usize).min(segs - 1);
    let u = t - k as f64;
    if !(1e-9..=1.0 - 1e-9).contains(&u) {
        return Err(Error::invalid_argument(format!(
            "t: {t} is at control point {} of rod {rod}; split there with the control-point form",
            r.points[(k + usize::from(u > 0.5)) % r.points.len()]
        )));
    }
    let row = spline::row(&r.points, r.closed, k, u);
    let q = d.control_points.len();
    let p = row.eval2(&d.control_points);
    // A uniform width stays exactly uniform (the basis sums to 1 only up to round-off).
    let interp = |w: &Widths| match w {
        Widths::Uniform(u) => *u,
        Widths::PerPoint(v) => row.eval1(v),
    };
    let (wn, wb) = (interp(&d.width_normal), interp(&d.width_binormal));
    let mut e = d.clone();
    let i = push_point(&mut e, p, wn, wb);
    if let Initial::Z(z) = &mut e.initial {
        let zq = z[..q].to_vec();
        z[i] = row.eval1(&zq);
    }
    e.rods[rod].points.insert(k + 1, i);
    Ok((
        checked(
            e,
            &format!("inserting a control point into rod {rod} at t = {t}"),
        )?,
        i,
    ))
}

/// Split rod `rod` at spline parameter `t`: a new control point there (`insert_point`) made
/// a split pin. Returns (design, the pin's control point index).
pub fn split_rod_at(d: &Design, rod: usize, t: f64) -> Result<(Design, usize)> {
    let (e, i) = insert_point(d, rod, t)?;
    Ok((set_split(&e, i, true)?, i))
}

/// Remove control point `point` from every rod through it (and from splits); each such rod
/// must keep enough points. Later indices shift down by one.
pub fn remove_point(d: &Design, point: usize) -> Result<Design> {
    point_index(d, point, "point")?;
    let mut e = d.clone();
    for (r, rod) in e.rods.iter_mut().enumerate() {
        rod.points.retain(|&c| c != point);
        let min = if rod.closed { 3 } else { 2 };
        if rod.points.len() < min {
            return Err(Error::invalid_argument(format!(
                "point: removing control point {point} leaves rod {r} with {} points \
                 (a{} rod needs {min}); remove the rod instead",
                rod.points.len(),
                if rod.closed { " closed" } else { "n open" }
            )));
        }
    }
    e.splits.retain(|&c| c != point);
    remove_points(e, &[point], "removing control point")
}

/// Drop the (unused) control points `gone` (sorted), renumbering every index.
fn remove_points(mut e: Design, gone: &[usize], what: &str) -> Result<Design> {
    let q = e.control_points.len();
    let mut map = vec![None; q];
    let mut next = 0;
    for (i, m) in map.iter_mut().enumerate() {
        if !gone.contains(&i) {
            *m = Some(next);
            next += 1;
        }
    }
    let re = |i: usize| map[i].expect("only removed points are unmapped");
    for rod in &mut e.rods {
        rod.points.iter_mut().for_each(|c| *c = re(*c));
    }
    e.splits = e.splits.iter().map(|&c| re(c)).collect();
    for (name, sels) in [
        (
            "anchors",
            e.anchors
                .iter_mut()
                .map(|a| &mut a.selection)
                .collect::<Vec<_>>(),
        ),
        ("constraints", e.constraints.iter_mut().collect::<Vec<_>>()),
    ] {
        for (k, sel) in sels.into_iter().enumerate() {
            if let Selection::Points(p) = sel {
                if let Some(&c) = p.iter().find(|&&c| map[c].is_none()) {
                    return Err(Error::invalid_argument(format!(
                        "{what}: {name}[{k}] selects control point {c}; edit that selection first"
                    )));
                }
                p.iter_mut().for_each(|c| *c = re(*c));
            }
        }
    }
    let keep = |w: &Widths| match w {
        Widths::Uniform(u) => Widths::Uniform(*u),
        Widths::PerPoint(v) => Widths::PerPoint(
            v.iter()
                .enumerate()
                .filter(|(i, _)| map[*i].is_some())
                .map(|(_, x)| *x)
                .collect(),
        ),
    };
    e.width_normal = keep(&e.width_normal);
    e.width_binormal = keep(&e.width_binormal);
    if let Initial::Z(z) = &mut e.initial {
        *z = z
            .iter()
            .enumerate()
            .filter(|(i, _)| map[*i].is_some())
            .map(|(_, x)| *x)
            .collect();
    }
    e.control_points = e
        .control_points
        .iter()
        .enumerate()
        .filter(|(i, _)| map[*i].is_some())
        .map(|(_, p)| *p)
        .collect();
    checked(e, what)
}

/// Add a rod through `points` (existing or new control points). Returns (design, rod index).
pub fn add_rod(d: &Design, points: &[RodPoint], closed: bool) -> Result<(Design, usize)> {
    let mut e = d.clone();
    let (wn, wb) = (mean(&d.width_normal), mean(&d.width_binormal));
    let mut idx = Vec::with_capacity(points.len());
    for (k, p) in points.iter().enumerate() {
        match *p {
            RodPoint::Existing(i) => {
                point_index(d, i, &format!("points[{k}]"))?;
                idx.push(i);
            }
            RodPoint::New(xy) => {
                if !(xy[0].is_finite() && xy[1].is_finite()) {
                    return Err(Error::invalid_argument(format!(
                        "points[{k}]: position ({}, {}) is not finite",
                        xy[0], xy[1]
                    )));
                }
                idx.push(push_point(&mut e, xy, wn, wb));
            }
        }
    }
    e.rods.push(Rod {
        points: idx,
        closed,
        ghost: false,
    });
    let r = e.rods.len() - 1;
    Ok((checked(e, &format!("adding rod {r}"))?, r))
}

/// Remove rod `rod`; control points no other rod uses go with it. Later rod indices shift.
pub fn remove_rod(d: &Design, rod: usize) -> Result<Design> {
    rod_index(d, rod)?;
    let mut e = d.clone();
    for (name, sels) in [
        (
            "anchors",
            e.anchors.iter().map(|a| &a.selection).collect::<Vec<_>>(),
        ),
        ("constraints", e.constraints.iter().collect::<Vec<_>>()),
    ] {
        for (k, s) in sels.iter().enumerate() {
            if let Selection::Rods(r) = s {
                if r.contains(&rod) {
                    return Err(Error::invalid_argument(format!(
                        "rod: {name}[{k}] selects rod {rod}; edit that selection first"
                    )));
                }
            }
        }
    }
    let removed = e.rods.remove(rod);
    for s in e
        .anchors
        .iter_mut()
        .map(|a| &mut a.selection)
        .chain(e.constraints.iter_mut())
    {
        if let Selection::Rods(r) = s {
            r.iter_mut().filter(|x| **x > rod).for_each(|x| *x -= 1);
        }
    }
    let mut gone: Vec<usize> = removed
        .points
        .iter()
        .copied()
        .filter(|c| !e.rods.iter().any(|r| r.points.contains(c)))
        .collect();
    gone.sort_unstable();
    gone.dedup();
    e.splits.retain(|c| !gone.contains(c));
    remove_points(e, &gone, &format!("removing rod {rod}"))
}
