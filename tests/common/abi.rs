//! C-ABI handles for the tests that drive the library through `kps::ffi` (scenes, edits,
//! designs), freed on drop, with the queries they share.

use kps::ffi::*;
use nalgebra::Vector3;
use std::ffi::CString;

/// A scene handle, freed on drop.
pub struct CScene(pub *mut KpsScene);

impl Drop for CScene {
    fn drop(&mut self) {
        assert_eq!(kps_scene_free(self.0), KpsStatus::KPS_OK);
    }
}

pub fn c_design(d: &kps::Design) -> *mut KpsDesign {
    let json = CString::new(kps::design::to_json(d)).unwrap();
    let mut dh: *mut KpsDesign = std::ptr::null_mut();
    let len = json.as_bytes().len();
    assert_eq!(
        kps_design_from_json(json.as_ptr(), len, &mut dh),
        KpsStatus::KPS_OK
    );
    dh
}

pub fn scene(d: &kps::Design) -> CScene {
    let dh = c_design(d);
    let mut c: *mut KpsScene = std::ptr::null_mut();
    assert_eq!(kps_scene_new(dh, &mut c), KpsStatus::KPS_OK);
    assert_eq!(kps_design_free(dh), KpsStatus::KPS_OK);
    CScene(c)
}

impl CScene {
    pub fn info(&self) -> KpsSceneInfo {
        let mut i = KpsSceneInfo::default();
        assert_eq!(kps_scene_info(self.0, &mut i), KpsStatus::KPS_OK);
        i
    }

    pub fn solve(&self) -> KpsSolveReport {
        let mut o = std::mem::MaybeUninit::<KpsSolveOptions>::uninit();
        assert_eq!(kps_solve_options_default(o.as_mut_ptr()), KpsStatus::KPS_OK);
        // SAFETY: initialized by kps_solve_options_default.
        let o = unsafe { o.assume_init() };
        let mut r = std::mem::MaybeUninit::<KpsSolveReport>::uninit();
        assert_eq!(
            kps_scene_solve(self.0, &o, r.as_mut_ptr()),
            KpsStatus::KPS_OK
        );
        // SAFETY: written on KPS_OK.
        let r = unsafe { r.assume_init() };
        assert!(r.stable);
        r
    }

    /// A solve to residual 1e-11 (the round-off floor is ≈ 2e-12 here): positions to ≈ 1e-9 mm,
    /// so that central differences of re-solved equilibria resolve S.
    pub fn solve_tight(&self) {
        let mut o = std::mem::MaybeUninit::<KpsSolveOptions>::uninit();
        assert_eq!(kps_solve_options_default(o.as_mut_ptr()), KpsStatus::KPS_OK);
        // SAFETY: initialized by kps_solve_options_default.
        let mut o = unsafe { o.assume_init() };
        o.tolerance = 1e-11;
        let mut r = std::mem::MaybeUninit::<KpsSolveReport>::uninit();
        assert_eq!(
            kps_scene_solve(self.0, &o, r.as_mut_ptr()),
            KpsStatus::KPS_OK
        );
    }

    pub fn positions(&self) -> Vec<Vector3<f64>> {
        let n = self.info().vertices;
        let mut x = vec![0.0; 3 * n];
        assert_eq!(
            kps_scene_positions(self.0, x.as_mut_ptr(), 3 * n),
            KpsStatus::KPS_OK
        );
        x.chunks_exact(3)
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect()
    }

    pub fn layout(&self) -> Vec<Vector3<f64>> {
        let n = self.info().vertices;
        let mut x = vec![0.0; 2 * n];
        assert_eq!(
            kps_scene_layout_positions(self.0, x.as_mut_ptr(), 2 * n),
            KpsStatus::KPS_OK
        );
        x.chunks_exact(2)
            .map(|p| Vector3::new(p[0], p[1], 0.0))
            .collect()
    }

    pub fn triangles(&self) -> Vec<[usize; 3]> {
        let n = self.info().triangles;
        let mut t = vec![0u32; 3 * n];
        assert_eq!(
            kps_scene_triangles(self.0, t.as_mut_ptr(), 3 * n),
            KpsStatus::KPS_OK
        );
        t.chunks_exact(3)
            .map(|c| [c[0] as usize, c[1] as usize, c[2] as usize])
            .collect()
    }

    pub fn rod_chain(&self, rod: usize) -> Vec<usize> {
        let mut n = 0usize;
        assert_eq!(
            kps_scene_rod_vertices(self.0, rod, std::ptr::null_mut(), 0, &mut n),
            KpsStatus::KPS_OK
        );
        let mut v = vec![0u32; n];
        assert_eq!(
            kps_scene_rod_vertices(self.0, rod, v.as_mut_ptr(), n, &mut n),
            KpsStatus::KPS_OK
        );
        v.into_iter().map(|i| i as usize).collect()
    }

    pub fn set_design(&self, d: &kps::Design) {
        let dh = c_design(d);
        assert_eq!(kps_scene_set_design(self.0, dh), KpsStatus::KPS_OK);
        assert_eq!(kps_design_free(dh), KpsStatus::KPS_OK);
    }
}

impl CScene {
    /// Positions flat (3 per vertex), as goals and S columns are laid out.
    pub fn positions_flat(&self) -> Vec<f64> {
        self.positions()
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .collect()
    }

    /// Layout positions (x, y).
    pub fn layout_xy(&self) -> Vec<[f64; 2]> {
        self.layout().iter().map(|p| [p.x, p.y]).collect()
    }

    /// The mesh vertex of control point `i`.
    pub fn cp_vertex(&self, i: usize) -> usize {
        let mut v = 0u32;
        assert_eq!(
            kps_scene_control_point_vertex(self.0, i, &mut v),
            KpsStatus::KPS_OK
        );
        v as usize
    }
}

/// An edit handle, freed on drop.
pub struct CEdit(pub *mut KpsEdit);

impl Drop for CEdit {
    fn drop(&mut self) {
        assert_eq!(kps_edit_free(self.0), KpsStatus::KPS_OK);
    }
}

/// This thread's last error message.
pub fn last_error() -> String {
    let n = kps_last_error_message(std::ptr::null_mut(), 0);
    let mut buf = vec![0u8; n];
    kps_last_error_message(buf.as_mut_ptr() as *mut _, n);
    String::from_utf8_lossy(&buf[..n.saturating_sub(1)]).into_owned()
}
