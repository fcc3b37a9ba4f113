//! Measured point sets and numeric tables as plain CSV: one record per line, fields separated
//! by commas, semicolons, tabs or spaces; `#` starts a comment; blank lines are skipped; the
//! first record may be a header (any field that is not a number makes it one).

use std::path::Path;

use nalgebra::{Point2, Point3};

use super::{IoError, read_text};

const POINTS: &str = "points CSV";

/// A numeric table read from CSV text.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The header's field names (trimmed), if the first record was one.
    pub header: Option<Vec<String>>,
    /// The data records: (1-based line number, values), every value finite.
    pub rows: Vec<(usize, Vec<f64>)>,
}

fn fields(line: &str) -> Vec<&str> {
    line.split(|c: char| c == ',' || c == ';' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .collect()
}

/// Parses CSV text into a numeric table (see the module docs). Every data record must have
/// the same number of fields; non-numeric or non-finite values outside the header are errors
/// naming their line. `format` names the file kind in error messages.
pub fn parse_table(text: &str, format: &'static str) -> Result<Table, IoError> {
    let mut header = None;
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let f = fields(line);
        let parsed: Vec<Option<f64>> = f.iter().map(|s| s.parse::<f64>().ok()).collect();
        if parsed.iter().any(Option::is_none) {
            if rows.is_empty() && header.is_none() {
                header = Some(f.iter().map(|s| s.to_string()).collect());
                continue;
            }
            let bad = f[parsed.iter().position(Option::is_none).expect("one failed")];
            return Err(IoError::Parse {
                format,
                line: i + 1,
                message: format!("cannot read a number from {bad:?}"),
            });
        }
        let values: Vec<f64> = parsed.into_iter().map(|v| v.expect("all parsed")).collect();
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(IoError::Parse {
                format,
                line: i + 1,
                message: format!("the value {v} is not finite"),
            });
        }
        if let Some((first_line, first)) = rows.first()
            && first.len() != values.len()
        {
            return Err(IoError::Parse {
                format,
                line: i + 1,
                message: format!(
                    "expected {} fields as on line {first_line}, got {}",
                    first.len(),
                    values.len()
                ),
            });
        }
        rows.push((i + 1, values));
    }
    Ok(Table { header, rows })
}

/// A measured point set: planar (x, y) or spatial (x, y, z), in file order.
#[derive(Debug, Clone, PartialEq)]
pub enum PointSet {
    /// Points with two coordinates per line.
    Planar(Vec<Point2<f64>>),
    /// Points with three coordinates per line.
    Spatial(Vec<Point3<f64>>),
}

impl PointSet {
    /// Number of points.
    pub fn len(&self) -> usize {
        match self {
            PointSet::Planar(p) => p.len(),
            PointSet::Spatial(p) => p.len(),
        }
    }

    /// Whether the set has no points (never, once parsed).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// 2 or 3.
    pub fn dimension(&self) -> usize {
        match self {
            PointSet::Planar(_) => 2,
            PointSet::Spatial(_) => 3,
        }
    }
}

/// Parses a point set: `x,y` or `x,y,z` per line (all lines alike), an optional header line
/// and `#` comments.
pub fn parse_points(text: &str) -> Result<PointSet, IoError> {
    let table = parse_table(text, POINTS)?;
    let Some((line, first)) = table.rows.first() else {
        return Err(IoError::Nothing {
            format: POINTS,
            what: "no points",
        });
    };
    match first.len() {
        2 => Ok(PointSet::Planar(
            table.rows.iter().map(|(_, v)| Point2::new(v[0], v[1])).collect(),
        )),
        3 => Ok(PointSet::Spatial(
            table
                .rows
                .iter()
                .map(|(_, v)| Point3::new(v[0], v[1], v[2]))
                .collect(),
        )),
        n => Err(IoError::Parse {
            format: POINTS,
            line: *line,
            message: format!("expected x,y or x,y,z, got {n} fields"),
        }),
    }
}

/// Reads a point set file (see [`parse_points`]).
pub fn read_points(path: &Path) -> Result<PointSet, IoError> {
    parse_points(&read_text(path)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_comments_and_separators() {
        let text = "# measured\nx, y\n1, 2\n\n3;4 # trailing\n5\t6\n";
        let PointSet::Planar(p) = parse_points(text).unwrap() else {
            panic!("planar expected")
        };
        assert_eq!(
            p,
            vec![
                Point2::new(1.0, 2.0),
                Point2::new(3.0, 4.0),
                Point2::new(5.0, 6.0)
            ]
        );
        let PointSet::Spatial(p) = parse_points("1 2 3\n4 5 6\n").unwrap() else {
            panic!("spatial expected")
        };
        assert_eq!(p[1], Point3::new(4.0, 5.0, 6.0));
    }

    #[test]
    fn bad_rows_name_their_line() {
        let e = parse_points("x,y\n1,2\n3,oops\n").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("oops"), "{e}");
        let e = parse_points("1,2\n3,4,5\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("expected 2 fields"), "{e}");
        let e = parse_points("1,2\nnan,4\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("not finite"), "{e}");
        let e = parse_points("1\n2\n").unwrap_err().to_string();
        assert!(e.contains("x,y or x,y,z"), "{e}");
        assert!(matches!(
            parse_points("# nothing\nx,y\n"),
            Err(IoError::Nothing { .. })
        ));
    }
}
