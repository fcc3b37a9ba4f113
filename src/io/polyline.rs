//! Plain polyline outline files: one point `x y` (or `x,y`) per line, a blank line between
//! loops, `#` starts a comment. The first loop is the outer boundary, the others are holes;
//! loops are closed implicitly (a repeated first point is allowed).

use nalgebra::Point2;

use super::IoError;
use crate::mesh::Outline;

const FORMAT: &str = "polyline";

/// Parses a polyline outline file.
pub fn parse_polyline(text: &str) -> Result<Outline, IoError> {
    let mut loops: Vec<Vec<Point2<f64>>> = vec![Vec::new()];
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            if !raw.trim_start().starts_with('#') && !loops.last().is_some_and(|l| l.is_empty()) {
                loops.push(Vec::new());
            }
            continue;
        }
        let nums: Vec<&str> = line
            .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect();
        let parse = |s: &str| {
            s.parse::<f64>().map_err(|_| IoError::Parse {
                format: FORMAT,
                line: i + 1,
                message: format!("cannot read a coordinate from {s:?}"),
            })
        };
        if nums.len() != 2 {
            return Err(IoError::Parse {
                format: FORMAT,
                line: i + 1,
                message: format!("expected two coordinates `x y`, got {line:?}"),
            });
        }
        loops
            .last_mut()
            .expect("at least one loop")
            .push(Point2::new(parse(nums[0])?, parse(nums[1])?));
    }
    loops.retain(|l| !l.is_empty());
    if loops.is_empty() {
        return Err(IoError::Nothing {
            format: FORMAT,
            what: "no points",
        });
    }
    Ok(Outline::new(loops)?)
}
