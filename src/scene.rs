//! A scene: one design, sampled and meshed, with its current state. This is what the C API's
//! `KpsScene` handle owns.

use crate::design::topology::{self, Network, Sampling};
use crate::design::Design;
use crate::error::Result;
use crate::mesh::harmonic::Harmonic;
use crate::mesh::{self, FabricMesh, MeshSettings};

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
}

impl Scene {
    pub fn new(design: &Design) -> Result<Scene> {
        Self::with_settings(design, &MeshSettings::default())
    }

    pub fn with_settings(design: &Design, settings: &MeshSettings) -> Result<Scene> {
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
        let positions = layout.iter().map(|p| [p[0], p[1], 0.0]).collect();
        Ok(Scene {
            design: design.clone(),
            sampling,
            network,
            mesh,
            harmonic,
            layout,
            positions,
        })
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

    /// Per-vertex binormal (in-plane) and normal widths of rod vertices (same basis as H).
    pub fn rod_vertex_widths(&self) -> (Vec<f64>, Vec<f64>) {
        let q = self.design.control_points.len();
        let wn = self.design.width_normal.expand(q);
        let wb = self.design.width_binormal.expand(q);
        let n: Vec<f64> = self.sampling.rows.iter().map(|r| r.eval1(&wn)).collect();
        let b: Vec<f64> = self.sampling.rows.iter().map(|r| r.eval1(&wb)).collect();
        (n, b)
    }
}
