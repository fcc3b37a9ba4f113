//! `softgrasp info MESH [--json]`: statistics of a 2D mesh (or outline after meshing) or of
//! a tetrahedral mesh (or closed surface after meshing); the dimension follows the data.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use serde::Serialize;

use softgrasp::io::{AnyMeshSource, MeshSource, PlacedSolid};
use softgrasp::mesh::{MeshInfo, SolidInfo, TriMesh2d};

use super::object::{PlaceArgs, PlacementOut};

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Mesh (.msh, .obj, .mesh, .node/.ele), outline (.svg, .xy, .txt, .outline, .csv) or
    /// closed surface (.stl, .ply, .obj or .msh in space) file.
    pub mesh: PathBuf,
    /// Element size for meshing an outline or a surface (in --unit; default 1/200 of an
    /// outline's perimeter, a tenth of the cube root of a surface's volume).
    #[arg(long)]
    pub size: Option<f64>,
    #[command(flatten)]
    pub place: PlaceArgs,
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

/// The statistics of a solid and how it was placed.
#[derive(Debug, Serialize)]
struct SolidReport {
    #[serde(flatten)]
    info: SolidInfo,
    placement: PlacementOut,
}

pub(crate) fn print_solid_info(solid: &PlacedSolid, json: bool) -> anyhow::Result<()> {
    let report = SolidReport {
        info: SolidInfo::of(&solid.mesh),
        placement: PlacementOut::of(solid),
    };
    if json {
        outln!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    crate::cli::emit(&report.info.text());
    if let Some(f) = &report.placement.resting_facet {
        let shown: Vec<String> = f.support_nodes.iter().take(12).map(|k| k.to_string()).collect();
        let n = f.normal_in_file;
        outln!(
            "resting facet: facing ({:.4}, {:.4}, {:.4}) in the file, {} support nodes ({}{}), area {:.4e} m², centre of mass {:.3e} m inside",
            n[0],
            n[1],
            n[2],
            f.support_count,
            shown.join(", "),
            if f.support_count > shown.len() {
                ", …"
            } else {
                ""
            },
            f.area,
            f.stability_margin
        );
    }
    if let Some(line) = report.placement.text() {
        outln!("{line}");
    }
    if let Some(note) = super::object::unit_note(solid) {
        outln!("note: {note}");
    }
    Ok(())
}

pub fn run(a: &InfoArgs) -> anyhow::Result<()> {
    let context = || format!("cannot load {}", a.mesh.display());
    match softgrasp::io::read_any(&a.mesh).with_context(context)? {
        AnyMeshSource::Planar(src) => {
            let mesh = match src {
                MeshSource::Mesh(m) => m,
                MeshSource::Outline(o) => {
                    let size = a.size.unwrap_or_else(|| softgrasp::io::default_outline_size(&o));
                    softgrasp::mesh::mesh_outline(&o, &softgrasp::mesh::MeshOptions::with_size(size))?
                }
            };
            print_info(&a.place.planar(mesh)?, a.json)
        }
        AnyMeshSource::Solid(src) => {
            let solid = softgrasp::io::place_solid(src, &a.place.options(a.size, true), None)
                .with_context(context)?;
            print_solid_info(&solid, a.json)
        }
    }
}
