//! `--unit` and `--up` of every subcommand that reads a mesh or a surface, and how the placed
//! solid is reported (the rotation and shift from the file, the resting facet, its support).

use std::path::Path;

use anyhow::Context;
use clap::Args;
use serde::Serialize;

use softgrasp::io::{PlacedSolid, SolidOptions};
use softgrasp::mesh::placement::{Placement, Unit, UpAxis};
use softgrasp::mesh::{SurfaceMesher, TriMesh2d};

fn parse_unit(s: &str) -> Result<Unit, String> {
    s.parse::<Unit>().map_err(|e| e.to_string())
}

fn parse_up(s: &str) -> Result<UpAxis, String> {
    s.parse::<UpAxis>().map_err(|e| e.to_string())
}

/// The unit and up axis of the input file.
#[derive(Debug, Clone, Args)]
pub struct PlaceArgs {
    /// Unit of the file's coordinates: m, cm, mm or in. Lengths that describe the file
    /// (`--size`, `--at`, `--fix-below`) are in this unit too; everything written (meshes,
    /// JSON, VTU) is in metres.
    #[arg(long, default_value = "m", value_parser = parse_unit)]
    pub unit: Unit,
    /// The file's axis that points up: z, -z, y, -y, x or -x (turned to +z).
    #[arg(long, default_value = "z", value_parser = parse_up, allow_hyphen_values = true)]
    pub up: UpAxis,
    /// Smallest element size for meshing a surface, in the file's unit (default: what its
    /// thinnest wall needs; graded mesher only).
    #[arg(long)]
    pub min_size: Option<f64>,
    /// How a surface is meshed: graded (fine at thin walls, up to --size inside) or uniform
    /// (one lattice at --size).
    #[arg(long, default_value = "uniform")]
    pub mesher: SurfaceMesher,
}

impl Default for PlaceArgs {
    /// Metres, +z up (the flags' defaults).
    fn default() -> Self {
        Self {
            unit: Unit::M,
            up: UpAxis::Z,
            min_size: None,
            mesher: SurfaceMesher::Uniform,
        }
    }
}

impl PlaceArgs {
    /// What the workbench opens: `path` read in this unit with this up axis.
    #[cfg(feature = "gui")]
    pub fn launch(&self, path: Option<std::path::PathBuf>) -> softgrasp::app::Launch {
        softgrasp::app::Launch {
            path,
            unit: self.unit,
            up: self.up,
            mesher: self.mesher,
        }
    }

    /// The loading options for an element size `size` given in the file's unit.
    pub fn options(&self, size: Option<f64>, rest: bool) -> SolidOptions {
        SolidOptions {
            unit: self.unit,
            up: self.up,
            size: size.map(|s| s * self.unit.metres()),
            min_size: self.min_size.map(|s| s * self.unit.metres()),
            mesher: self.mesher,
            rest,
        }
    }

    /// A length given in the file's unit, in metres.
    pub fn metres(&self, x: f64) -> f64 {
        x * self.unit.metres()
    }

    /// A planar mesh in metres: scaled by the unit; `--up` other than z is refused (a planar
    /// mesh lies in its own plane).
    pub fn planar(&self, mesh: TriMesh2d) -> anyhow::Result<TriMesh2d> {
        if self.up != UpAxis::Z {
            anyhow::bail!(
                "--up {} applies to solids; a planar (2D) mesh lies in its own plane",
                self.up
            );
        }
        if self.unit == Unit::M {
            return Ok(mesh);
        }
        let s = self.unit.metres();
        let v = mesh.vertices().iter().map(|p| p * s).collect();
        Ok(TriMesh2d::new(v, mesh.triangles().to_vec())?)
    }
}

/// Reads and places the solid in `path` (see [`softgrasp::io::load_solid`]); a note goes to
/// stderr when its size suggests another unit.
pub fn load_solid(
    path: &Path,
    place: &PlaceArgs,
    size: Option<f64>,
    rest: bool,
) -> anyhow::Result<PlacedSolid> {
    let solid = softgrasp::io::load_solid(path, &place.options(size, rest), None)
        .with_context(|| format!("cannot load {}", path.display()))?;
    if let Some(note) = unit_note(&solid) {
        eprintln!("note: {note}");
    }
    if let Some(note) = defects_note(&solid) {
        eprintln!("note: {note}");
    }
    Ok(solid)
}

/// A note when the surface was not one closed manifold and was repaired.
pub fn defects_note(solid: &PlacedSolid) -> Option<String> {
    solid.defects.map(|d| {
        format!(
            "the surface is not one closed manifold ({d}); it was repaired and meshed by its winding number"
        )
    })
}

/// The object's extent (bounding-box diagonal, m).
fn extent(solid: &PlacedSolid) -> f64 {
    let (lo, hi) = solid.mesh.bounding_box();
    (hi - lo).norm()
}

/// A note when the object is not hand-sized in the unit it was read in, naming the unit that
/// would make it so.
pub fn unit_note(solid: &PlacedSolid) -> Option<String> {
    let e = extent(solid);
    let unit = solid.placement.unit;
    let better = unit.suggestion(e)?;
    Some(format!(
        "read in {unit}, the object is {e:.3e} m across; if its file is in {better} (--unit {better}) it is {:.3e} m across",
        e / unit.metres() * better.metres()
    ))
}

/// The resting facet in a report.
#[derive(Debug, Serialize)]
pub struct FacetOut {
    /// The facet's outward normal in the file's frame (the side that faces the table).
    pub normal_in_file: [f64; 3],
    /// Support nodes on the facet's plane (the default fixed nodes).
    pub support_nodes: Vec<usize>,
    pub support_count: usize,
    /// Area of the support's convex polygon (m²).
    pub area: f64,
    /// How far inside that polygon the centre of mass projects (m).
    pub stability_margin: f64,
}

/// How the file's coordinates became the solid's, in a report.
#[derive(Debug, Serialize)]
pub struct PlacementOut {
    pub unit: &'static str,
    pub up: &'static str,
    /// Whether the object was turned or moved onto its resting facet.
    pub moved: bool,
    /// Whether any coordinate changed (unit, up axis or resting motion).
    pub changed: bool,
    /// x_table = scale · rotation · x_file + translation (rotation row-major, translation in m).
    pub scale: f64,
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
    /// The facet it rests on (absent when kept in the file's frame for an explicit support).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resting_facet: Option<FacetOut>,
    /// The unit that would make the object hand-sized, when it is not in the unit given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit_suggestion: Option<&'static str>,
    /// What was wrong with a surface that was not one closed manifold (repaired and meshed by
    /// its winding number with `--mesher graded`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_defects: Option<softgrasp::mesh::SurfaceDefects>,
}

impl PlacementOut {
    pub fn of(solid: &PlacedSolid) -> Self {
        Self::with(solid, &solid.placement)
    }

    /// With the placement `placement` (e.g. followed by the pick-up's own pose).
    pub fn with(solid: &PlacedSolid, placement: &Placement) -> Self {
        let resting_facet = solid.resting.as_ref().map(|f| {
            let n = solid.facet_normal_in_file().unwrap_or(f.normal);
            FacetOut {
                normal_in_file: [n.x, n.y, n.z],
                support_nodes: f.support.clone(),
                support_count: f.support.len(),
                area: f.area,
                stability_margin: f.margin,
            }
        });
        Self {
            unit: placement.unit.name(),
            up: placement.up.name(),
            moved: placement.moved,
            changed: placement.changes_coordinates(),
            scale: placement.unit.metres(),
            rotation: placement.rotation_rows(),
            translation: placement.translation(),
            resting_facet,
            unit_suggestion: placement.unit.suggestion(extent(solid)).map(|u| u.name()),
            surface_defects: solid.defects,
        }
    }

    /// One line for text output when the coordinates changed.
    pub fn text(&self) -> Option<String> {
        if !self.changed {
            return None;
        }
        let r = self.rotation;
        let t = self.translation;
        let mut s = format!("placed: read in {}, up {}", self.unit, self.up);
        if self.moved {
            s.push_str(", turned and moved onto its resting facet");
        }
        if let Some(f) = &self.resting_facet {
            let n = f.normal_in_file;
            s.push_str(&format!(
                " (facing ({:.4}, {:.4}, {:.4}) in the file, {} support nodes)",
                n[0], n[1], n[2], f.support_count
            ));
        }
        s.push_str(&format!(
            "; x_table = {} · R · x_file + t, R = [[{:.6}, {:.6}, {:.6}], [{:.6}, {:.6}, {:.6}], [{:.6}, {:.6}, {:.6}]], t = ({:.6e}, {:.6e}, {:.6e}) m",
            self.scale, r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2], t[0], t[1], t[2]
        ));
        Some(s)
    }
}
