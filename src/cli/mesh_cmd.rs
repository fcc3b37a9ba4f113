//! `softgrasp mesh`: generate a mesh from a procedural shape (2D) or solid (3D), an outline
//! file or a closed surface file, or convert a mesh file. Writes Gmsh MSH 4.1, legacy VTK
//! (2D) or VTK XML `.vtu` (3D), by the output extension.
//!
//! The dimension follows the shape (the 3D solids `sphere`, `box`, `ellipsoid`,
//! `cylinder`, `frustum`, `torus` share no name with the 2D shapes) or the input file's
//! data (tetrahedra or a closed surface in space are 3D).

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use softgrasp::io::{AnyMeshSource, MeshSource, PlacedSolid};
use softgrasp::mesh::placement::Placement;
use softgrasp::mesh::{MeshOptions, Shape, SolidShape, TriMesh2d, mesh_outline};

use super::object::PlaceArgs;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShapeKind {
    /// 2D: rectangle --width × --height (default 0.1 × 0.1, the foam square).
    Rectangle,
    /// 2D: square of side --width.
    Square,
    /// 2D: rectangle with corners rounded by --radius.
    RoundedRectangle,
    /// 2D: disk of --radius.
    Disk,
    /// 2D: solid ellipse with semi-axes --a, --b.
    Ellipse,
    /// 2D: elliptic ring: outer semi-axes --a, --b, wall thickness --wall.
    Ring,
    /// 2D: lobed solid: --radius, --amplitude, --lobes.
    Lobed,
    /// 3D: ball of --radius (default 0.05), resting on z = 0.
    Sphere,
    /// 3D: box of --extent X,Y,Z (default 0.1,0.1,0.1), base in z = 0.
    Box,
    /// 3D: ellipsoid of semi-axes --radii A,B,C (default 0.05,0.04,0.03).
    Ellipsoid,
    /// 3D: cylinder of --radius (default 0.05) and --height (default 0.1).
    Cylinder,
    /// 3D: frustum with --bottom-radius, --top-radius, --height (default: the thesis's jelly,
    /// 0.031, 0.025, 0.031).
    Frustum,
    /// 3D: torus of ring --radius (default 0.04) and --tube radius (default 0.015).
    Torus,
}

impl ShapeKind {
    fn is_solid(self) -> bool {
        matches!(
            self,
            ShapeKind::Sphere
                | ShapeKind::Box
                | ShapeKind::Ellipsoid
                | ShapeKind::Cylinder
                | ShapeKind::Frustum
                | ShapeKind::Torus
        )
    }
}

/// Three comma-separated numbers `X,Y,Z`.
pub(crate) fn triple(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("cannot read a number from {t:?}"))
        })
        .collect::<Result<_, _>>()?;
    <[f64; 3]>::try_from(v).map_err(|v| format!("expected three numbers X,Y,Z, got {}", v.len()))
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct MeshArgs {
    /// Input file: an outline (.svg, .xy, .txt, .outline, .csv) or closed surface (.obj, .stl,
    /// .ply, or a triangle .msh in space) to mesh, or a mesh (.msh, .obj, .mesh, .node/.ele)
    /// to convert.
    pub input: Option<PathBuf>,
    /// Procedural shape to mesh instead of an input file (2D shapes and 3D solids).
    #[arg(long, value_enum, conflicts_with = "input")]
    pub shape: Option<ShapeKind>,
    /// Width (m) of a rectangle, square or rounded rectangle.
    #[arg(long, default_value_t = 0.1)]
    pub width: f64,
    /// Height (m) of a rectangle or rounded rectangle (default 0.1), a cylinder (0.1) or a
    /// frustum (0.031).
    #[arg(long)]
    pub height: Option<f64>,
    /// Radius (m) of a disk, lobed shape, rounded corner, sphere or cylinder (default 0.05),
    /// or the ring radius of a torus (0.04).
    #[arg(long)]
    pub radius: Option<f64>,
    /// Semi-axis along x (m) of an ellipse or ring.
    #[arg(long, default_value_t = 0.082)]
    pub a: f64,
    /// Semi-axis along y (m) of an ellipse or ring.
    #[arg(long, default_value_t = 0.059)]
    pub b: f64,
    /// Wall thickness (m) of a ring.
    #[arg(long, default_value_t = 0.002)]
    pub wall: f64,
    /// Relative lobe amplitude of a lobed shape.
    #[arg(long, default_value_t = 0.18)]
    pub amplitude: f64,
    /// Number of lobes of a lobed shape.
    #[arg(long, default_value_t = 3)]
    pub lobes: u32,
    /// Extent X,Y,Z (m) of a box.
    #[arg(long, value_parser = triple, default_value = "0.1,0.1,0.1")]
    pub extent: [f64; 3],
    /// Semi-axes A,B,C (m) of an ellipsoid along x, y, z.
    #[arg(long, value_parser = triple, default_value = "0.05,0.04,0.03")]
    pub radii: [f64; 3],
    /// Bottom radius (m) of a frustum.
    #[arg(long, default_value_t = 0.031)]
    pub bottom_radius: f64,
    /// Top radius (m) of a frustum.
    #[arg(long, default_value_t = 0.025)]
    pub top_radius: f64,
    /// Tube radius (m) of a torus.
    #[arg(long, default_value_t = 0.015)]
    pub tube: f64,
    /// Target element size (m; for an input file in --unit). Default: 1/200 of the perimeter
    /// (2D); a tenth of the cube root of the volume (3D).
    #[arg(long)]
    pub size: Option<f64>,
    /// The unit and up axis of an input file (a solid read from a file is set down on its
    /// resting facet and written in metres, z up).
    #[command(flatten)]
    pub place: PlaceArgs,
    /// Boundary vertex spacing (m, 2D only). Default: --size.
    #[arg(long)]
    pub boundary_size: Option<f64>,
    /// Minimum angle the 2D refinement aims for (degrees).
    #[arg(long, default_value_t = 25.0)]
    pub min_angle: f64,
    /// Output file (.msh or .vtk for 2D; .msh or .vtu for 3D).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Print the statistics of the result as JSON (the `info` keys).
    #[arg(long)]
    pub json: bool,
}

impl MeshArgs {
    fn shape(&self, kind: ShapeKind) -> Option<Shape> {
        let radius = self.radius.unwrap_or(0.05);
        let height = self.height.unwrap_or(0.1);
        Some(match kind {
            ShapeKind::Rectangle => Shape::Rectangle {
                width: self.width,
                height,
            },
            ShapeKind::Square => Shape::Rectangle {
                width: self.width,
                height: self.width,
            },
            ShapeKind::RoundedRectangle => Shape::RoundedRectangle {
                width: self.width,
                height,
                radius,
            },
            ShapeKind::Disk => Shape::Disk { radius },
            ShapeKind::Ellipse => Shape::Ellipse { a: self.a, b: self.b },
            ShapeKind::Ring => Shape::Ring {
                a: self.a,
                b: self.b,
                wall: self.wall,
            },
            ShapeKind::Lobed => Shape::Lobed {
                radius,
                amplitude: self.amplitude,
                lobes: self.lobes,
            },
            _ => return None,
        })
    }

    fn solid(&self, kind: ShapeKind) -> Option<SolidShape> {
        Some(match kind {
            ShapeKind::Sphere => SolidShape::Sphere {
                radius: self.radius.unwrap_or(0.05),
            },
            ShapeKind::Box => SolidShape::Box { extent: self.extent },
            ShapeKind::Ellipsoid => SolidShape::Ellipsoid { radii: self.radii },
            ShapeKind::Cylinder => SolidShape::Cylinder {
                radius: self.radius.unwrap_or(0.05),
                height: self.height.unwrap_or(0.1),
            },
            ShapeKind::Frustum => SolidShape::Frustum {
                bottom_radius: self.bottom_radius,
                top_radius: self.top_radius,
                height: self.height.unwrap_or(0.031),
            },
            ShapeKind::Torus => SolidShape::Torus {
                radius: self.radius.unwrap_or(0.04),
                tube: self.tube,
            },
            _ => return None,
        })
    }

    fn options(&self, perimeter: f64) -> MeshOptions {
        MeshOptions {
            size: self.size.unwrap_or(perimeter / 200.0),
            boundary_size: self.boundary_size,
            min_angle_deg: self.min_angle,
        }
    }
}

enum Meshed {
    Planar(TriMesh2d),
    Solid(Box<PlacedSolid>),
}

pub fn run(a: &MeshArgs) -> anyhow::Result<()> {
    let mesh = if let Some(kind) = a.shape {
        if a.place.unit != softgrasp::mesh::placement::Unit::M
            || a.place.up != softgrasp::mesh::placement::UpAxis::Z
        {
            bail!("--unit and --up describe an input file; a --shape is given in metres, z up");
        }
        if kind.is_solid() {
            let solid = a.solid(kind).context("not a solid")?;
            let mesh = solid.mesh(a.size.unwrap_or_else(|| solid.default_size()))?;
            Meshed::Solid(Box::new(PlacedSolid {
                mesh,
                placement: Placement::default(),
                resting: None,
                meshed_at: None,
                defects: None,
            }))
        } else {
            let shape = a.shape(kind).context("not a 2D shape")?;
            let perimeter = match a.size {
                Some(_) => 0.0,
                // A coarse outline is enough to estimate the perimeter for the default size.
                None => shape.outline(f64::MAX)?.perimeter(),
            };
            Meshed::Planar(shape.mesh(&a.options(perimeter))?)
        }
    } else if let Some(input) = &a.input {
        match softgrasp::io::read_any(input).with_context(|| format!("cannot load {}", input.display()))? {
            AnyMeshSource::Planar(MeshSource::Mesh(m)) => Meshed::Planar(a.place.planar(m)?),
            AnyMeshSource::Planar(MeshSource::Outline(o)) => {
                Meshed::Planar(a.place.planar(mesh_outline(&o, &a.options(o.perimeter()))?)?)
            }
            AnyMeshSource::Solid(src) => {
                let solid = softgrasp::io::place_solid(src, &a.place.options(a.size, true), None)
                    .with_context(|| format!("cannot mesh or place the solid of {}", input.display()))?;
                if let Some(note) = super::object::unit_note(&solid) {
                    eprintln!("note: {note}");
                }
                if let Some(note) = super::object::defects_note(&solid) {
                    eprintln!("note: {note}");
                }
                Meshed::Solid(Box::new(solid))
            }
        }
    } else {
        bail!("give an input file or --shape (see softgrasp mesh --help)");
    };
    match mesh {
        Meshed::Planar(m) => {
            softgrasp::io::write_mesh(&a.output, &m)
                .with_context(|| format!("cannot write {}", a.output.display()))?;
            super::info::print_info(&m, a.json)
        }
        Meshed::Solid(s) => {
            softgrasp::io::write_tet_mesh(&a.output, &s.mesh)
                .with_context(|| format!("cannot write {}", a.output.display()))?;
            super::info::print_solid_info(&s, a.json)
        }
    }
}
