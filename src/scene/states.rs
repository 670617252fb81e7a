//! Other stable states of the same design (multistability, docs/DESIGN.md §5).
//!
//! Which stable state a cold deploy reaches can hinge on round-off: a control point moved by
//! 1e-9 mm changes the mesh and the path off the flat layout, and some designs then land on
//! another stable state tens of millimetres away. `find_states` makes that visible. Each
//! probe deploys a copy of the design with one control point moved by `perturbation` (or,
//! where the problem is not symmetric about the layout plane, with the opposite `initial`
//! branch), carries the probe's shape over to this scene's own mesh (`seed_from`) and
//! re-solves it there. What is kept is a converged, stable equilibrium of exactly this
//! scene's design and mesh, not of the perturbed copy, so its energy compares with the
//! current state's and `adopt_state` can switch to it.

use super::Scene;
use crate::error::{Error, ErrorKind, Result};
use crate::model::system::State;
use crate::solve::newton::{NewtonSettings, SolveReport, Solver};

/// Settings of `Scene::find_states`.
#[derive(Clone, Debug)]
pub struct StateSearch {
    /// Number of probes (cold deploys of a perturbed copy). Default 6.
    pub probes: u32,
    /// Control-point move of a probe (mm). Default 1e-6: far below any printer's
    /// resolution, so every probe is the same design in practice.
    pub perturbation: f64,
    /// Two stable states are distinct when their control points lie farther apart than
    /// this (RMS, mm, after the best rigid alignment of each part).
    /// Default 0.5 mm: above the discretization level (the same state on two meshes of
    /// one resolution differs by ≲ 0.1 mm).
    pub distinct: f64,
    /// Two stable states whose energies agree to this relative difference are one state
    /// that moves along a near-zero-energy mode (a mechanism of the fabric or the network),
    /// however far apart: the report gives that drift as the spread. Default 1e-7: measured,
    /// two-disks drifts up to 2.4 mm (each disk aligned on its own) at energies equal to
    /// 2e-13 and disk-spokes 0.8–1.7 mm at 2e-9, while Fig. 2's frame has distinct states 4e-4 apart
    /// in energy. States related by an exact symmetry of the design have equal energies
    /// too and are counted as one.
    pub same_energy: f64,
}

impl Default for StateSearch {
    fn default() -> Self {
        StateSearch {
            probes: 6,
            perturbation: 1e-6,
            distinct: 0.5,
            same_energy: 1e-7,
        }
    }
}

impl StateSearch {
    /// Check the settings; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |f: &str, why: &str| Err(Error::invalid_argument(format!("{f}: {why}")));
        if self.probes == 0 || self.probes > 64 {
            return bad("probes", "must be 1 … 64");
        }
        if !(self.perturbation.is_finite() && self.perturbation > 0.0) {
            return bad("perturbation", "must be finite and > 0 (mm)");
        }
        if !(self.distinct.is_finite() && self.distinct > 0.0) {
            return bad("distinct", "must be finite and > 0 (mm)");
        }
        if !(self.same_energy.is_finite() && self.same_energy >= 0.0) {
            return bad("same_energy", "must be finite and ≥ 0");
        }
        Ok(())
    }
}

/// A stable equilibrium of the scene's design and mesh other than its current state.
#[derive(Clone, Debug)]
pub struct FoundState {
    /// Energy E (N·mm) and the smallest Hessian eigenvalue estimate of its stability check.
    pub energy: f64,
    pub min_eigenvalue: f64,
    /// Distance of its control points from the current state's (mm): RMS and largest, after
    /// the best rigid alignment.
    pub rms: f64,
    pub max: f64,
    /// The probe that found it first (0-based) and how many probes reached it.
    pub probe: u32,
    pub hits: u32,
    /// Largest control-point RMS distance (mm) of a probe result counted as this state.
    pub spread: f64,
    state: State,
    fixed: Vec<usize>,
}

/// What `Scene::find_states` did.
#[derive(Clone, Debug, Default)]
pub struct StateSearchReport {
    /// Probes run, and how many of them gave a stable equilibrium on this scene's mesh.
    pub probes: u32,
    pub solved: u32,
    /// Probes that came back to the current state (`StateSearch::distinct`, `same_energy`),
    /// and the largest control-point RMS distance (mm) among them: how far the shape drifts
    /// along near-zero-energy modes (0 when none came back).
    pub current: u32,
    pub current_spread: f64,
    /// Distinct other stable states found (`Scene::found_states`).
    pub states: usize,
    /// Lowest energy among the current and the found states, and the current state's.
    pub lowest_energy: f64,
    pub current_energy: f64,
    pub seconds: f64,
    pub message: String,
}

/// The fields a probe's re-solve on this scene changes, kept to put the scene back.
struct Saved {
    state: State,
    positions: Vec<[f64; 3]>,
    fixed: Vec<usize>,
    solver: Option<Solver>,
    from_flat: bool,
    anchor_progress: f64,
    stage_open: bool,
    at_equilibrium: bool,
    last_report: Option<SolveReport>,
    sensitivity: Option<crate::sensitivity::Sensitivity>,
    frame_jacobian: Option<crate::model::output_frame::FrameJacobian>,
}

impl Scene {
    /// Look for other stable states of this design (module doc): `search.probes` probes,
    /// each one cold deploy of a perturbed copy plus a re-solve on this mesh. The scene
    /// must be at a stable equilibrium (a converged solve); it is left exactly there. The
    /// states found replace any found before (`found_states`, sorted by energy); an edit,
    /// a solve that moves the state or `adopt_state` clears or renews them. `cancel` is
    /// asked before each probe with (probe, probes); a cancel keeps what was found so far.
    pub fn find_states(
        &mut self,
        newton: &NewtonSettings,
        search: &StateSearch,
        cancel: &mut dyn FnMut(u32, u32) -> bool,
    ) -> Result<StateSearchReport> {
        search.validate()?;
        newton.validate("newton")?;
        if !self.at_equilibrium {
            return Err(Error::new(
                ErrorKind::NotConverged,
                "find_states: the scene is not at a stable equilibrium; solve it first",
            ));
        }
        let t0 = std::time::Instant::now();
        let current_energy = self.energy_of(&self.state);
        let mut rep = StateSearchReport {
            current_energy,
            ..Default::default()
        };
        let mut found: Vec<FoundState> = Vec::new();
        let mut cancelled = false;
        for probe in 0..search.probes {
            if cancel(probe, search.probes) {
                cancelled = true;
                break;
            }
            rep.probes += 1;
            let Some(d) = self.probe_design(probe, search) else {
                continue;
            };
            let Some((state, fixed, srep)) = self.solve_probe(&d, newton) else {
                continue;
            };
            rep.solved += 1;
            let energy = srep.energy;
            let same = |a: &State, ea: f64| {
                let (rms, max) = self.control_point_distance(a, &state);
                let tied = (energy - ea).abs() <= search.same_energy * energy.abs().max(ea.abs());
                (rms <= search.distinct || tied, rms, max)
            };
            let (is_current, rms, max) = same(&self.state, current_energy);
            if is_current {
                rep.current += 1;
                rep.current_spread = rep.current_spread.max(rms);
                continue;
            }
            let mut known = false;
            for f in &mut found {
                let (hit, d, _) = same(&f.state, f.energy);
                if hit {
                    f.hits += 1;
                    f.spread = f.spread.max(d);
                    known = true;
                    break;
                }
            }
            if known {
                continue;
            }
            found.push(FoundState {
                energy,
                min_eigenvalue: srep.min_eigenvalue,
                rms,
                max,
                probe,
                hits: 1,
                spread: 0.0,
                state,
                fixed,
            });
        }
        found.sort_by(|a, b| a.energy.total_cmp(&b.energy).then(a.probe.cmp(&b.probe)));
        rep.states = found.len();
        rep.lowest_energy = found
            .iter()
            .map(|f| f.energy)
            .fold(current_energy, f64::min);
        rep.seconds = t0.elapsed().as_secs_f64();
        rep.message = format!(
            "{}{} of {} probes reached a stable state on this mesh: {} the current one \
             (spread {:.3} mm), {} other distinct stable state{} (more than {} mm apart and \
             energies more than {:e} apart){}",
            if cancelled { "cancelled: " } else { "" },
            rep.solved,
            rep.probes,
            rep.current,
            rep.current_spread,
            rep.states,
            if rep.states == 1 { "" } else { "s" },
            search.distinct,
            search.same_energy,
            if rep.lowest_energy < current_energy {
                format!(
                    "; the lowest has energy {:.6} N·mm against the current {:.6}",
                    rep.lowest_energy, current_energy
                )
            } else {
                String::new()
            }
        );
        self.cache.found_states = found;
        self.cache.state_search = Some(rep.clone());
        if cancelled {
            return Err(Error::new(ErrorKind::Cancelled, rep.message.clone()));
        }
        Ok(rep)
    }

    /// The other stable states of the last `find_states`, lowest energy first.
    pub fn found_states(&self) -> &[FoundState] {
        &self.cache.found_states
    }

    /// The report of the last `find_states` since the state or design last changed (its
    /// `current_energy` follows `adopt_state`), or None.
    pub fn state_search(&self) -> Option<&StateSearchReport> {
        self.cache.state_search.as_ref()
    }

    /// Make found state `i` the scene's state. The state it replaces takes its place in the
    /// list (adopting `i` again goes back), and every distance is then measured from the new
    /// current state.
    pub fn adopt_state(&mut self, i: usize) -> Result<()> {
        if i >= self.cache.found_states.len() {
            return Err(Error::invalid_argument(format!(
                "index: {i} is out of range ({} found states)",
                self.cache.found_states.len()
            )));
        }
        // Found states and their search report are set and cleared together.
        let Some(mut search) = self.cache.state_search.take() else {
            return Err(Error::invalid_argument("index: no state search at hand"));
        };
        let mut list = std::mem::take(&mut self.cache.found_states);
        let chosen = &mut list[i];
        std::mem::swap(&mut chosen.state, &mut self.state);
        std::mem::swap(&mut chosen.fixed, &mut self.fixed);
        std::mem::swap(&mut chosen.energy, &mut search.current_energy);
        chosen.min_eigenvalue = self
            .last_report
            .as_ref()
            .map_or(f64::NAN, |r| r.min_eigenvalue);
        self.positions = self.model.positions(&self.state);
        self.solver = None;
        self.from_flat = false;
        self.anchor_progress = 1.0;
        self.stage_open = false;
        self.stage_start = None;
        self.at_equilibrium = true;
        self.last_report = None;
        self.drop_sensitivity();
        for f in &mut list {
            (f.rms, f.max) = self.control_point_distance(&self.state, &f.state);
        }
        self.cache.found_states = list;
        self.cache.state_search = Some(search);
        Ok(())
    }

    /// The design of probe `k`: the opposite `initial` branch first where the problem is not
    /// symmetric about the layout plane (there it is a different path; where it is
    /// symmetric it only gives the mirror image, which the solve maps back), else control
    /// point ⌊j·n/m⌋ (m = ⌈probes/2⌉) moved along x by +δ (even j) or −δ (odd j).
    fn probe_design(&self, k: u32, search: &StateSearch) -> Option<crate::design::Design> {
        use crate::design::Initial;
        let flip = !self.mirror_symmetric() && !matches!(self.design.initial, Initial::Z(_));
        let j = if flip {
            if k == 0 {
                let mut d = self.design.clone();
                d.initial = match d.initial {
                    Initial::Down => Initial::Up,
                    _ => Initial::Down,
                };
                return Some(d);
            }
            k - 1
        } else {
            k
        };
        let n = self.design.control_points.len();
        let m = search.probes.div_ceil(2) as usize;
        let cp = ((j / 2) as usize * n / m.max(1)).min(n.saturating_sub(1));
        let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
        let mut p = self.design.parameters();
        p[2 * cp] += sign * search.perturbation;
        self.design.with_parameters(&p).ok()
    }

    /// Deploy `d` cold on its own scene, carry the shape to this mesh and re-solve here; the
    /// scene is put back as it was. The stable state reached here, its fixed DOFs and the
    /// re-solve's report, or None.
    fn solve_probe(
        &mut self,
        d: &crate::design::Design,
        newton: &NewtonSettings,
    ) -> Option<(State, Vec<usize>, SolveReport)> {
        let mut probe = Scene::new(d).ok()?;
        let (_, res) = probe.solve(newton, &mut crate::solve::newton::no_progress);
        if res.is_err() || !probe.at_equilibrium {
            return None;
        }
        let saved = Saved {
            state: self.state.clone(),
            positions: self.positions.clone(),
            fixed: self.fixed.clone(),
            solver: self.solver.take(),
            from_flat: self.from_flat,
            anchor_progress: self.anchor_progress,
            stage_open: self.stage_open,
            at_equilibrium: self.at_equilibrium,
            last_report: self.last_report.take(),
            sensitivity: self.cache.sensitivity.take(),
            frame_jacobian: self.cache.frame_jacobian.take(),
        };
        let out = if self.seed_from(&probe) {
            let (rep, res) = self.solve(newton, &mut crate::solve::newton::no_progress);
            (res.is_ok() && rep.stable).then(|| (self.state.clone(), self.fixed.clone(), rep))
        } else {
            None
        };
        self.state = saved.state;
        self.positions = saved.positions;
        self.fixed = saved.fixed;
        self.solver = saved.solver;
        self.from_flat = saved.from_flat;
        self.anchor_progress = saved.anchor_progress;
        self.stage_open = saved.stage_open;
        self.stage_start = None;
        self.at_equilibrium = saved.at_equilibrium;
        self.last_report = saved.last_report;
        self.cache.sensitivity = saved.sensitivity;
        self.cache.frame_jacobian = saved.frame_jacobian;
        out
    }

    /// Energy E of state `st` on this scene's model.
    fn energy_of(&self, st: &State) -> f64 {
        let nd = self.model.n_dofs();
        let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
        self.model.assemble(st, &mut g, &mut gabs, None)
    }

    /// RMS and largest distance (mm) between the control-point vertices of two states, after
    /// the best rigid alignment of each part of `b` onto `a` (`align::aligned_distance_by_part`:
    /// disconnected parts move independently). Also with anchors: what anchors leave free (a
    /// rod pinned at two points turns about their line at no cost) is a rigid motion, and
    /// states of different shape stay apart after any alignment.
    fn control_point_distance(&self, a: &State, b: &State) -> (f64, f64) {
        let (xa, xb) = (self.model.positions(a), self.model.positions(b));
        let verts: Vec<usize> = (0..self.design.control_points.len())
            .filter_map(|i| self.control_point_vertex(i))
            .collect();
        let pa: Vec<f64> = verts.iter().flat_map(|&v| xa[v]).collect();
        let pb: Vec<f64> = verts.iter().flat_map(|&v| xb[v]).collect();
        let part: Vec<usize> = verts.iter().map(|&v| self.model.component[v]).collect();
        crate::align::aligned_distance_by_part(&pb, &pa, &part)
    }
}
