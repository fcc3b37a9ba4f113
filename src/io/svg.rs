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

/// Largest coordinate (in SVG user units, after transforms) an outline may reach: far beyond
/// any drawing, far below where squares and flattening overflow.
pub const MAX_SVG_COORDINATE: f64 = 1e12;

/// Most points the flattened outline may have (beyond it the drawing is refused, not meshed).
pub const MAX_SVG_POINTS: usize = 1_000_000;

fn finite(v: f64, what: &str) -> Result<f64, IoError> {
    if v.is_finite() && v.abs() <= MAX_SVG_COORDINATE {
        Ok(v)
    } else {
        Err(parse_err(format!(
            "{what} = {v} is not a finite number of at most {MAX_SVG_COORDINATE:e} in magnitude"
        )))
    }
}

/// Every point of a path is finite and within [`MAX_SVG_COORDINATE`].
fn check_path(p: &BezPath) -> Result<(), IoError> {
    for el in p.elements() {
        let pts: &[kurbo::Point] = match el {
            PathEl::MoveTo(a) | PathEl::LineTo(a) => std::slice::from_ref(a),
            PathEl::QuadTo(a, b) => &[*a, *b],
            PathEl::CurveTo(a, b, c) => &[*a, *b, *c],
            PathEl::ClosePath => &[],
        };
        for q in pts {
            finite(q.x, "a path coordinate (after transforms)")?;
            finite(q.y, "a path coordinate (after transforms)")?;
        }
    }
    Ok(())
}

fn numbers(s: &str) -> Result<Vec<f64>, IoError> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| parse_err(format!("cannot read a number from {t:?}")))
                .and_then(|v| finite(v, "a number"))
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
        let close = rest[open..]
            .find(')')
            .map(|c| open + c)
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
                .and_then(|x| finite(x, name))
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
    // Shapes become Bézier paths to a tolerance relative to their size (an absolute one makes
    // the number of segments grow without bound with the radius).
    let rel = |size: f64| (1e-6 * size.abs()).max(1e-9);
    let path = match tag {
        "path" => {
            let d = node.attribute("d").unwrap_or("");
            let p = BezPath::from_svg(d).map_err(|e| parse_err(format!("path data: {e}")))?;
            // kurbo's segment iterators panic on a path that does not start with a moveto.
            match p.elements().first() {
                None => None,
                Some(PathEl::MoveTo(_)) => {
                    check_path(&p)?;
                    Some(p)
                }
                Some(_) => {
                    return Err(parse_err(format!(
                        "path data {d:?} does not start with a moveto (M)"
                    )));
                }
            }
        }
        "polygon" | "polyline" => {
            let v = numbers(node.attribute("points").unwrap_or(""))?;
            if v.len() % 2 != 0 {
                return Err(parse_err(format!(
                    "{tag} points has an odd number of coordinates"
                )));
            }
            if v.is_empty() {
                // No points: nothing is drawn (an empty path would start with a closepath).
                return Ok(());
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
            Some(kurbo::Rect::new(x, y, x + w, y + h).to_path(rel(w.abs().max(h.abs()))))
        }
        "circle" => {
            let r = attr_f(&node, "r")?;
            Some(kurbo::Circle::new((attr_f(&node, "cx")?, attr_f(&node, "cy")?), r).to_path(rel(r)))
        }
        "ellipse" => {
            let (rx, ry) = (attr_f(&node, "rx")?, attr_f(&node, "ry")?);
            Some(
                kurbo::Ellipse::new((attr_f(&node, "cx")?, attr_f(&node, "cy")?), (rx, ry), 0.0)
                    .to_path(rel(rx.abs().max(ry.abs()))),
            )
        }
        _ => None,
    };
    if let Some(mut p) = path {
        p.apply_affine(t);
        check_path(&p)?;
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
    // Transforms and path data can reach any magnitude: refuse drawings beyond the bound
    // before flattening (whose work grows with the drawing's extent over the tolerance).
    for v in [bbox.x0, bbox.y0, bbox.x1, bbox.y1] {
        finite(v, "a coordinate of the drawing's bounding box (after transforms)")?;
    }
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
        let total = loops.iter().map(Vec::len).sum::<usize>();
        if total > MAX_SVG_POINTS {
            return Err(parse_err(format!(
                "the drawing flattens to more than {MAX_SVG_POINTS} points (at least {total})"
            )));
        }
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
        .unwrap_or(0);
    loops.swap(0, outer);
    Ok(Outline::new(loops)?)
}
