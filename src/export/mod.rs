//! Writers: the print sheet (SVG of the flat layout) and the print paths (G-code or polylines);
//! OBJ, PLY and STL of the deployed shape (the rods also as solids); guidance fields.

pub mod fields;
pub mod mesh_files;
pub mod outline;
pub mod print_gcode;
pub mod print_path;
pub mod print_polylines;
pub mod report;
pub mod rod_solids;
pub mod svg;
mod svg_sheet;

/// Plan the print of `scene` with `settings` and render it in `settings.format`.
pub fn print_paths(
    scene: &crate::Scene,
    settings: &print_path::PrintSettings,
) -> crate::Result<String> {
    let plan = print_path::plan(scene, settings)?;
    Ok(match settings.format {
        print_path::PrintFormat::Gcode => print_gcode::gcode(scene, settings, &plan),
        print_path::PrintFormat::Polylines => print_polylines::polylines(scene, settings, &plan),
    })
}
