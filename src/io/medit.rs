//! MEDIT `.mesh` (ASCII, as written by Gmsh, MMG and Medit): the `Vertices` and
//! `Tetrahedra` sections; edges, triangles, corners and the other sections are skipped.
//! Vertex indices are 1-based; every entity ends with an integer reference.

use nalgebra::Point3;

use super::IoError;
use crate::mesh::TetMesh3d;

const FORMAT: &str = "MEDIT";

/// Whitespace-separated tokens with their line numbers; `#` starts a comment.
struct Tokens<'a> {
    tokens: Vec<(usize, &'a str)>,
    next: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        let tokens = text
            .lines()
            .enumerate()
            .flat_map(|(i, l)| {
                l.split('#')
                    .next()
                    .unwrap_or("")
                    .split_whitespace()
                    .map(move |t| (i + 1, t))
            })
            .collect();
        Self { tokens, next: 0 }
    }

    fn line(&self) -> usize {
        self.tokens.get(self.next.saturating_sub(1)).map_or(0, |t| t.0)
    }

    fn err(&self, message: String) -> IoError {
        IoError::Parse {
            format: FORMAT,
            line: self.line(),
            message,
        }
    }

    fn next(&mut self) -> Option<&'a str> {
        let t = self.tokens.get(self.next)?.1;
        self.next += 1;
        Some(t)
    }

    fn left(&self) -> usize {
        self.tokens.len() - self.next
    }

    fn parse<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, IoError> {
        let t = self
            .next()
            .ok_or_else(|| self.err(format!("unexpected end of file, expected {what}")))?;
        t.parse()
            .map_err(|_| self.err(format!("cannot read {what} from {t:?}")))
    }

    /// A section's entry count, checked against the tokens left (`per` per entry).
    fn count(&mut self, section: &str, per: usize) -> Result<usize, IoError> {
        let n: u64 = self.parse(&format!("the number of {section}"))?;
        if n.checked_mul(per as u64).is_none_or(|k| k > self.left() as u64) {
            return Err(self.err(format!("{section}: {n} entries announced, the file ends before")));
        }
        Ok(n as usize)
    }
}

/// Tokens per entry of the sections that are skipped.
fn skipped_section(name: &str, dim: usize) -> Option<usize> {
    Some(match name {
        "Edges" => 3,
        "Triangles" => 4,
        "Quadrilaterals" => 5,
        "Hexahedra" => 9,
        "Prisms" => 7,
        "Pyramids" => 6,
        "Corners" | "Ridges" | "RequiredVertices" | "RequiredEdges" | "RequiredTriangles" => 1,
        "Normals" | "Tangents" => dim,
        "NormalAtVertices" | "TangentAtVertices" | "TangentAtEdges" => 2,
        _ => return None,
    })
}

/// Parses a MEDIT `.mesh` file holding 4-node tetrahedra.
pub fn parse_medit(text: &str) -> Result<TetMesh3d, IoError> {
    let mut tk = Tokens::new(text);
    let mut dim = 3usize;
    let mut verts: Vec<Point3<f64>> = Vec::new();
    let mut tets: Vec<[usize; 4]> = Vec::new();
    let mut seen_header = false;
    while let Some(key) = tk.next() {
        match key {
            "MeshVersionFormatted" => {
                let v: u32 = tk.parse("the format version")?;
                if !(1..=4).contains(&v) {
                    return Err(IoError::Unsupported {
                        format: FORMAT,
                        what: format!("MeshVersionFormatted {v}"),
                    });
                }
                seen_header = true;
            }
            "Dimension" => {
                dim = tk.parse("the dimension")?;
                if dim != 3 {
                    return Err(IoError::Unsupported {
                        format: FORMAT,
                        what: format!("Dimension {dim} (softgrasp reads 3D MEDIT meshes)"),
                    });
                }
            }
            "Vertices" => {
                let n = tk.count("Vertices", dim + 1)?;
                for _ in 0..n {
                    let x: f64 = tk.parse("a vertex x")?;
                    let y: f64 = tk.parse("a vertex y")?;
                    let z: f64 = tk.parse("a vertex z")?;
                    let _reference: i64 = tk.parse("a vertex reference")?;
                    verts.push(Point3::new(x, y, z));
                }
            }
            "Tetrahedra" => {
                let n = tk.count("Tetrahedra", 5)?;
                for _ in 0..n {
                    let mut t = [0usize; 4];
                    for v in &mut t {
                        let i: u64 = tk.parse("a tetrahedron vertex")?;
                        if i == 0 {
                            return Err(tk.err("vertex index 0 (MEDIT indices start at 1)".into()));
                        }
                        *v = usize::try_from(i - 1).unwrap_or(usize::MAX);
                    }
                    let _reference: i64 = tk.parse("a tetrahedron reference")?;
                    tets.push(t);
                }
            }
            "End" => break,
            other => match skipped_section(other, dim) {
                Some(per) => {
                    let n = tk.count(other, per)?;
                    for _ in 0..n * per {
                        tk.next();
                    }
                }
                None => {
                    return Err(IoError::Unsupported {
                        format: FORMAT,
                        what: format!("section {other:?}"),
                    });
                }
            },
        }
    }
    if !seen_header {
        return Err(tk.err("no MeshVersionFormatted: not a MEDIT mesh".into()));
    }
    if tets.is_empty() {
        return Err(IoError::Nothing {
            format: FORMAT,
            what: "no tetrahedra",
        });
    }
    Ok(TetMesh3d::from_raw(verts, tets)?)
}
