//! A scene: one design, sampled and meshed, with its current state. This is what the C API's
//! `KpsScene` handle owns.

use crate::design::topology::{self, Network, Sampling};
use crate::design::Design;
use crate::error::{Error, ErrorKind, Result};
use crate::mesh::harmonic::Harmonic;
use crate::mesh::{self, FabricMesh, MeshSettings};
use crate::model::gauge;
use crate::model::output_frame::{FrameJacobian, OutputFrame};
use crate::model::system::{Model, State};
use crate::sensitivity::rest_map::RestJacobian;
use crate::sensitivity::Sensitivity;
use crate::solve::newton::{Branch, NewtonSettings, SolveReport, Solver};

mod caches;
mod seed;
mod states;
use caches::Caches;
pub use states::{FoundState, StateSearch, StateSearchReport};

/// Two converged anchor-continuation stages: the earlier one's λ and DOFs, and the later
/// one's DOFs (the secant predictor applies while the scene's state is exactly `to`).
#[derive(Clone, Debug)]
struct StageSecant {
    lambda: f64,
    z: Vec<f64>,
    to: Vec<f64>,
}

/// Whether the predicted DOFs `z` (from `base`) are a better start than `other`: within the
/// default Newton step limits and lower in energy (warm starts of edits and of
/// anchor-continuation stages).
fn better_start(model: &Model, base: &State, z: &[f64], other: &[f64]) -> bool {
    let (rot, inc) = model.step_limits(base, z);
    let lim = NewtonSettings::default();
    rot <= lim.max_tangent_rotation
        && inc <= lim.max_twist_increment
        && model.energy_trial(base, z) < model.energy_trial(base, other)
}

/// Largest support displacement per anchor-continuation stage, as a fraction of the design
/// diameter.
pub const ANCHOR_STAGE: f64 = 0.05;

/// Residual tolerance of the intermediate anchor-continuation stages (the last stage uses the
/// solve's own). A stage only has to put the next one's start on the branch. Measured,
/// default solves: 1e-6 → 1e-4 took the elastica 67 → 55 iterations and the catenoid
/// 38 → 22, to the same energies (10.19128897, 249.84440718); 1e-3 sent the catenoid to the
/// iteration limit.
const STAGE_TOLERANCE: f64 = 1e-4;

/// Residual below which a solve that does not descend from the flat layout (seeded by a
/// coarse start, warm-started by an edit, restored) looks for negative-curvature escapes
/// (`NewtonSettings::escape_residual`). Why: such a start is deformed, not a symmetric
/// saddle; its first indefinite iterations come from interpolation kinks or from the edit
/// itself, which the regularized step removes, while an escape direction costs up to 20
/// Lanczos solves. Measured at Car size, control point 0 moved by 1 mm: the first warm
/// iterate (residual 9e-4) is slightly indefinite and its escape took 160 of 520 ms; the
/// Newton step won. Near a saddle (residual ≤ this) escapes still run.
const DEFORMED_START_ESCAPE_RESIDUAL: f64 = crate::solve::newton::FAR_ESCAPE_RESIDUAL;

/// A same-topology edit whose moved mesh has a triangle angle below this (degrees) remeshes.
pub const MIN_ANGLE_DEG: f64 = 5.0;

/// Sizes reported by `kps_scene_info`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct SceneInfo {
    pub vertices: usize,
    pub triangles: usize,
    pub rods: usize,
    pub rod_vertices: usize,
    pub junctions: usize,
    pub dofs: usize,
    pub parameters: usize,
}

/// Where a solve is, for `Scene::solve_phased` progress reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Solving a coarser mesh of the design (the coarse start).
    Coarse,
    /// An intermediate anchor-continuation stage on the scene's own mesh.
    Stage,
    /// The scene's own mesh with the supports at their targets: the solve proper.
    Final,
}

/// One progress report of `Scene::solve_phased`.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Iterations done so far in the call (coarse levels included), the dimensionless residual
    /// and the energy (N·mm), as the plain progress callback gets them.
    pub iteration: u32,
    pub residual: f64,
    pub energy: f64,
    pub phase: Phase,
    /// Mesh level, 1 = coarsest, `levels` = the scene's own mesh (1 of 1 without a coarse start).
    pub level: u32,
    pub levels: u32,
    /// Anchor-continuation stage at this level, 1-based, of `stages` (1 of 1 without moving
    /// supports).
    pub stage: u32,
    pub stages: u32,
    /// Estimate of the fraction done, in [0, 1], nondecreasing within a call, 1 at a converged
    /// end: the coarsest level of a coarse start 70 %, the finer ones the rest (`level_share`),
    /// stages of a level equally, each stage by its iteration count and, in its last decades,
    /// its residual (`stage_fraction`). An estimate: Newton's residual is not monotone, the bar
    /// is.
    pub fraction: f64,
}

pub struct Scene {
    pub design: Design,
    pub sampling: Sampling,
    pub network: Network,
    pub mesh: Option<FabricMesh>,
    harmonic: Option<Harmonic>,
    /// Rest layout positions of all vertices (rod vertices = H q; interior = harmonic).
    pub layout: Vec<[f64; 2]>,
    /// Current deformed positions (the flat layout until a solve moves them).
    pub positions: Vec<[f64; 3]>,
    pub model: Model,
    /// The last accepted iterate (positions, twists, rod frames).
    pub state: State,
    pub solver: Option<Solver>,
    /// Anchored vertices and their targets.
    pub anchors: Vec<(usize, [f64; 3])>,
    /// All fixed DOFs (anchors and gauge), sorted.
    pub fixed: Vec<usize>,
    /// Report of the last step or solve.
    pub last_report: Option<SolveReport>,
    /// Fraction of the anchor offsets applied in `state` (continuation progress, 0 … 1).
    pub anchor_progress: f64,
    /// The continuation stage at `anchor_progress` (< 1) was entered but its solve has not
    /// converged yet (a step, a cancel or an iteration limit): the next solve finishes it
    /// before moving the anchors on, so n single steps equal one n-iteration solve.
    stage_open: bool,
    /// Where the stage under way started (λ and DOFs; `predict_anchors`), until it converges.
    stage_start: Option<(f64, Vec<f64>)>,
    /// The last two converged stages, for the next stage's secant predictor.
    stage_secant: Option<StageSecant>,
    /// `state` is the result of a converged solve with a positive definite Hessian.
    pub at_equilibrium: bool,
    /// `state` descends from the flat layout through the solver's own iterations only (no
    /// converged solve, warm start, restore or coarse seed since). Only such a cold solve
    /// may take projected Newton steps (`NewtonSettings::projected_step_mu`): they pick the
    /// lower-energy candidate and can leave the basin a warm start was put in, which a
    /// branch-tracking solve (an edit, an SQP trial) must not do.
    pub from_flat: bool,
    /// The output-frame rule (reported positions, S, modes, targets; `output_frame`).
    frame: OutputFrame,
    /// S, the frame derivative, the found states and what they reuse (`caches`).
    cache: Caches,
}

impl Scene {
    pub fn new(design: &Design) -> Result<Scene> {
        Self::with_settings(design, &MeshSettings::default())
    }

    /// The scene of `design` meshed with `settings`. A failure of a design whose size is
    /// implausible in millimetres says so (`design::units_warning`).
    pub fn with_settings(design: &Design, settings: &MeshSettings) -> Result<Scene> {
        Self::build(design, settings).map_err(|mut e| {
            if let Some(w) = crate::design::units_warning(design) {
                e.message = format!("{}; note: {w}", e.message);
            }
            e
        })
    }

    fn build(design: &Design, settings: &MeshSettings) -> Result<Scene> {
        let has_fabric = design.membrane.is_some();
        let mut sampling = Sampling::new(design, has_fabric);
        let (mesh, harmonic, layout) = if has_fabric {
            let m = mesh::build(design, &mut sampling, settings)?;
            let h = Harmonic::new(&m)?;
            let layout = m.layout.clone();
            (Some(m), Some(h), layout)
        } else {
            let layout = sampling.positions(&design.control_points);
            (None, None, layout)
        };
        let network = topology::network(design, &sampling);
        let mut harmonic = harmonic;
        let triangles = mesh
            .as_ref()
            .map(|m| m.triangles.clone())
            .unwrap_or_default();
        let (wn, wb) = rod_widths(design, &sampling);
        let model = Model::new(design, &network, &layout, &triangles, &wn, &wb)?;
        // Initial state: flat layout, or the `initial.z` offsets interpolated like widths
        // (rod vertices by H, interior by the harmonic map). Anchor offsets are applied by
        // continuation in `solve` (moving supports in one jump can invert rod edges).
        let mut positions: Vec<[f64; 3]> = layout.iter().map(|p| [p[0], p[1], 0.0]).collect();
        if let crate::design::Initial::Z(zq) = &design.initial {
            let zr: Vec<f64> = sampling.rows.iter().map(|r| r.eval1(zq)).collect();
            for (v, z) in zr.iter().enumerate() {
                positions[v][2] = *z;
            }
            if let Some(h) = harmonic.as_mut() {
                let inner = h.interpolate(&zr.iter().map(|&z| [z, 0.0]).collect::<Vec<_>>())?;
                for (k, p) in inner.iter().enumerate() {
                    positions[zr.len() + k][2] = p[0];
                }
            }
        }
        let anchors = gauge::anchors(design, &sampling, &layout);
        let has_offsets = anchors
            .iter()
            .any(|(v, t)| (0..3).any(|k| t[k] != if k < 2 { layout[*v][k] } else { 0.0 }));
        let state = model.initial_state(&positions);
        let fixed = gauge::fixed_dofs(&model, &positions, &anchors, gauge::Pick::FirstFit);
        let frame = output_frame_of(&model, &layout, &anchors, &design.initial);
        Ok(Scene {
            design: design.clone(),
            sampling,
            network,
            mesh,
            harmonic,
            layout,
            positions,
            model,
            state,
            solver: None,
            anchors,
            fixed,
            last_report: None,
            anchor_progress: if has_offsets { 0.0 } else { 1.0 },
            stage_open: false,
            stage_start: None,
            stage_secant: None,
            at_equilibrium: false,
            from_flat: true,
            cache: Caches::default(),
            frame,
        })
    }

    /// Positions in the output frame (`model::output_frame`): every anchor-free component
    /// placed where its rod network best overlays its flat layout, anchored components as
    /// solved. What the C API reports and exports write; `positions` is the solver's gauge
    /// frame.
    pub fn reported_positions(&self) -> Vec<[f64; 3]> {
        match self.output_placements() {
            Some(pl) => self.frame.apply(&pl, &self.positions),
            None => self.positions.clone(),
        }
    }

    /// The output frame's placements at the current state, or None where positions are
    /// reported as solved: before a solve the layout itself (plus `initial.z`), as
    /// documented, not its round-off-rotated overlay.
    fn output_placements(&self) -> Option<crate::model::output_frame::Placements> {
        let untouched = self
            .positions
            .iter()
            .zip(&self.layout)
            .all(|(p, l)| p[0] == l[0] && p[1] == l[1]);
        (self.frame.moves_anything() && !untouched)
            .then(|| self.frame.place(&self.positions, &self.layout))
    }

    /// Per vertex, the rotation from the solver frame to the output frame of
    /// `reported_positions` (identity where it reports positions as solved).
    pub fn reported_rotations(&self) -> Vec<nalgebra::Matrix3<f64>> {
        match self.output_placements() {
            Some(pl) => self.frame.rotations(&pl),
            None => vec![nalgebra::Matrix3::identity(); self.positions.len()],
        }
    }

    /// `reported_positions` flattened (3 per vertex), as goals and S columns are laid out.
    pub fn reported_positions_flat(&self) -> Vec<f64> {
        self.reported_positions()
            .iter()
            .flatten()
            .copied()
            .collect()
    }

    /// The output-frame derivative of the reported positions at the current equilibrium
    /// (computed from S on first use, cached with it): S_out = d(reported positions)/dp.
    pub fn frame_jacobian(&mut self) -> Result<&FrameJacobian> {
        if self.cache.frame_jacobian.is_none() {
            self.sensitivity()?;
            let s = self.cache.sensitivity.as_ref().expect("just computed");
            let rj = self
                .cache
                .rest_jacobian
                .as_ref()
                .expect("S builds the rest Jacobian");
            let pl = self.frame.place(&self.positions, &self.layout);
            let x_out = self.frame.apply(&pl, &self.positions);
            let dz = s.dz.as_ref();
            let fj = self.frame.jacobian(
                &pl,
                &x_out,
                &self.layout,
                dz.ncols(),
                &|r, j| dz[(r, j)],
                &|v, emit| {
                    rj.for_each_weight(v, |i, w| {
                        emit(crate::sensitivity::mixed::col_q(i, 0), [w, 0.0]);
                        emit(crate::sensitivity::mixed::col_q(i, 1), [0.0, w]);
                    })
                },
            );
            self.cache.frame_jacobian = Some(fj);
        }
        Ok(self.cache.frame_jacobian.as_ref().expect("just computed"))
    }

    /// The frame Jacobian and dz/dp at the current equilibrium (both computed on first use).
    fn frame_and_sensitivity(&mut self) -> Result<(&FrameJacobian, &faer::Mat<f64>)> {
        self.frame_jacobian()?;
        let fj = self.cache.frame_jacobian.as_ref().expect("just computed");
        let s = self.cache.sensitivity.as_ref().expect("computed with it");
        Ok((fj, &s.dz))
    }

    /// S_out (3V × 4Q): the derivative of the reported positions, column-major into `out`.
    pub fn write_reported_sensitivity(&mut self, out: &mut [f64]) -> Result<()> {
        let nv3 = 3 * self.layout.len();
        let (fj, dz) = self.frame_and_sensitivity()?;
        for (j, chunk) in out.chunks_exact_mut(nv3).enumerate() {
            let col = &dz.col(j).try_as_col_major().expect("contiguous").as_slice()[..nv3];
            fj.column(j, col, chunk);
        }
        Ok(())
    }

    /// S_out as a dense matrix (3V × 4Q).
    pub fn reported_sensitivity(&mut self) -> Result<faer::Mat<f64>> {
        let nv3 = 3 * self.layout.len();
        let np = 4 * self.design.control_points.len();
        let (fj, dz) = self.frame_and_sensitivity()?;
        let mut out = faer::Mat::<f64>::zeros(nv3, np);
        for j in 0..np {
            let col = &dz.col(j).try_as_col_major().expect("contiguous").as_slice()[..nv3];
            let dst = out
                .col_mut(j)
                .try_as_col_major_mut()
                .expect("contiguous")
                .as_slice_mut();
            fj.column(j, col, dst);
        }
        Ok(out)
    }

    /// The state is the flat layout (every vertex at z = 0).
    pub fn is_flat(&self) -> bool {
        self.positions.iter().all(|p| p[2] == 0.0)
    }

    /// Design diameter (bounding-box diagonal of the layout), mm.
    pub fn diameter(&self) -> f64 {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &self.layout {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (hi[0] - lo[0]).hypot(hi[1] - lo[1])
    }

    /// The rest Jacobian ∂x̄/∂q (built once per topology).
    pub fn ensure_rest_jacobian(&mut self) -> Result<()> {
        if self.cache.rest_jacobian.is_none() {
            let nq = self.design.control_points.len();
            self.cache.rest_jacobian = Some(RestJacobian::new(
                &self.sampling,
                self.harmonic.as_mut(),
                nq,
            )?);
        }
        Ok(())
    }

    pub fn rest_jacobian(&self) -> Option<&RestJacobian> {
        self.cache.rest_jacobian.as_ref()
    }

    /// S = dz/dp at the current equilibrium, computed on first use and cached until the state
    /// or the design changes (docs/DESIGN.md §6).
    pub fn sensitivity(&mut self) -> Result<&Sensitivity> {
        if self.cache.sensitivity.is_none() {
            if !self.at_equilibrium {
                return Err(Error::new(
                    ErrorKind::NotConverged,
                    "sensitivity needs a converged, stable equilibrium: solve the scene first",
                ));
            }
            let t0 = std::time::Instant::now();
            self.ensure_rest_jacobian()?;
            let rest_jacobian_seconds = t0.elapsed().as_secs_f64();
            let (wn, wb) = self.rod_vertex_widths();
            self.ensure_solver_default()?;
            let mut buffers = crate::sensitivity::Buffers {
                pattern: self.cache.rest_force_pattern.take(),
                spare: self.cache.spare(),
            };
            let eq = crate::sensitivity::Equilibrium {
                design: &self.design,
                layout: &self.layout,
                model: &self.model,
                state: &self.state,
                fixed: &self.fixed,
                rest_jacobian: self
                    .cache
                    .rest_jacobian
                    .as_ref()
                    .expect("rest Jacobian was just built"),
                widths: (&wn, &wb),
                solver: self.solver.as_mut().expect("solver was just built"),
            };
            let s = crate::sensitivity::compute(eq, &mut buffers, rest_jacobian_seconds);
            self.cache.rest_force_pattern = buffers.pattern;
            self.cache.sensitivity_buffers = buffers.spare;
            self.cache.sensitivity = Some(s?);
        }
        Ok(self.cache.sensitivity.as_ref().expect("just computed"))
    }

    /// x_s = dz/ds at the current equilibrium (`sensitivity::stretch::stretch_derivative`).
    pub fn stretch_derivative(&mut self) -> Result<Vec<f64>> {
        if !self.at_equilibrium {
            return Err(Error::new(
                ErrorKind::NotConverged,
                "the stretch derivative needs a converged, stable equilibrium: solve the scene first",
            ));
        }
        self.ensure_solver_default()?;
        crate::sensitivity::stretch::stretch_derivative(
            &self.model,
            &self.state,
            &self.design,
            &self.layout,
            self.solver.as_mut().expect("solver was just built"),
        )
    }

    /// The k dominant design-space modes at the current equilibrium (docs/DESIGN.md §6).
    pub fn modes(&mut self, k: usize) -> Result<crate::sensitivity::modes::Modes> {
        let nv = self.layout.len();
        let mut cv: Vec<usize> = self
            .design
            .constraints
            .iter()
            .flat_map(|c| gauge::select(&self.design, &self.sampling, &self.layout, c))
            .collect();
        cv.sort_unstable();
        cv.dedup();
        let q = self.design.control_points.clone();
        // In the output frame: the modes' shape changes are what the user would see.
        let s = self.reported_sensitivity()?;
        crate::sensitivity::modes::compute(s.as_ref().subrows(0, 3 * nv), &q, &cv, k)
    }

    /// Invalidate S and what goes with it (`Caches::drop_state`).
    fn drop_sensitivity(&mut self) {
        self.cache.drop_state();
    }

    pub fn ensure_solver_default(&mut self) -> Result<()> {
        self.ensure_solver(&NewtonSettings::default())
    }

    fn ensure_solver(&mut self, settings: &NewtonSettings) -> Result<()> {
        if self.solver.is_none() {
            let d = self.diameter();
            self.solver = Some(Solver::new(&self.model, &self.fixed, d, settings.par)?);
        }
        Ok(())
    }

    /// Newton from the current state. Anchor offsets not yet applied are applied by
    /// continuation: stages that move each support by at most `ANCHOR_STAGE` of the design
    /// diameter, free vertices predicted by inverse-distance interpolation of the support
    /// increments, each stage solved before the next. On failure or cancel the state is the
    /// last accepted iterate (never a broken one); the report says what happened.
    pub fn solve(
        &mut self,
        settings: &NewtonSettings,
        progress: &mut dyn FnMut(u32, f64, f64) -> bool,
    ) -> (SolveReport, Result<()>) {
        self.solve_phased(settings, &mut |p: &Progress| {
            progress(p.iteration, p.residual, p.energy)
        })
    }

    /// `solve` with progress reports that say where the solve is (`Progress`: the mesh level
    /// of a coarse start, the anchor-continuation stage) and estimate the fraction done.
    pub fn solve_phased(
        &mut self,
        settings: &NewtonSettings,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> (SolveReport, Result<()>) {
        let levels = std::cell::Cell::new(0);
        // The estimate never decreases within a call (a host draws it as a bar).
        let mut last = 0.0f64;
        let mut mono = |p: &Progress| {
            let mut q = *p;
            q.fraction = q.fraction.max(last).clamp(0.0, 1.0);
            last = q.fraction;
            progress(&q)
        };
        self.solve_level(settings, 0, &levels, &mut mono)
    }

    /// One mesh level of `solve_phased`: `depth` 0 is this scene, each coarse start one more;
    /// `levels` is set by the coarsest level (it is solved first) to the number of levels.
    fn solve_level(
        &mut self,
        settings: &NewtonSettings,
        depth: u32,
        levels: &std::cell::Cell<u32>,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> (SolveReport, Result<()>) {
        let branch = match self.design.initial {
            crate::design::Initial::Down => Branch::Down,
            _ => Branch::Up,
        };
        let t0 = std::time::Instant::now();
        let started_flat = self.is_flat();
        // A solve resumed after a cancel or an iteration limit still descends from the flat
        // layout: it gets the same end-of-solve branch rule as one uninterrupted solve (n
        // single steps equal one n-iteration solve, also when the end state is mirrored).
        let descends_from_flat = started_flat || self.from_flat;
        let mut total = SolveReport::default();
        let mut coarse_note = String::new();
        let z_before = self.state.z.clone();
        if started_flat
            && settings.coarse_start_vertices > 0
            && self.layout.len() >= settings.coarse_start_vertices
            && settings.max_iterations >= 100
        {
            if let Some((mut rep, res, vertices, seeded)) =
                self.coarse_start(settings, depth, levels, progress)
            {
                // A cancel ends the call with the scene untouched (still flat); any other
                // coarse failure falls back to the solve from the flat layout.
                if res
                    .as_ref()
                    .is_err_and(|e| e.kind == crate::error::ErrorKind::Cancelled)
                {
                    rep.seconds = t0.elapsed().as_secs_f64();
                    rep.stable = false;
                    rep.message = format!("coarse start: {}", rep.message);
                    self.last_report = Some(rep.clone());
                    return (rep, res);
                }
                coarse_note = format!(
                    "coarse start {} ({} iterations on {vertices} vertices); ",
                    if seeded {
                        "seeded the solve"
                    } else if res.is_ok() && rep.stable {
                        "stayed flat, solved from the flat layout"
                    } else {
                        "failed, solved from the flat layout"
                    },
                    rep.iterations
                );
                total.iterations = rep.iterations;
                total.escapes = rep.escapes;
                total.coarse_records = rep.history.len();
                total.history = rep.history;
            }
        }
        if levels.get() == 0 {
            levels.set(depth + 1); // no coarser level below this one
        }
        let level = levels.get().saturating_sub(depth).max(1);
        let n_levels = levels.get().max(1);
        if let Err(e) = self.ensure_solver(settings) {
            return (
                SolveReport {
                    message: e.message.clone(),
                    ..Default::default()
                },
                Err(e),
            );
        }
        let stages = self.anchor_stages();
        let mut result = Ok(());
        for (k, lambda) in stages.iter().enumerate() {
            let last = k + 1 == stages.len();
            let predicted = *lambda > self.anchor_progress;
            let mut st = if predicted {
                self.predict_anchors(*lambda)
            } else {
                self.state.clone()
            };
            let mut set = settings.clone();
            if !self.from_flat {
                // (a coarse seed clears `from_flat`: `seed_from`)
                set.projected_step_mu = f64::INFINITY;
                set.escape_residual = set.escape_residual.min(DEFORMED_START_ESCAPE_RESIDUAL);
            }
            if !last {
                set.tolerance = settings.tolerance.max(STAGE_TOLERANCE);
            }
            // One iteration budget for the whole call; callback numbers run on across stages.
            set.max_iterations = settings.max_iterations.saturating_sub(total.iterations);
            if set.max_iterations == 0 && k > 0 {
                // The budget ran out as the previous stage converged: the supports stay (the
                // report keeps that stage's converged residual), the next call moves them.
                total.iteration_limit = true;
                total.message = format!(
                    "anchor continuation stage {k}/{} converged, iteration limit {} reached before the next stage",
                    stages.len(),
                    settings.max_iterations
                );
                result = Err(crate::error::Error::new(
                    crate::error::ErrorKind::NotConverged,
                    total.message.clone(),
                ));
                break;
            }
            let offset = total.iterations;
            // After a coarse start the first fine iterate would repeat the coarse levels' last
            // number: skip that call so the numbers stay 0, 1, 2, … (`iterations + 1` calls).
            let skip = k == 0 && !coarse_note.is_empty();
            let (stage, n_stages) = (k as u32 + 1, stages.len() as u32);
            let phase = if depth > 0 {
                Phase::Coarse
            } else if last {
                Phase::Final
            } else {
                Phase::Stage
            };
            let tol = set.tolerance;
            let mut r_first: Option<f64> = None;
            let mut cb = |it: u32, r: f64, e: f64| {
                if skip && it == 0 {
                    return false;
                }
                let r0 = *r_first.get_or_insert(r);
                let f_stage = if r <= tol || r0 <= tol {
                    1.0
                } else {
                    stage_fraction(it, r0, r, tol)
                };
                let f_level = ((stage - 1) as f64 + f_stage) / n_stages as f64;
                progress(&Progress {
                    iteration: offset + it,
                    residual: r,
                    energy: e,
                    phase,
                    level,
                    levels: n_levels,
                    stage,
                    stages: n_stages,
                    fraction: level_start(level, n_levels) + level_share(level, n_levels) * f_level,
                })
            };
            let solver = self.solver.as_mut().expect("solver was just built");
            let (rep, res) = solver.solve(&self.model, &mut st, &set, branch, &mut cb);
            // The solver only hands back accepted iterates; keep them if finite, and keep a
            // predicted stage start only once an iterate from it was accepted (a cancel before
            // the first iteration leaves the scene exactly as it was).
            let kept = st.z.iter().all(|v| v.is_finite())
                && (!predicted || rep.iterations > 0 || res.is_ok());
            if kept {
                if predicted {
                    self.stage_start = Some((self.anchor_progress, self.state.z.clone()));
                }
                self.stage_secant = match (&res, self.stage_start.take()) {
                    (Ok(()), Some((l0, z0))) if *lambda < 1.0 => Some(StageSecant {
                        lambda: l0,
                        z: z0,
                        to: st.z.clone(),
                    }),
                    (Err(_), start) => {
                        self.stage_start = start;
                        None
                    }
                    _ => None,
                };
                self.state = st;
                self.anchor_progress = *lambda;
                self.stage_open = res.is_err() && *lambda < 1.0;
                self.positions = self.model.positions(&self.state);
            }
            total.iterations += rep.iterations;
            total.escapes += rep.escapes;
            total.history.extend(rep.history.iter().copied());
            // The report describes the state the scene keeps: a discarded stage start (a
            // cancel at its first callback) leaves the previous stage's converged values.
            if kept || k == 0 {
                total.residual = rep.residual;
                total.energy = rep.energy;
                total.min_eigenvalue = rep.min_eigenvalue;
            }
            total.stable = rep.stable && last;
            total.iteration_limit = rep.iteration_limit;
            total.strayed = rep.strayed;
            total.message = if stages.len() > 1 {
                format!(
                    "anchor continuation stage {}/{}: {}",
                    k + 1,
                    stages.len(),
                    rep.message
                )
            } else {
                rep.message
            };
            if res.is_err() {
                result = res;
                break;
            }
        }
        total.message.insert_str(0, &coarse_note);
        if descends_from_flat
            && result.is_ok()
            && total.stable
            && self.mirror_symmetric()
            && self.branch_is_wrong(branch)
        {
            self.state = self.model.mirror(&self.state);
            self.positions = self.model.positions(&self.state);
            // The factorization at hand is the unmirrored state's: refactor, so the next
            // edit's first-order warm start has the previous equilibrium's Hessian.
            if let Some(s) = self.solver.as_mut() {
                s.factor_at(&self.model, &self.state);
            }
            total
                .message
                .push_str(" (mirrored through the layout plane to the `initial` branch)");
        }
        // A failed solve of a design whose size is implausible in millimetres says so.
        if let (Err(e), Some(w)) = (&mut result, crate::design::units_warning(&self.design)) {
            if settings.max_iterations > 1
                && matches!(
                    e.kind,
                    crate::error::ErrorKind::NotConverged | crate::error::ErrorKind::Numerical
                )
            {
                e.message = format!("{}; note: {w}", e.message);
                total.message = format!("{}; note: {w}", total.message);
            }
        }
        total.seconds = t0.elapsed().as_secs_f64();
        self.last_report = Some(total.clone());
        if self.state.z != z_before {
            self.drop_sensitivity();
        }
        if self.state.z != z_before || result.is_ok() {
            self.at_equilibrium = result.is_ok() && total.stable;
        }
        if result.is_ok() {
            self.from_flat = false;
        }
        (total, result)
    }

    /// Solve the same design at twice the rod and fabric edge lengths (itself with a coarse
    /// start while it is still large) and, when that converged stable, seed this flat scene
    /// with its shape (`seed_from`). Why: the ≈ 200 Newton iterations that leave the flat
    /// layout barely depend on the mesh (each is limited by how far the straight step can
    /// turn the rods), so they are far cheaper on a coarse mesh; the seeded fine solve then
    /// needs 15–50. Returns the coarse report, its result, its vertex count and whether this
    /// scene was seeded (not when the coarse result is flat or failed); None when no
    /// useful coarse scene exists (it fails to build, or is not at least 40 % smaller) or the
    /// design has anchors.
    fn coarse_start(
        &mut self,
        settings: &NewtonSettings,
        depth: u32,
        levels: &std::cell::Cell<u32>,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Option<(SolveReport, Result<()>, usize, bool)> {
        // Supports move by continuation stages, which a seeded start would have to resume.
        if !self.anchors.is_empty() {
            return None;
        }
        let mut d = self.design.clone();
        d.resolution.rod_edge *= 2.0;
        d.resolution.membrane_edge *= 2.0;
        let mut coarse = Scene::new(&d).ok()?;
        let vertices = coarse.layout.len();
        if vertices as f64 > 0.6 * self.layout.len() as f64 {
            return None;
        }
        // The whole budget: the coarse levels need about as many iterations as a direct solve
        // (≈ 180–540 from flat, nearly independent of the mesh); what they leave goes to
        // this level (≈ 15–50 iterations from the seed, or a solve from flat if they failed).
        let (rep, res) = coarse.solve_level(settings, depth + 1, levels, progress);
        let seeded = res.is_ok() && rep.stable && self.seed_from(&coarse);
        Some((rep, res, vertices, seeded))
    }

    /// Per vertex, the linear map F (3×2) of the push-forward predictor: the area-weighted
    /// deformation gradient of its fabric triangles (layout → deformed), or for vertices on
    /// rods only, the mean rotation taking the rest tangents of incident rod edges to their
    /// deformed tangents (about their common normal). None for a vertex with neither.
    pub fn deformation_maps(&self) -> Vec<Option<nalgebra::Matrix3x2<f64>>> {
        use nalgebra::{Matrix2, Matrix3x2, Vector2, Vector3};
        let n = self.layout.len();
        let x = &self.positions;
        let mut f_acc = vec![Matrix3x2::<f64>::zeros(); n];
        let mut w = vec![0.0; n];
        let p3 = |i: usize| Vector3::new(x[i][0], x[i][1], x[i][2]);
        let p2 = |i: usize| Vector2::new(self.layout[i][0], self.layout[i][1]);
        for t in self.triangles() {
            let dm = Matrix2::from_columns(&[p2(t[1]) - p2(t[0]), p2(t[2]) - p2(t[0])]);
            let Some(dm_inv) = dm.try_inverse() else {
                continue;
            };
            let ds = Matrix3x2::from_columns(&[p3(t[1]) - p3(t[0]), p3(t[2]) - p3(t[0])]);
            let f = ds * dm_inv;
            let area = 0.5 * dm.determinant().abs();
            for &v in t {
                f_acc[v] += area * f;
                w[v] += area;
            }
        }
        let mut rod_acc = vec![Matrix3x2::<f64>::zeros(); n];
        let mut rod_n = vec![0usize; n];
        for s in &self.model.stretch {
            let (a, b) = (s.v[0], s.v[1]);
            if w[a] > 0.0 && w[b] > 0.0 {
                continue;
            }
            let tr = p2(b) - p2(a);
            let tr3 = Vector3::new(tr.x, tr.y, 0.0).normalize();
            let td = (p3(b) - p3(a)).normalize();
            let rot = |u: Vector3<f64>| crate::model::frames::parallel_transport(&tr3, &td, &u);
            let f = Matrix3x2::from_columns(&[rot(Vector3::x()), rot(Vector3::y())]);
            for v in [a, b] {
                rod_acc[v] += f;
                rod_n[v] += 1;
            }
        }
        (0..n)
            .map(|v| {
                if w[v] > 0.0 {
                    Some(f_acc[v] / w[v])
                } else if rod_n[v] > 0 {
                    Some(rod_acc[v] / rod_n[v] as f64)
                } else {
                    None
                }
            })
            .collect()
    }

    /// Current DOFs with every vertex moved by F·Δr̄ (`deformation_maps`), Δr̄ the change of
    /// its rest layout to `layout`.
    fn push_forward(&self, layout: &[[f64; 2]]) -> Vec<f64> {
        let mut z = self.state.z.clone();
        for (v, f) in self.deformation_maps().iter().enumerate() {
            let Some(f) = f else { continue };
            let d = nalgebra::Vector2::new(
                layout[v][0] - self.layout[v][0],
                layout[v][1] - self.layout[v][1],
            );
            let dx = f * d;
            for k in 0..3 {
                z[3 * v + k] += dx[k];
            }
        }
        z
    }

    /// Warm start for a same-topology edit to `d` (rest layout `layout`): the first-order
    /// predictor z + S Δp when S is cached (docs/DESIGN.md §5/§6); else, when the solver holds the
    /// factorization of the current equilibrium, the current DOFs, flagged for the
    /// first-order step `Solver::first_order_step` once the edited model exists; else (an
    /// unsolved or failed scene) the push-forward.
    fn predict(&self, d: &Design, layout: &[[f64; 2]]) -> (Vec<f64>, bool) {
        let factored = self
            .solver
            .as_ref()
            .is_some_and(|s| s.factored_at(&self.state.z));
        if factored && !self.sensitivity_predicts(d) {
            return (self.state.z.clone(), true);
        }
        (self.predict_without_factor(d, layout), false)
    }

    /// z + S Δp predicts the edit to `d`: S is at hand and `d` differs from the
    /// scene's design only in the parameters p S is the derivative in (control points,
    /// widths). A stretch or material change is not in S: with it, S Δp is only part of the
    /// change (stretch compensation's widths are its opposite) and the first-order step or
    /// the push-forward predicts better.
    fn sensitivity_predicts(&self, d: &Design) -> bool {
        if self.cache.sensitivity.is_none() {
            return false;
        }
        // Both with d's parameters (and per-point widths): equal iff only p differs.
        let p = d.parameters();
        p.len() == self.design.parameter_count()
            && self.design.with_parameters_unchecked(&p) == d.with_parameters_unchecked(&p)
    }

    fn predict_without_factor(&self, d: &Design, layout: &[[f64; 2]]) -> Vec<f64> {
        match &self.cache.sensitivity {
            Some(s) if self.sensitivity_predicts(d) => {
                let dp: Vec<f64> = d
                    .parameters()
                    .iter()
                    .zip(self.design.parameters())
                    .map(|(a, b)| a - b)
                    .collect();
                let mut z = self.state.z.clone();
                for (j, &dpj) in dp.iter().enumerate() {
                    if dpj != 0.0 {
                        for (zi, sij) in z.iter_mut().zip(s.dz.col(j).iter()) {
                            *zi += sij * dpj;
                        }
                    }
                }
                z
            }
            _ => self.push_forward(layout),
        }
    }

    /// Whether `d` has this scene's topology (same control-point count, rods, splits, fabric
    /// presence and holes, resolution, anchors): then an edit reuses mesh, DOFs and pattern.
    pub fn same_topology(&self, d: &Design) -> bool {
        let a = &self.design;
        a.control_points.len() == d.control_points.len()
            && a.rods == d.rods
            && a.splits == d.splits
            && a.membrane.is_some() == d.membrane.is_some()
            && a.membrane.as_ref().map(|m| &m.holes) == d.membrane.as_ref().map(|m| &m.holes)
            && a.membrane
                .as_ref()
                .map(|m| std::mem::discriminant(&m.material))
                == d.membrane
                    .as_ref()
                    .map(|m| std::mem::discriminant(&m.material))
            && a.membrane.as_ref().map(|m| m.bending > 0.0)
                == d.membrane.as_ref().map(|m| m.bending > 0.0)
            && a.resolution == d.resolution
            && a.anchors
                .iter()
                .map(|x| &x.selection)
                .eq(d.anchors.iter().map(|x| &x.selection))
    }

    /// Forward edit (docs/DESIGN.md §8 `kps_scene_set_design`). Same topology: the rest state
    /// follows (rods H q, fabric by the harmonic map, widths, materials, pre-stretch) and the
    /// current equilibrium is kept as the warm start; if the moved mesh would invert or drop
    /// below `MIN_ANGLE_DEG`, or the topology differs, the scene is rebuilt and seeded with
    /// the current deployed shape (`seed_from`; a flat scene stays flat).
    /// Returns whether the warm path was taken. On error the scene is unchanged.
    pub fn set_design(&mut self, d: &Design) -> Result<bool> {
        if let Some(layout) = self.warm_layout(d)? {
            {
                let triangles = self.triangles().to_vec();
                let (wn, wb) = rod_widths(d, &self.sampling);
                let model = Model::new(d, &self.network, &layout, &triangles, &wn, &wb)?;
                // The warm start carries the edit into the 3D shape (`predict`) instead of
                // straining stiff rods against an unchanged shape.
                let (mut z_pred, first_order) = self.predict(d, &layout);
                let anchors = gauge::anchors(d, &self.sampling, &layout);
                let anchored: Vec<usize> = anchors.iter().map(|a| a.0).collect();
                // A linear predictor's rigid part is left to the exact motion onto the
                // gauge (`gauge::strip_rigid`, `follow_gauge`).
                let strip = |z: &mut [f64], base: &State| {
                    let mut dz: Vec<f64> = z.iter().zip(&base.z).map(|(a, b)| a - b).collect();
                    gauge::strip_rigid(&model, &model.positions(base), &anchored, &mut dz);
                    for ((a, b), d) in z.iter_mut().zip(&base.z).zip(&dz) {
                        *a = b + d;
                    }
                };
                if !first_order {
                    strip(&mut z_pred, &self.state);
                }
                let has_offsets = anchors
                    .iter()
                    .any(|(v, t)| (0..3).any(|k| t[k] != if k < 2 { layout[*v][k] } else { 0.0 }));
                // The first-order step is taken in the current gauge (gauge DOFs held), and
                // the gauge follows the layout after it, by a rigid motion: `warm_state`.
                let mut state = self.warm_state(&model, &layout, &anchors, z_pred, !first_order);
                let same_support = anchors
                    .iter()
                    .map(|a| a.0)
                    .eq(self.anchors.iter().map(|a| a.0));
                if first_order && same_support {
                    // Gradients of the edited and of the mirrored design and one solve with
                    // the previous equilibrium's factorization: z₀ + S Δp + O(Δp³) at
                    // ≈ 60 ms at Car size (S itself: 0.7 s). Measured there, control point 0
                    // moved by 1 mm: 3 Newton iterations after it, 5 after the one-sided
                    // step, 20 after the push-forward.
                    let mirrored = self.mirrored_edit(d);
                    let minus = mirrored.as_ref().map(|(m, s)| (m, s));
                    let solver = self.solver.as_mut().expect("factored_at needs a solver");
                    if let Some(mut z1) = solver.first_order_step(&model, &state, minus) {
                        strip(&mut z1, &state);
                        // Within the step limits, and lower in energy: a large edit (the
                        // stretch 1.3 → 1.4 of the square frame) can put the linear
                        // prediction far off (5.6e6 N·mm against 19).
                        if better_start(&model, &state, &z1, &state.z) {
                            state = model.accept(&state, &z1);
                        }
                    }
                }
                if first_order {
                    state = self.follow_gauge(&model, &layout, &anchors, &state);
                }
                if !same_support {
                    // A region anchor now selects other vertices: the fixed set changes.
                    self.fixed = gauge::fixed_dofs(
                        &model,
                        &model.positions(&state),
                        &anchors,
                        gauge::Pick::Pivoted,
                    );
                    self.solver = None;
                    self.frame = output_frame_of(&model, &layout, &anchors, &d.initial);
                }
                if let Some(s) = self.solver.as_mut() {
                    s.forget_factored_state(); // it is the old model's
                }
                self.cache.retire(&self.design, &self.state.z);
                self.design = d.clone();
                self.stage_start = None;
                self.layout = layout;
                self.model = model;
                self.state = state;
                self.positions = self.model.positions(&self.state);
                self.from_flat = self.is_flat();
                self.anchors = anchors;
                self.at_equilibrium = false;
                self.drop_sensitivity();
                if !has_offsets {
                    self.anchor_progress = 1.0;
                }
                return Ok(true);
            }
        }
        // Remesh: the new mesh starts from the current deployed shape (seed.rs).
        self.rebuild_for(d)?;
        Ok(false)
    }

    /// Rebuild the mesh for the current design and seed it from the current deployed shape
    /// (`seed_from`; a flat scene stays flat). On error the scene is unchanged.
    pub fn remesh(&mut self) -> Result<()> {
        let d = self.design.clone();
        self.rebuild_for(&d)
    }

    /// Replace the scene by a fresh one for `d` seeded from the current deployed shape
    /// (`seed_from`). On error the scene is unchanged.
    fn rebuild_for(&mut self, d: &Design) -> Result<()> {
        let mut fresh = Scene::new(d)?;
        fresh.seed_from(self);
        *self = fresh;
        Ok(())
    }

    /// The state of an edited `model` (rest layout `layout`, anchors `anchors`) at the
    /// predicted DOFs `z_pred`: anchored vertices follow their (possibly moved) targets at the
    /// current continuation progress; rod frames transported from the current state, junction
    /// attachments re-based on the model's; with `follow_gauge`, then turned rigidly with the
    /// gauge (`follow_gauge`).
    fn warm_state(
        &self,
        model: &Model,
        layout: &[[f64; 2]],
        anchors: &[(usize, [f64; 3])],
        mut z_pred: Vec<f64>,
        follow_gauge: bool,
    ) -> State {
        for (v, t) in anchors {
            for k in 0..3 {
                let base = if k < 2 { layout[*v][k] } else { 0.0 };
                z_pred[3 * v + k] = base + self.anchor_progress * (t[k] - base);
            }
        }
        let st = self.transported_state(model, &z_pred);
        if follow_gauge {
            self.follow_gauge(model, layout, anchors, &st)
        } else {
            st
        }
    }

    /// `st` (a state of the edited `model`) moved rigidly so that its fixed x/y gauge
    /// coordinates sit where the layout moved them (the gauge rule of a cold solve and of S,
    /// see `sensitivity`) and the other gauge DOFs at their current values: `gauge::follow`
    /// (an exact rigid motion: a kink at the gauge vertices would strain stiff rods).
    fn follow_gauge(
        &self,
        model: &Model,
        layout: &[[f64; 2]],
        anchors: &[(usize, [f64; 3])],
        st: &State,
    ) -> State {
        let anchored: Vec<usize> = anchors.iter().map(|a| a.0).collect();
        let want: Vec<(usize, f64)> = self
            .fixed
            .iter()
            .map(|&dof| {
                let (v, k) = (dof / 3, dof % 3);
                let shift = if dof < 3 * self.layout.len() && k < 2 {
                    layout[v][k] - self.layout[v][k]
                } else {
                    0.0 // z and twist gauge DOFs stay put
                };
                (dof, self.state.z[dof] + shift)
            })
            .collect();
        gauge::follow(model, st, &anchored, &want)
    }

    /// The current state moved to DOFs `z` (rod frames transported) for an edited `model` of
    /// the same topology (junction attachments re-based on the model's rest attachments).
    fn transported_state(&self, model: &Model, z: &[f64]) -> State {
        let mut st = self.model.accept(&self.state, z);
        st.att = model
            .attachments
            .iter()
            .enumerate()
            .map(|(i, a)| st.att[i].with_body_frame(&a.att, &model.attach_y(&st.z, a)))
            .collect();
        st
    }

    /// For the central-difference first-order step: the design mirrored through the current
    /// one (parameters 2p − p_new), its model and its warm state at the current DOFs. None
    /// when `d` differs from the current design in more than the parameters, or the mirrored
    /// design is invalid or would not keep the mesh.
    fn mirrored_edit(&mut self, d: &Design) -> Option<(Model, State)> {
        let p0 = self.design.parameters();
        let p1 = d.parameters();
        // (with_parameters stores widths per point: compare like with like)
        if p1.len() != p0.len()
            || d.with_parameters_unchecked(&p0) != self.design.with_parameters_unchecked(&p0)
        {
            return None;
        }
        let pm: Vec<f64> = p0.iter().zip(&p1).map(|(a, b)| 2.0 * a - b).collect();
        // Not validated: this design only supplies a gradient for the central difference
        // (an invalid one, e.g. after a large move, gives a poorer predictor, which the Newton
        // solve corrects; an inverted mesh still returns None below).
        let dm = self.design.with_parameters_unchecked(&pm);
        let layout = self.warm_layout(&dm).ok()??;
        let triangles = self.triangles().to_vec();
        let (wn, wb) = rod_widths(&dm, &self.sampling);
        let model = Model::new(&dm, &self.network, &layout, &triangles, &wn, &wb).ok()?;
        let anchors = gauge::anchors(&dm, &self.sampling, &layout);
        let state = self.warm_state(&model, &layout, &anchors, self.state.z.clone(), false);
        Some((model, state))
    }

    /// The internal force at DOFs `z` for design `d` (same topology, rest state and widths of
    /// `d`, rod frames transported from the current state): (‖f‖ over the free DOFs in N, the
    /// solver's dimensionless residual ‖f‖/‖Σ|f_e|‖). The scene is not changed.
    pub fn force_at(&mut self, d: &Design, z: &[f64]) -> Result<(f64, f64)> {
        if !self.same_topology(d) || z.len() != self.model.n_dofs() {
            return Err(crate::error::Error::invalid_argument(
                "force evaluation needs a design of the scene's topology",
            ));
        }
        let layout = self.rest_layout(d)?;
        let (wn, wb) = rod_widths(d, &self.sampling);
        let tris = self.triangles().to_vec();
        let model = Model::new(d, &self.network, &layout, &tris, &wn, &wb)?;
        let st = self.transported_state(&model, z);
        self.ensure_solver_default()?;
        let nd = model.n_dofs();
        let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
        model.assemble(&st, &mut g, &mut gabs, None);
        let solver = self.solver.as_ref().expect("solver was just built");
        let (mut a, mut b) = (0.0, 0.0);
        for &dof in &solver.free_dofs {
            a += g[dof] * g[dof];
            b += gabs[dof] * gabs[dof];
        }
        let (a, b) = (a.sqrt(), b.sqrt());
        Ok((a, if a == 0.0 { 0.0 } else { a / b.max(1e-300) }))
    }

    /// Put the scene at design `d` (same topology) with state `st`, an accepted equilibrium of
    /// `d` computed by this scene earlier (inverse design's best iterate).
    pub fn restore(&mut self, d: &Design, st: State, stable: bool) -> Result<()> {
        // Checked first: a remeshing set_design could not take the state back.
        if self.warm_layout(d)?.is_none() || st.z.len() != self.model.n_dofs() {
            return Err(crate::error::Error::numerical(
                "restore: the state does not belong to this scene's mesh",
            ));
        }
        // The state is replaced below: no first-order prediction for set_design to compute.
        if let Some(s) = self.solver.as_mut() {
            s.forget_factored_state();
        }
        self.set_design(d)?;
        self.stage_start = None;
        self.state = st;
        self.positions = self.model.positions(&self.state);
        self.from_flat = false;
        self.at_equilibrium = stable;
        self.drop_sensitivity();
        if stable {
            self.cache.reinstate(d, &self.state.z);
        }
        Ok(())
    }

    /// The rest layout of `d` if a forward edit to it keeps this scene's mesh (same topology,
    /// every triangle positive with angles ≥ `MIN_ANGLE_DEG`), else None. Changes nothing.
    pub fn warm_layout(&mut self, d: &Design) -> Result<Option<Vec<[f64; 2]>>> {
        if !self.same_topology(d) {
            return Ok(None);
        }
        let layout = self.rest_layout(d)?;
        let ok = self.triangles().iter().all(|t| {
            mesh::signed_area(&layout, t) > 0.0
                && mesh::angles(&layout, t)
                    .iter()
                    .all(|a| a.to_degrees() >= MIN_ANGLE_DEG)
        });
        Ok(ok.then_some(layout))
    }

    /// The problem is symmetric about the layout plane: no out-of-plane anchor offsets and no
    /// `initial.z` (the layout is planar by construction), so mirrored equilibria exist.
    fn mirror_symmetric(&self) -> bool {
        !matches!(self.design.initial, crate::design::Initial::Z(_))
            && self.anchors.iter().all(|(_, t)| t[2] == 0.0)
    }

    /// docs/DESIGN.md §3's rule applied to the result: "up" means the length/area-weighted mean z
    /// is positive, or, where it vanishes by symmetry, the largest |z| (lowest vertex on ties).
    fn branch_is_wrong(&self, branch: Branch) -> bool {
        let want = if branch == Branch::Up { 1.0 } else { -1.0 };
        let w = &self.model.vertex_weight;
        let (mut mean, mut wsum, mut big) = (0.0, 0.0, 0.0f64);
        for (v, p) in self.positions.iter().enumerate() {
            mean += w[v] * p[2];
            wsum += w[v];
            if p[2].abs() > big.abs() * (1.0 + 1e-9) {
                big = p[2];
            }
        }
        let maxz = big.abs();
        if maxz == 0.0 {
            return false;
        }
        let sign = if wsum > 0.0 && (mean / wsum).abs() > 1e-6 * maxz {
            (mean / wsum).signum()
        } else {
            big.signum()
        };
        sign != want
    }

    /// Continuation targets λ for the anchor offsets (just [1] when nothing is left to apply).
    fn anchor_stages(&self) -> Vec<f64> {
        let remaining = 1.0 - self.anchor_progress;
        if remaining <= 0.0 {
            return vec![1.0];
        }
        let max_off = self
            .anchors
            .iter()
            .map(|(v, t)| {
                let l = self.layout[*v];
                ((t[0] - l[0]).powi(2) + (t[1] - l[1]).powi(2) + t[2].powi(2)).sqrt()
            })
            .fold(0.0, f64::max);
        let n = ((max_off * remaining / (ANCHOR_STAGE * self.diameter().max(1e-9))).ceil()
            as usize)
            .clamp(1, 1000);
        // An open stage is finished first (not predicted: its λ equals the progress).
        let open = self.stage_open.then_some(self.anchor_progress);
        open.into_iter()
            .chain((1..=n).map(|k| self.anchor_progress + remaining * k as f64 / n as f64))
            .collect()
    }

    /// The start of the continuation stage at `lambda`: the secant predictor through the last
    /// two converged stages (`stage_secant`, when the current state is the later one) where
    /// it is lower in energy than the Shepard interpolation (`shepard_anchor_prediction`),
    /// else the latter. Why: the Shepard start compresses the
    /// rods against the supports' move (the elastica's stages started at ≈ 1e3 N·mm against
    /// ≈ 10 at equilibrium, and each spent 4–8 iterations turning that into bending), while
    /// the secant carries the shape's own change along the path.
    fn predict_anchors(&self, lambda: f64) -> State {
        let shepard = self.shepard_anchor_prediction(lambda);
        let Some(StageSecant {
            lambda: l0,
            z: z0,
            to,
        }) = &self.stage_secant
        else {
            return shepard;
        };
        let span = self.anchor_progress - l0;
        if *to != self.state.z || span <= 0.0 {
            return shepard;
        }
        let t = (lambda - self.anchor_progress) / span;
        let mut z: Vec<f64> = self
            .state
            .z
            .iter()
            .zip(z0)
            .map(|(a, b)| a + t * (a - b))
            .collect();
        // The supports exactly where the stage puts them.
        for (v, k) in self
            .anchors
            .iter()
            .flat_map(|(v, _)| (0..3).map(move |k| (*v, k)))
        {
            z[3 * v + k] = shepard.z[3 * v + k];
        }
        if better_start(&self.model, &self.state, &z, &shepard.z) {
            self.model.accept(&self.state, &z)
        } else {
            shepard
        }
    }

    /// The current state with anchors moved to `lambda` of their offsets and free vertices
    /// moved by inverse-distance (Shepard) interpolation of the support increments.
    fn shepard_anchor_prediction(&self, lambda: f64) -> State {
        let dl = lambda - self.anchor_progress;
        let inc: Vec<(usize, [f64; 3])> = self
            .anchors
            .iter()
            .map(|(v, t)| {
                let l = self.layout[*v];
                (*v, [dl * (t[0] - l[0]), dl * (t[1] - l[1]), dl * t[2]])
            })
            .collect();
        let mut anchored = vec![false; self.layout.len()];
        for (v, _) in &inc {
            anchored[*v] = true;
        }
        let mut z = self.state.z.clone();
        for v in 0..self.layout.len() {
            let mut d = [0.0; 3];
            if anchored[v] {
                continue;
            }
            let mut wsum = 0.0;
            for (a, da) in &inc {
                let (p, q) = (self.layout[v], self.layout[*a]);
                let w = 1.0 / ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).max(1e-12);
                wsum += w;
                for k in 0..3 {
                    d[k] += w * da[k];
                }
            }
            if wsum > 0.0 {
                for k in 0..3 {
                    z[3 * v + k] += d[k] / wsum;
                }
            }
        }
        for (v, t) in &self.anchors {
            let l = self.layout[*v];
            for k in 0..3 {
                let target = if k < 2 { l[k] } else { 0.0 }
                    + lambda * (t[k] - if k < 2 { l[k] } else { 0.0 });
                z[3 * v + k] = target;
            }
        }
        self.model.accept(&self.state, &z)
    }

    /// One Newton iteration; the report describes the state it reached.
    pub fn step(&mut self, settings: &NewtonSettings) -> (SolveReport, Result<()>) {
        let mut s = settings.clone();
        s.max_iterations = 1;
        let (rep, res) = self.solve(&s, &mut crate::solve::newton::no_progress);
        // Reaching the one-iteration limit is the expected outcome of a step.
        match res {
            Err(e) if e.kind == crate::error::ErrorKind::NotConverged && rep.iteration_limit => {
                (rep, Ok(()))
            }
            other => (rep, other),
        }
    }

    /// Rest layout for the scene's topology at design `d` (same topology): rod vertices H q,
    /// interior vertices by the harmonic map. At the design the mesh was built for this
    /// reproduces the mesh (to rounding).
    pub fn rest_layout(&mut self, d: &Design) -> Result<Vec<[f64; 2]>> {
        let rod = self.sampling.positions(&d.control_points);
        let mut out = rod.clone();
        if let Some(h) = self.harmonic.as_mut() {
            out.extend(h.interpolate(&rod)?);
        }
        Ok(out)
    }

    pub fn triangles(&self) -> &[[usize; 3]] {
        self.mesh
            .as_ref()
            .map(|m| m.triangles.as_slice())
            .unwrap_or(&[])
    }

    pub fn rod_vertex_count(&self) -> usize {
        self.sampling.rows.len()
    }

    /// Number of unknowns: 3 per vertex, one twist per simulated rod edge, 3 per junction.
    pub fn dof_count(&self) -> usize {
        let twist: usize = self
            .network
            .pieces
            .iter()
            .map(|p| {
                if p.closed {
                    p.vertices.len()
                } else {
                    p.vertices.len() - 1
                }
            })
            .sum();
        3 * self.layout.len() + twist + 3 * self.network.junctions.len()
    }

    pub fn info(&self) -> SceneInfo {
        SceneInfo {
            vertices: self.layout.len(),
            triangles: self.triangles().len(),
            rods: self.design.rods.len(),
            rod_vertices: self.rod_vertex_count(),
            junctions: self.network.junctions.len(),
            dofs: self.dof_count(),
            parameters: self.design.parameter_count(),
        }
    }

    /// Mesh vertex of control point i (None if out of range or on a skipped ghost rod).
    pub fn control_point_vertex(&self, i: usize) -> Option<usize> {
        self.sampling.knot_vertex.get(i).copied().flatten()
    }

    /// Vertices of design rod `r` in order (closed rods do not repeat the first).
    pub fn rod_vertices(&self, r: usize) -> Option<&[usize]> {
        self.sampling.chains.get(r).map(|c| c.vertices.as_slice())
    }

    /// Per-vertex normal and binormal (in-plane) widths of rod vertices (same basis as H).
    pub fn rod_vertex_widths(&self) -> (Vec<f64>, Vec<f64>) {
        rod_widths(&self.design, &self.sampling)
    }
}

/// Share of the progress bar of mesh level `level` (1 = coarsest) of `n`: with a coarse start
/// the coarsest level is 70 % and the finer ones split the rest. Measured, default solves: the
/// coarsest level took 70–77 % of the time (flower 166 of 205 iterations on its 2000-vertex
/// level; butterfly 189 of 206), where the coarse start finds the shape and the finer levels
/// polish it in 7–39 iterations each.
fn level_share(level: u32, n: u32) -> f64 {
    match (n, level) {
        (0 | 1, _) => 1.0,
        (_, 1) => 0.7,
        _ => 0.3 / (n - 1) as f64,
    }
}

/// Where level `level`'s share starts on the bar (`level_share`).
fn level_start(level: u32, n: u32) -> f64 {
    (1..level).map(|l| level_share(l, n)).sum()
}

/// Estimated fraction done of one solve stage at iteration `it`, residual `r` (first `r0`,
/// tolerance `tol`): the larger of a residual part and an iteration part, below 1 until the
/// stage converges. Newton's residual falls fast at first and then creeps, by a profile that
/// differs from design to design: measured on the bundled designs (tolerance 1e-9), the
/// residual first reached 1e-4 within 1–3 % of the iterations on six of nine, at 77–95 % on
/// Fig. 2's frame, and 1e-7 between 3 % and 82 %. So the residual counts little until the last
/// decades before the tolerance (d = log₁₀(r/tol): up to 0.05 on a log scale from r0 to
/// d = 3, then 0.9 at d = 2, 0.95 at d = 1), and the creep is covered by the iteration part
/// 0.85·it/(it + 30). Measured over the bundled designs and flower and butterfly, the mean
/// |fraction − i/N| over a solve's N iterations is 0.16 (0.05–0.28; 30 fitted among 20–80,
/// which give 0.16–0.19); the previous rule, the log-residual progress alone, gave 0.22
/// (0.10–0.35) and showed square-frame 41 % done after 2 of its 106 iterations.
fn stage_fraction(it: u32, r0: f64, r: f64, tol: f64) -> f64 {
    let d = (r / tol).log10();
    let d0 = (r0 / tol).log10().max(3.0 + 1e-9);
    let res_part = if d >= 3.0 {
        0.05 * ((d0 - d) / (d0 - 3.0)).clamp(0.0, 1.0)
    } else if d >= 2.0 {
        0.05 + (3.0 - d) * 0.85
    } else if d >= 1.0 {
        0.9 + (2.0 - d) * 0.05
    } else {
        0.95 + (1.0 - d.max(0.0)) * 0.04
    };
    let it_part = 0.85 * it as f64 / (it as f64 + 30.0);
    res_part.max(it_part).min(0.99)
}

/// The output-frame rule of a model: weights from `layout`; anchored components as solved, or
/// turned about their anchors' line to the side `initial` asks for.
fn output_frame_of(
    model: &Model,
    layout: &[[f64; 2]],
    anchors: &[(usize, [f64; 3])],
    initial: &crate::design::Initial,
) -> OutputFrame {
    let anchored: Vec<usize> = anchors.iter().map(|a| a.0).collect();
    let up = match initial {
        crate::design::Initial::Down => -1.0,
        crate::design::Initial::Z(_) => 0.0,
        _ => 1.0,
    };
    OutputFrame::new(model, layout, &anchored, up)
}

/// Rod-vertex widths (w_n, w_b) from the control-point widths through the H basis.
pub fn rod_widths(d: &Design, s: &Sampling) -> (Vec<f64>, Vec<f64>) {
    let q = d.control_points.len();
    let wn = d.width_normal.expand(q);
    let wb = d.width_binormal.expand(q);
    (
        s.rows.iter().map(|r| r.eval1(&wn)).collect(),
        s.rows.iter().map(|r| r.eval1(&wb)).collect(),
    )
}
