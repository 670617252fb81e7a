//! Design file v1: JSON reading with path-named errors, value validation, and writing.
//!
//! Reading goes through `serde_json::Value` (syntax errors carry line and column) and then a
//! hand-written typed walk, so every error can name the JSON path (`rods[3].points[2]`) and
//! unknown keys are rejected at every level.

use super::*;
use crate::error::Num;
use serde_json::{Map, Value};

/// Documented size limits: inputs beyond them are rejected quickly instead of exhausting memory.
pub const MAX_CONTROL_POINTS: usize = 100_000;
pub const MAX_RODS: usize = 100_000;
pub const MAX_JSON_BYTES: usize = 64 << 20;

fn err(path: &str, reason: impl std::fmt::Display) -> Error {
    Error::invalid_design(format!("{path}: {reason}"))
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// An object being read: remembers its path and which keys were consumed.
struct Obj<'a> {
    map: &'a Map<String, Value>,
    path: String,
    allowed: &'static [&'static str],
}

impl<'a> Obj<'a> {
    fn new(v: &'a Value, path: &str, allowed: &'static [&'static str]) -> Result<Self> {
        let map = v.as_object().ok_or_else(|| {
            err(
                if path.is_empty() { "(document)" } else { path },
                format!("expected an object, found {}", type_name(v)),
            )
        })?;
        for k in map.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(err(
                    &join(path, k),
                    format!("unknown key (allowed here: {})", allowed.join(", ")),
                ));
            }
        }
        Ok(Obj {
            map,
            path: path.to_string(),
            allowed,
        })
    }
    fn p(&self, key: &str) -> String {
        debug_assert!(self.allowed.contains(&key));
        join(&self.path, key)
    }
    fn get(&self, key: &str) -> Option<&'a Value> {
        self.map.get(key).filter(|v| !v.is_null())
    }
    fn req(&self, key: &str) -> Result<&'a Value> {
        self.get(key)
            .ok_or_else(|| err(&self.p(key), "missing required field"))
    }
}

fn num(v: &Value, path: &str) -> Result<f64> {
    let x = v
        .as_f64()
        .ok_or_else(|| err(path, format!("expected a number, found {}", type_name(v))))?;
    if !x.is_finite() {
        return Err(err(path, "not a finite number"));
    }
    Ok(x)
}

fn positive(v: &Value, path: &str) -> Result<f64> {
    let x = num(v, path)?;
    if x <= 0.0 {
        return Err(err(path, format!("must be positive, got {}", Num(x))));
    }
    Ok(x)
}

fn boolean(v: &Value, path: &str) -> Result<bool> {
    v.as_bool()
        .ok_or_else(|| err(path, format!("expected a boolean, found {}", type_name(v))))
}

fn array<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>> {
    v.as_array()
        .ok_or_else(|| err(path, format!("expected an array, found {}", type_name(v))))
}

fn index(v: &Value, path: &str) -> Result<usize> {
    match v.as_u64() {
        Some(i) => Ok(i as usize),
        None => Err(err(
            path,
            format!(
                "expected a non-negative integer index, found {}",
                match v {
                    Value::Number(n) => n.to_string(),
                    other => type_name(other).to_string(),
                }
            ),
        )),
    }
}

fn index_list(v: &Value, path: &str) -> Result<Vec<usize>> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(k, x)| index(x, &format!("{path}[{k}]")))
        .collect()
}

fn point2(v: &Value, path: &str) -> Result<[f64; 2]> {
    let a = array(v, path)?;
    if a.len() != 2 {
        return Err(err(
            path,
            format!("expected [x, y], found {} values", a.len()),
        ));
    }
    Ok([
        num(&a[0], &format!("{path}[0]"))?,
        num(&a[1], &format!("{path}[1]"))?,
    ])
}

fn points2(v: &Value, path: &str) -> Result<Vec<[f64; 2]>> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(k, x)| point2(x, &format!("{path}[{k}]")))
        .collect()
}

fn widths(v: &Value, path: &str) -> Result<Widths> {
    match v {
        Value::Array(a) => Ok(Widths::PerPoint(
            a.iter()
                .enumerate()
                .map(|(k, x)| num(x, &format!("{path}[{k}]")))
                .collect::<Result<_>>()?,
        )),
        _ => Ok(Widths::Uniform(num(v, path)?)),
    }
}

fn selection(o: &Obj, path: &str) -> Result<Selection> {
    let present: Vec<&str> = ["points", "rods", "region"]
        .into_iter()
        .filter(|k| o.get(k).is_some())
        .collect();
    match present.as_slice() {
        ["points"] => Ok(Selection::Points(index_list(
            o.req("points")?,
            &o.p("points"),
        )?)),
        ["rods"] => Ok(Selection::Rods(index_list(o.req("rods")?, &o.p("rods"))?)),
        ["region"] => Ok(Selection::Region(points2(
            o.req("region")?,
            &o.p("region"),
        )?)),
        [] => Err(err(path, "needs one of \"points\", \"rods\" or \"region\"")),
        _ => Err(err(
            path,
            format!(
                "has {} selectors; give exactly one of points, rods, region",
                present.len()
            ),
        )),
    }
}

fn fabric_material(v: &Value, path: &str) -> Result<FabricMaterial> {
    let o = Obj::new(
        v,
        path,
        &["model", "young", "poisson", "shear", "direction", "tension"],
    )?;
    let model = o.req("model")?;
    let model = model.as_str().ok_or_else(|| {
        err(
            &o.p("model"),
            format!("expected a string, found {}", type_name(model)),
        )
    })?;
    match model {
        "stvk" => {
            if o.get("tension").is_some() {
                return Err(err(&o.p("tension"), "only allowed with model \"tension\""));
            }
            let yv = o.req("young")?;
            let young = match yv {
                Value::Array(a) => {
                    if a.len() != 2 {
                        return Err(err(
                            &o.p("young"),
                            format!(
                                "orthotropic young must be [E1, E2], found {} values",
                                a.len()
                            ),
                        ));
                    }
                    StvkYoung::Orthotropic([
                        num(&a[0], &format!("{}[0]", o.p("young")))?,
                        num(&a[1], &format!("{}[1]", o.p("young")))?,
                    ])
                }
                _ => StvkYoung::Isotropic(num(yv, &o.p("young"))?),
            };
            let poisson = num(o.req("poisson")?, &o.p("poisson"))?;
            let shear = o.get("shear").map(|s| num(s, &o.p("shear"))).transpose()?;
            let direction = o
                .get("direction")
                .map(|s| num(s, &o.p("direction")))
                .transpose()?;
            Ok(FabricMaterial::Stvk {
                young,
                poisson,
                shear,
                direction,
            })
        }
        "tension" => {
            for k in ["young", "poisson", "shear", "direction"] {
                if o.get(k).is_some() {
                    return Err(err(&o.p(k), "only allowed with model \"stvk\""));
                }
            }
            Ok(FabricMaterial::Tension {
                tension: num(o.req("tension")?, &o.p("tension"))?,
            })
        }
        other => Err(err(
            &o.p("model"),
            format!("unknown model \"{other}\" (expected \"stvk\" or \"tension\")"),
        )),
    }
}

/// Parse and fully validate a design from JSON text.
pub fn from_json(text: &str) -> Result<Design> {
    if text.len() > MAX_JSON_BYTES {
        return Err(Error::new(
            crate::error::ErrorKind::Parse,
            format!(
                "design JSON is {} bytes; the limit is {MAX_JSON_BYTES}",
                text.len()
            ),
        ));
    }
    let v: Value = serde_json::from_str(text).map_err(|e| {
        // serde_json's message ends with its own " at line L column C": say the position once.
        let msg = e.to_string();
        let suffix = format!(" at line {} column {}", e.line(), e.column());
        Error::new(
            crate::error::ErrorKind::Parse,
            format!(
                "JSON syntax error at line {}, column {}: {}",
                e.line(),
                e.column(),
                msg.strip_suffix(&suffix).unwrap_or(&msg)
            ),
        )
    })?;
    let d = from_value(&v)?;
    // After from_value: every key is known, so a repeat is a real slip (the last would win).
    if let Some(path) = super::duplicate_keys::first_duplicate(text) {
        return Err(Error::invalid_design(format!(
            "{path}: duplicate key (it appears more than once in its object)"
        )));
    }
    d.validate()?;
    Ok(d)
}

fn from_value(v: &Value) -> Result<Design> {
    let o = Obj::new(
        v,
        "",
        &[
            "kps",
            "name",
            "control_points",
            "widths",
            "width_bounds",
            "rods",
            "splits",
            "rod_material",
            "membrane",
            "resolution",
            "anchors",
            "constraints",
            "initial",
        ],
    )?;
    let ver = o.req("kps")?;
    match ver.as_u64() {
        Some(FORMAT_VERSION) => {}
        _ => {
            return Err(err(
                "kps",
                format!(
                    "unsupported format version {ver} (this build reads version {FORMAT_VERSION})"
                ),
            ))
        }
    }
    let name = match o.get("name") {
        None => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(other) => {
            return Err(err(
                "name",
                format!("expected a string, found {}", type_name(other)),
            ))
        }
    };
    let cpv = array(o.req("control_points")?, "control_points")?;
    if cpv.len() > MAX_CONTROL_POINTS {
        return Err(err(
            "control_points",
            format!(
                "{} control points exceed the limit of {MAX_CONTROL_POINTS}",
                cpv.len()
            ),
        ));
    }
    let control_points = points2(o.req("control_points")?, "control_points")?;

    let wo = Obj::new(o.req("widths")?, "widths", &["normal", "binormal"])?;
    let width_normal = widths(wo.req("normal")?, "widths.normal")?;
    let width_binormal = widths(wo.req("binormal")?, "widths.binormal")?;
    let width_bounds = match o.get("width_bounds") {
        Some(b) => point2(b, "width_bounds")?,
        None => {
            let all: Vec<f64> = (0..control_points.len())
                .flat_map(|i| [width_normal.at_or(i), width_binormal.at_or(i)])
                .collect();
            // Default: the widths as given may not change in inverse design beyond ×0.5 … ×2.
            let lo = all.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = all.iter().cloned().fold(0.0, f64::max);
            if all.is_empty() {
                [0.1, 10.0]
            } else {
                [0.5 * lo, 2.0 * hi]
            }
        }
    };

    let rv = array(o.req("rods")?, "rods")?;
    if rv.len() > MAX_RODS {
        return Err(err(
            "rods",
            format!("{} rods exceed the limit of {MAX_RODS}", rv.len()),
        ));
    }
    let mut rods = Vec::with_capacity(rv.len());
    for (r, x) in rv.iter().enumerate() {
        let path = format!("rods[{r}]");
        let ro = Obj::new(x, &path, &["points", "closed", "ghost"])?;
        rods.push(Rod {
            points: index_list(ro.req("points")?, &ro.p("points"))?,
            closed: ro
                .get("closed")
                .map(|b| boolean(b, &ro.p("closed")))
                .transpose()?
                .unwrap_or(false),
            ghost: ro
                .get("ghost")
                .map(|b| boolean(b, &ro.p("ghost")))
                .transpose()?
                .unwrap_or(false),
        });
    }
    let splits = o
        .get("splits")
        .map(|s| index_list(s, "splits"))
        .transpose()?
        .unwrap_or_default();

    let mo = Obj::new(
        o.req("rod_material")?,
        "rod_material",
        &["young", "poisson"],
    )?;
    let rod_material = RodMaterial {
        young: num(mo.req("young")?, "rod_material.young")?,
        poisson: num(mo.req("poisson")?, "rod_material.poisson")?,
    };

    let membrane = match o.get("membrane") {
        None => None,
        Some(m) => {
            let mo = Obj::new(
                m,
                "membrane",
                &["stretch", "thickness", "material", "bending", "holes"],
            )?;
            Some(Membrane {
                stretch: num(mo.req("stretch")?, "membrane.stretch")?,
                thickness: mo
                    .get("thickness")
                    .map(|t| num(t, "membrane.thickness"))
                    .transpose()?
                    .unwrap_or(0.5),
                material: fabric_material(mo.req("material")?, "membrane.material")?,
                bending: mo
                    .get("bending")
                    .map(|t| num(t, "membrane.bending"))
                    .transpose()?
                    .unwrap_or(1.0),
                holes: mo
                    .get("holes")
                    .map(|h| points2(h, "membrane.holes"))
                    .transpose()?
                    .unwrap_or_default(),
            })
        }
    };

    let reso = Obj::new(
        o.req("resolution")?,
        "resolution",
        &["rod_edge", "membrane_edge"],
    )?;
    let resolution = Resolution {
        rod_edge: positive(reso.req("rod_edge")?, "resolution.rod_edge")?,
        membrane_edge: match reso.get("membrane_edge") {
            Some(m) => positive(m, "resolution.membrane_edge")?,
            None if membrane.is_some() => {
                return Err(err(
                    "resolution.membrane_edge",
                    "missing required field (the design has a membrane)",
                ))
            }
            None => 2.0 * positive(reso.req("rod_edge")?, "resolution.rod_edge")?,
        },
    };

    let mut anchors = Vec::new();
    if let Some(av) = o.get("anchors") {
        for (k, a) in array(av, "anchors")?.iter().enumerate() {
            let path = format!("anchors[{k}]");
            let ao = Obj::new(a, &path, &["points", "rods", "region", "offset"])?;
            let offset = match ao.get("offset") {
                None => [0.0; 3],
                Some(ov) => {
                    let arr = array(ov, &ao.p("offset"))?;
                    if arr.len() != 3 {
                        return Err(err(
                            &ao.p("offset"),
                            format!("expected [dx, dy, dz], found {} values", arr.len()),
                        ));
                    }
                    let mut off = [0.0; 3];
                    for (i, x) in arr.iter().enumerate() {
                        off[i] = num(x, &format!("{}[{i}]", ao.p("offset")))?;
                    }
                    off
                }
            };
            anchors.push(Anchor {
                selection: selection(&ao, &path)?,
                offset,
            });
        }
    }
    let mut constraints = Vec::new();
    if let Some(cv) = o.get("constraints") {
        for (k, c) in array(cv, "constraints")?.iter().enumerate() {
            let path = format!("constraints[{k}]");
            let co = Obj::new(c, &path, &["points", "rods", "region"])?;
            constraints.push(selection(&co, &path)?);
        }
    }
    let initial = match o.get("initial") {
        None => Initial::Up,
        Some(iv) => {
            let io = Obj::new(iv, "initial", &["buckle", "z"])?;
            match (io.get("buckle"), io.get("z")) {
                (Some(_), Some(_)) => {
                    return Err(err("initial", "give either \"buckle\" or \"z\", not both"))
                }
                (None, None) => return Err(err("initial", "needs \"buckle\" or \"z\"")),
                (Some(b), None) => match b.as_str() {
                    Some("up") => Initial::Up,
                    Some("down") => Initial::Down,
                    _ => {
                        return Err(err(
                            "initial.buckle",
                            format!("expected \"up\" or \"down\", found {b}"),
                        ))
                    }
                },
                (None, Some(z)) => Initial::Z(
                    array(z, "initial.z")?
                        .iter()
                        .enumerate()
                        .map(|(k, x)| num(x, &format!("initial.z[{k}]")))
                        .collect::<Result<_>>()?,
                ),
            }
        }
    };
    Ok(Design {
        name,
        control_points,
        width_normal,
        width_binormal,
        width_bounds,
        rods,
        splits,
        rod_material,
        membrane,
        resolution,
        anchors,
        constraints,
        initial,
    })
}

impl Widths {
    /// Like `at`, but tolerant of a too-short array (used before validation).
    fn at_or(&self, i: usize) -> f64 {
        match self {
            Widths::Uniform(w) => *w,
            Widths::PerPoint(v) => v.get(i).copied().unwrap_or(f64::NAN),
        }
        .max(0.0)
    }
}

fn check_positive(x: f64, path: &str) -> Result<()> {
    if !x.is_finite() {
        return Err(err(path, "not a finite number"));
    }
    if x <= 0.0 {
        return Err(err(path, format!("must be positive, got {}", Num(x))));
    }
    Ok(())
}

fn check_index(i: usize, n: usize, path: &str, what: &str) -> Result<()> {
    if i >= n {
        return Err(err(
            path,
            format!("{what} {i} does not exist ({n} {what}s)"),
        ));
    }
    Ok(())
}

fn validate_selection(s: &Selection, d: &Design, path: &str) -> Result<()> {
    let q = d.control_points.len();
    match s {
        Selection::Points(p) => {
            if p.is_empty() {
                return Err(err(
                    &format!("{path}.points"),
                    "selects nothing (empty list)",
                ));
            }
            for (k, &i) in p.iter().enumerate() {
                check_index(i, q, &format!("{path}.points[{k}]"), "control point")?;
            }
        }
        Selection::Rods(r) => {
            if r.is_empty() {
                return Err(err(&format!("{path}.rods"), "selects nothing (empty list)"));
            }
            for (k, &i) in r.iter().enumerate() {
                check_index(i, d.rods.len(), &format!("{path}.rods[{k}]"), "rod")?;
            }
        }
        Selection::Region(poly) => {
            if poly.len() < 3 {
                return Err(err(
                    &format!("{path}.region"),
                    format!("a polygon needs at least 3 points, found {}", poly.len()),
                ));
            }
            for (k, c) in poly.iter().enumerate() {
                for (j, x) in c.iter().enumerate() {
                    if !x.is_finite() {
                        return Err(err(
                            &format!("{path}.region[{k}][{j}]"),
                            "not a finite number",
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Value-level checks (ranges, indices, lengths) that do not need geometry processing.
pub(super) fn validate_values(d: &Design) -> Result<()> {
    let q = d.control_points.len();
    if q == 0 {
        return Err(err("control_points", "no control points"));
    }
    if q > MAX_CONTROL_POINTS {
        return Err(err(
            "control_points",
            format!("{q} control points exceed the limit of {MAX_CONTROL_POINTS}"),
        ));
    }
    for (i, c) in d.control_points.iter().enumerate() {
        for (j, x) in c.iter().enumerate() {
            if !x.is_finite() {
                return Err(err(
                    &format!("control_points[{i}][{j}]"),
                    "not a finite number",
                ));
            }
            if x.abs() > 1e7 {
                return Err(err(
                    &format!("control_points[{i}][{j}]"),
                    format!("{} mm is beyond the ±1e7 mm layout limit", Num(*x)),
                ));
            }
        }
    }
    for (w, key) in [(&d.width_normal, "normal"), (&d.width_binormal, "binormal")] {
        match w {
            Widths::Uniform(x) => check_positive(*x, &format!("widths.{key}"))?,
            Widths::PerPoint(v) => {
                if v.len() != q {
                    return Err(err(
                        &format!("widths.{key}"),
                        format!("has {} values but there are {q} control points", v.len()),
                    ));
                }
                for (i, x) in v.iter().enumerate() {
                    check_positive(*x, &format!("widths.{key}[{i}]"))?;
                }
            }
        }
    }
    let [lo, hi] = d.width_bounds;
    check_positive(lo, "width_bounds[0]")?;
    check_positive(hi, "width_bounds[1]")?;
    if lo > hi {
        return Err(err("width_bounds", format!("min {lo} exceeds max {hi}")));
    }
    for (w, key) in [(&d.width_normal, "normal"), (&d.width_binormal, "binormal")] {
        for i in 0..q {
            let x = w.at(i);
            if x < lo || x > hi {
                let path = match w {
                    Widths::Uniform(_) => format!("widths.{key}"),
                    Widths::PerPoint(_) => format!("widths.{key}[{i}]"),
                };
                return Err(err(
                    &path,
                    format!(
                        "width {} lies outside width_bounds [{}, {}]",
                        Num(x),
                        Num(lo),
                        Num(hi)
                    ),
                ));
            }
        }
    }
    if d.rods.is_empty() {
        return Err(err("rods", "no rods"));
    }
    let mut used = vec![false; q];
    for (r, rod) in d.rods.iter().enumerate() {
        let path = format!("rods[{r}].points");
        let min = if rod.closed { 3 } else { 2 };
        if rod.points.len() < min {
            return Err(err(
                &path,
                format!(
                    "a{} rod needs at least {min} control points, found {}",
                    if rod.closed { " closed" } else { "n open" },
                    rod.points.len()
                ),
            ));
        }
        for (k, &i) in rod.points.iter().enumerate() {
            check_index(i, q, &format!("{path}[{k}]"), "control point")?;
            used[i] = true;
        }
        let n = rod.points.len();
        let pairs = if rod.closed { n } else { n - 1 };
        for k in 0..pairs {
            let (a, b) = (rod.points[k], rod.points[(k + 1) % n]);
            let (pa, pb) = (d.control_points[a], d.control_points[b]);
            if a == b
                || (pa[0] - pb[0]).hypot(pa[1] - pb[1])
                    <= 1e-9 * (1.0 + pa[0].abs().max(pa[1].abs()))
            {
                return Err(err(
                    &format!("{path}[{}]", (k + 1) % n),
                    format!(
                        "control points {a} and {b} are consecutive and coincide at ({}, {})",
                        pb[0], pb[1]
                    ),
                ));
            }
        }
    }
    if let Some(i) = used.iter().position(|u| !u) {
        return Err(err(&format!("control_points[{i}]"), "not used by any rod"));
    }
    let mut seen = vec![false; q];
    for (k, &i) in d.splits.iter().enumerate() {
        check_index(i, q, &format!("splits[{k}]"), "control point")?;
        if seen[i] {
            return Err(err(
                &format!("splits[{k}]"),
                format!("control point {i} is listed twice"),
            ));
        }
        seen[i] = true;
    }
    check_positive(d.rod_material.young, "rod_material.young")?;
    let nu = d.rod_material.poisson;
    if !(nu > -1.0 && nu < 0.5) {
        return Err(err(
            "rod_material.poisson",
            format!("must lie in (-1, 0.5), got {}", Num(nu)),
        ));
    }
    if let Some(m) = &d.membrane {
        check_positive(m.stretch, "membrane.stretch")?;
        check_positive(m.thickness, "membrane.thickness")?;
        if !(m.bending.is_finite() && m.bending >= 0.0) {
            return Err(err(
                "membrane.bending",
                format!("must be a finite number ≥ 0, got {}", Num(m.bending)),
            ));
        }
        match &m.material {
            FabricMaterial::Stvk {
                young,
                poisson,
                shear,
                direction,
            } => {
                let nu = *poisson;
                match young {
                    StvkYoung::Isotropic(e) => {
                        check_positive(*e, "membrane.material.young")?;
                        if !(nu > -1.0 && nu < 1.0) {
                            return Err(err(
                                "membrane.material.poisson",
                                format!("must lie in (-1, 1) for plane stress, got {}", Num(nu)),
                            ));
                        }
                        if shear.is_some() {
                            return Err(err(
                                "membrane.material.shear",
                                "only allowed for orthotropic materials (young: [E1, E2])",
                            ));
                        }
                        if direction.is_some() {
                            return Err(err(
                                "membrane.material.direction",
                                "only allowed for orthotropic materials (young: [E1, E2])",
                            ));
                        }
                    }
                    StvkYoung::Orthotropic([e1, e2]) => {
                        check_positive(*e1, "membrane.material.young[0]")?;
                        check_positive(*e2, "membrane.material.young[1]")?;
                        let g = shear.ok_or_else(|| {
                            err(
                                "membrane.material.shear",
                                "missing required field (orthotropic material)",
                            )
                        })?;
                        check_positive(g, "membrane.material.shear")?;
                        // Plane-stress stability: 1 − ν12 ν21 > 0 with ν21 = ν12 E2 / E1.
                        if !nu.is_finite() || 1.0 - nu * nu * e2 / e1 <= 0.0 {
                            return Err(err(
                                "membrane.material.poisson",
                                format!("ν12 = {nu} makes the orthotropic plane-stress matrix indefinite (need ν12² < E1/E2 = {})", e1 / e2),
                            ));
                        }
                        if let Some(a) = direction {
                            if !a.is_finite() {
                                return Err(err(
                                    "membrane.material.direction",
                                    "not a finite number",
                                ));
                            }
                        }
                    }
                }
            }
            FabricMaterial::Tension { tension } => {
                check_positive(*tension, "membrane.material.tension")?
            }
        }
        for (k, h) in m.holes.iter().enumerate() {
            if !(h[0].is_finite() && h[1].is_finite()) {
                return Err(err(&format!("membrane.holes[{k}]"), "not a finite point"));
            }
        }
    }
    check_positive(d.resolution.rod_edge, "resolution.rod_edge")?;
    check_positive(d.resolution.membrane_edge, "resolution.membrane_edge")?;
    for (k, a) in d.anchors.iter().enumerate() {
        validate_selection(&a.selection, d, &format!("anchors[{k}]"))?;
        for (j, x) in a.offset.iter().enumerate() {
            if !x.is_finite() {
                return Err(err(
                    &format!("anchors[{k}].offset[{j}]"),
                    "not a finite number",
                ));
            }
        }
    }
    for (k, c) in d.constraints.iter().enumerate() {
        validate_selection(c, d, &format!("constraints[{k}]"))?;
    }
    if let Initial::Z(z) = &d.initial {
        if z.len() != q {
            return Err(err(
                "initial.z",
                format!("has {} values but there are {q} control points", z.len()),
            ));
        }
        if let Some(k) = z.iter().position(|x| !x.is_finite()) {
            return Err(err(&format!("initial.z[{k}]"), "not a finite number"));
        }
    }
    Ok(())
}

fn widths_value(w: &Widths) -> Value {
    match w {
        Widths::Uniform(x) => Value::from(*x),
        Widths::PerPoint(v) => Value::from(v.clone()),
    }
}

fn selection_into(s: &Selection, m: &mut Map<String, Value>) {
    match s {
        Selection::Points(p) => m.insert("points".into(), Value::from(p.clone())),
        Selection::Rods(r) => m.insert("rods".into(), Value::from(r.clone())),
        Selection::Region(r) => m.insert("region".into(), pts_value(r)),
    };
}

fn pts_value(p: &[[f64; 2]]) -> Value {
    Value::Array(p.iter().map(|c| Value::from(c.to_vec())).collect())
}

/// Write a design as canonical JSON (every field explicit, so defaults are visible).
pub fn to_json(d: &Design) -> String {
    let mut m = Map::new();
    m.insert("kps".into(), Value::from(FORMAT_VERSION));
    m.insert("name".into(), Value::from(d.name.clone()));
    m.insert("control_points".into(), pts_value(&d.control_points));
    let mut w = Map::new();
    w.insert("normal".into(), widths_value(&d.width_normal));
    w.insert("binormal".into(), widths_value(&d.width_binormal));
    m.insert("widths".into(), Value::Object(w));
    m.insert("width_bounds".into(), Value::from(d.width_bounds.to_vec()));
    let rods = d
        .rods
        .iter()
        .map(|r| {
            let mut o = Map::new();
            o.insert("points".into(), Value::from(r.points.clone()));
            o.insert("closed".into(), Value::from(r.closed));
            o.insert("ghost".into(), Value::from(r.ghost));
            Value::Object(o)
        })
        .collect();
    m.insert("rods".into(), Value::Array(rods));
    m.insert("splits".into(), Value::from(d.splits.clone()));
    let mut rm = Map::new();
    rm.insert("young".into(), Value::from(d.rod_material.young));
    rm.insert("poisson".into(), Value::from(d.rod_material.poisson));
    m.insert("rod_material".into(), Value::Object(rm));
    m.insert(
        "membrane".into(),
        match &d.membrane {
            None => Value::Null,
            Some(mb) => {
                let mut o = Map::new();
                o.insert("stretch".into(), Value::from(mb.stretch));
                o.insert("thickness".into(), Value::from(mb.thickness));
                let mut mat = Map::new();
                match &mb.material {
                    FabricMaterial::Stvk {
                        young,
                        poisson,
                        shear,
                        direction,
                    } => {
                        mat.insert("model".into(), Value::from("stvk"));
                        mat.insert(
                            "young".into(),
                            match young {
                                StvkYoung::Isotropic(e) => Value::from(*e),
                                StvkYoung::Orthotropic(e) => Value::from(e.to_vec()),
                            },
                        );
                        mat.insert("poisson".into(), Value::from(*poisson));
                        if let Some(g) = shear {
                            mat.insert("shear".into(), Value::from(*g));
                        }
                        if let Some(a) = direction {
                            mat.insert("direction".into(), Value::from(*a));
                        }
                    }
                    FabricMaterial::Tension { tension } => {
                        mat.insert("model".into(), Value::from("tension"));
                        mat.insert("tension".into(), Value::from(*tension));
                    }
                }
                o.insert("material".into(), Value::Object(mat));
                o.insert("bending".into(), Value::from(mb.bending));
                o.insert("holes".into(), pts_value(&mb.holes));
                Value::Object(o)
            }
        },
    );
    let mut res = Map::new();
    res.insert("rod_edge".into(), Value::from(d.resolution.rod_edge));
    res.insert(
        "membrane_edge".into(),
        Value::from(d.resolution.membrane_edge),
    );
    m.insert("resolution".into(), Value::Object(res));
    let anchors = d
        .anchors
        .iter()
        .map(|a| {
            let mut o = Map::new();
            selection_into(&a.selection, &mut o);
            o.insert("offset".into(), Value::from(a.offset.to_vec()));
            Value::Object(o)
        })
        .collect();
    m.insert("anchors".into(), Value::Array(anchors));
    let cons = d
        .constraints
        .iter()
        .map(|c| {
            let mut o = Map::new();
            selection_into(c, &mut o);
            Value::Object(o)
        })
        .collect();
    m.insert("constraints".into(), Value::Array(cons));
    let mut init = Map::new();
    match &d.initial {
        Initial::Up => init.insert("buckle".into(), Value::from("up")),
        Initial::Down => init.insert("buckle".into(), Value::from("down")),
        Initial::Z(z) => init.insert("z".into(), Value::from(z.clone())),
    };
    m.insert("initial".into(), Value::Object(init));
    serde_json::to_string_pretty(&Value::Object(m)).expect("serializing a Value cannot fail")
}
