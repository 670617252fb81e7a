//! The plain-text polylines format of a [`PrintPlan`] (for slicers, robots, or checking).
//!
//! Grammar (one item per line, tokens separated by single spaces, numbers in fixed notation):
//! ```text
//! file    := "kps-print-paths 1" NL comment* "units mm" NL "layer_height" SP h NL
//!            "layers" SP L NL "paths" SP P NL path* "end" NL
//! comment := "#" text NL
//! path    := "path rod=" R " pass=" J " passes=" N " layer=" K " z=" Z " closed=" (0|1)
//!            " points=" M NL first seg{M−1} "endpath" NL
//! first   := X SP Y NL                       start point
//! seg     := X SP Y SP W SP H NL             end point, width and height of the segment to it
//! ```
//! X, Y are bed coordinates (layout + origin, mm, 7 decimals); Z the nozzle height of the layer
//! (mm); W the deposited line width and H its height (mm, 9 decimals); J is 0-based, K 1-based.
//! Paths are in print order; a closed path repeats its first point at the end.

use super::print_gcode::{header_comments, num};
use super::print_path::{PrintPlan, PrintSettings};
use crate::scene::Scene;
use std::fmt::Write;

/// The polylines text of `plan` (made from `scene` with settings `s`).
pub fn polylines(scene: &Scene, s: &PrintSettings, plan: &PrintPlan) -> String {
    let mut o = String::from("kps-print-paths 1\n");
    o.push_str(&header_comments("#", scene, s, plan));
    let h = num(plan.layer_height, 9);
    let _ = writeln!(
        o,
        "units mm\nlayer_height {h}\nlayers {}\npaths {}",
        plan.layers,
        plan.paths.len()
    );
    for p in &plan.paths {
        let _ = writeln!(
            o,
            "path rod={} pass={} passes={} layer={} z={} closed={} points={}",
            p.rod,
            p.pass,
            p.passes,
            p.layer,
            num(p.z, 7),
            u8::from(p.closed),
            p.points.len()
        );
        let q = p.points[0];
        let _ = writeln!(o, "{} {}", num(q[0], 7), num(q[1], 7));
        for (k, q) in p.points[1..].iter().enumerate() {
            let _ = writeln!(
                o,
                "{} {} {} {h}",
                num(q[0], 7),
                num(q[1], 7),
                num(p.widths[k], 9)
            );
        }
        o.push_str("endpath\n");
    }
    o.push_str("end\n");
    o
}
