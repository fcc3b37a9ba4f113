//! SVG outlines: `path`, `polygon`, `polyline`, `rect`, `circle` and `ellipse` elements (with
//! `transform` attributes on them and their groups) are flattened into closed loops; the
//! largest loop is the outer boundary and the loops inside it are holes.

use kurbo::{Affine, BezPath, PathEl, Shape as _};
use nalgebra::Point2;

use super::IoError;
use crate::mesh::Outline;
use crate::mesh::geometry::polygon_signed_area;

const FORMAT: &str = "SVG";

/// How SVG user units become metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvgOptions {
    /// Metres per SVG user unit (default 0.001: one unit is a millimetre).
    pub scale: f64,
    /// Flattening tolerance as a fraction of the drawing's diagonal (default 2×10⁻⁴).
    pub relative_tolerance: f64,
}

impl Default for SvgOptions {
    fn default() -> Self {
        Self {
            scale: 1e-3,
            relative_tolerance: 2e-4,
        }
    }
}

fn parse_err(message: String) -> IoError {
    IoError::Parse {
        format: FORMAT,
        line: 0,
        message,
    }
}

fn numbers(s: &str) -> Result<Vec<f64>, IoError> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| parse_err(format!("cannot read a number from {t:?}")))
        })
        .collect()
}

/// Parses an SVG `transform` attribute.
fn parse_transform(s: &str) -> Result<Affine, IoError> {
    let mut a = Affine::IDENTITY;
    let mut rest = s.trim();
    while !rest.is_empty() {
        let open = rest
            .find('(')
            .ok_or_else(|| parse_err(format!("malformed transform {s:?}")))?;
        let close = rest
            .find(')')
            .ok_or_else(|| parse_err(format!("malformed transform {s:?}")))?;
        let name = rest[..open].trim().trim_start_matches(',').trim();
        let v = numbers(&rest[open + 1..close])?;
        let t = match (name, v.len()) {
            ("matrix", 6) => Affine::new([v[0], v[1], v[2], v[3], v[4], v[5]]),
            ("translate", 1) => Affine::translate((v[0], 0.0)),
            ("translate", 2) => Affine::translate((v[0], v[1])),
            ("scale", 1) => Affine::scale(v[0]),
            ("scale", 2) => Affine::scale_non_uniform(v[0], v[1]),
            ("rotate", 1) => Affine::rotate(v[0].to_radians()),
            ("rotate", 3) => Affine::rotate_about(v[0].to_radians(), (v[1], v[2])),
            ("skewX", 1) => Affine::new([1.0, 0.0, v[0].to_radians().tan(), 1.0, 0.0, 0.0]),
            ("skewY", 1) => Affine::new([1.0, v[0].to_radians().tan(), 0.0, 1.0, 0.0, 0.0]),
            _ => {
                return Err(parse_err(format!(
                    "unsupported transform {name}({})",
                    &rest[open + 1..close]
                )));
            }
        };
        a *= t;
        rest = rest[close + 1..].trim();
    }
    Ok(a)
}

fn attr_f(node: &roxmltree::Node<'_, '_>, name: &str) -> Result<f64, IoError> {
    match node.attribute(name) {
        None => Ok(0.0),
        Some(v) => {
            let t = v.trim().trim_end_matches("px").trim_end_matches("mm");
            t.parse::<f64>()
                .map_err(|_| parse_err(format!("attribute {name}={v:?} is not a number")))
        }
    }
}

fn collect(node: roxmltree::Node<'_, '_>, parent: Affine, out: &mut Vec<BezPath>) -> Result<(), IoError> {
    if !node.is_element() {
        return Ok(());
    }
    let tag = node.tag_name().name();
    if matches!(
        tag,
        "defs" | "clipPath" | "mask" | "symbol" | "metadata" | "title" | "desc" | "style"
    ) {
        return Ok(());
    }
    let mut t = parent;
    if let Some(tr) = node.attribute("transform") {
        t *= parse_transform(tr)?;
    }
    let tol = 1e-6;
    let path = match tag {
        "path" => {
            let d = node.attribute("d").unwrap_or("");
            Some(BezPath::from_svg(d).map_err(|e| parse_err(format!("path data: {e}")))?)
        }
        "polygon" | "polyline" => {
            let v = numbers(node.attribute("points").unwrap_or(""))?;
            if v.len() % 2 != 0 {
                return Err(parse_err(format!(
                    "{tag} points has an odd number of coordinates"
                )));
            }
            let mut p = BezPath::new();
            for (i, c) in v.chunks(2).enumerate() {
                if i == 0 {
                    p.move_to((c[0], c[1]));
                } else {
                    p.line_to((c[0], c[1]));
                }
            }
            p.close_path();
            Some(p)
        }
        "rect" => {
            let (x, y, w, h) = (
                attr_f(&node, "x")?,
                attr_f(&node, "y")?,
                attr_f(&node, "width")?,
                attr_f(&node, "height")?,
            );
            Some(kurbo::Rect::new(x, y, x + w, y + h).to_path(tol))
        }
        "circle" => Some(
            kurbo::Circle::new((attr_f(&node, "cx")?, attr_f(&node, "cy")?), attr_f(&node, "r")?)
                .to_path(tol),
        ),
        "ellipse" => Some(
            kurbo::Ellipse::new(
                (attr_f(&node, "cx")?, attr_f(&node, "cy")?),
                (attr_f(&node, "rx")?, attr_f(&node, "ry")?),
                0.0,
            )
            .to_path(tol),
        ),
        _ => None,
    };
    if let Some(mut p) = path {
        p.apply_affine(t);
        out.push(p);
    }
    for child in node.children() {
        collect(child, t, out)?;
    }
    Ok(())
}

/// Parses an SVG drawing into an outline (y is flipped so that SVG's downward y becomes up).
pub fn parse_svg(text: &str, opts: &SvgOptions) -> Result<Outline, IoError> {
    if !(opts.scale.is_finite() && opts.scale > 0.0) {
        return Err(parse_err(format!("SVG scale {} must be positive", opts.scale)));
    }
    let doc = roxmltree::Document::parse(text).map_err(|e| parse_err(format!("XML: {e}")))?;
    let mut paths = Vec::new();
    collect(doc.root_element(), Affine::IDENTITY, &mut paths)?;
    let mut bbox: Option<kurbo::Rect> = None;
    for p in &paths {
        let b = p.bounding_box();
        bbox = Some(bbox.map_or(b, |a| a.union(b)));
    }
    let Some(bbox) = bbox else {
        return Err(IoError::Nothing {
            format: FORMAT,
            what: "no shapes",
        });
    };
    let diag = (bbox.width().powi(2) + bbox.height().powi(2)).sqrt();
    let tol = (opts.relative_tolerance * diag).max(1e-12);
    let mut loops: Vec<Vec<Point2<f64>>> = Vec::new();
    for p in &paths {
        let mut cur: Vec<Point2<f64>> = Vec::new();
        let mut finish = |cur: &mut Vec<Point2<f64>>| {
            if cur.len() >= 3 {
                loops.push(std::mem::take(cur));
            } else {
                cur.clear();
            }
        };
        kurbo::flatten(p.elements().iter().copied(), tol, |el| match el {
            PathEl::MoveTo(q) => {
                finish(&mut cur);
                cur.push(Point2::new(q.x * opts.scale, -q.y * opts.scale));
            }
            PathEl::LineTo(q) => cur.push(Point2::new(q.x * opts.scale, -q.y * opts.scale)),
            PathEl::ClosePath => finish(&mut cur),
            _ => {}
        });
        finish(&mut cur);
    }
    if loops.is_empty() {
        return Err(IoError::Nothing {
            format: FORMAT,
            what: "no closed shape with area",
        });
    }
    // The largest loop is the outer boundary.
    let outer = (0..loops.len())
        .max_by(|&a, &b| {
            polygon_signed_area(&loops[a])
                .abs()
                .total_cmp(&polygon_signed_area(&loops[b]).abs())
        })
        .expect("non-empty");
    loops.swap(0, outer);
    Ok(Outline::new(loops)?)
}
