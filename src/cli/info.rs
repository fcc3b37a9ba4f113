//! `softgrasp info MESH [--json]`: statistics of a 2D mesh (or outline after meshing) or of
//! a tetrahedral mesh (or closed surface after meshing); the dimension follows the data.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use softgrasp::io::AnyMesh;
use softgrasp::mesh::{MeshInfo, SolidInfo, TetMesh3d, TriMesh2d};

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Mesh (.msh, .obj, .mesh, .node/.ele), outline (.svg, .xy, .txt, .outline, .csv) or
    /// closed surface (.stl, .ply, .obj or .msh in space) file.
    pub mesh: PathBuf,
    /// Element size for meshing an outline or a surface (m; default 1/200 of an outline's
    /// perimeter, a tenth of the cube root of a surface's volume).
    #[arg(long)]
    pub size: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub(crate) fn print_info(mesh: &TriMesh2d, json: bool) -> anyhow::Result<()> {
    let info = MeshInfo::of(mesh);
    if json {
        outln!("{}", serde_json::to_string(&info)?);
    } else {
        crate::cli::emit(&info.text());
    }
    Ok(())
}

pub(crate) fn print_solid_info(mesh: &TetMesh3d, json: bool) -> anyhow::Result<()> {
    let info = SolidInfo::of(mesh);
    if json {
        outln!("{}", serde_json::to_string(&info)?);
    } else {
        crate::cli::emit(&info.text());
    }
    Ok(())
}

pub fn run(a: &InfoArgs) -> anyhow::Result<()> {
    match softgrasp::io::load_any(&a.mesh, a.size)
        .with_context(|| format!("cannot load {}", a.mesh.display()))?
    {
        AnyMesh::Planar(m) => print_info(&m, a.json),
        AnyMesh::Solid(m) => print_solid_info(&m, a.json),
    }
}
