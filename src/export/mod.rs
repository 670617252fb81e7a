//! Writers: SVG of the flat layout; OBJ and PLY of the deployed shape; guidance fields.

pub mod fields;
pub mod mesh_files;
pub mod svg;
