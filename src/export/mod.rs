//! Writers: SVG of the flat layout (more formats with the mechanics).

pub mod svg;
