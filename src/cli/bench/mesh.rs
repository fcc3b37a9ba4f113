//! `softgrasp bench mesh`: the corpus surfaces meshed by softgrasp beside Gmsh's meshes of the
//! same surfaces at the same size (issue 29).

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use serde::Serialize;
use serde_json::Value;

use softgrasp::io::{AnyMeshSource, SolidOptions, SolidSource, place_solid, read_any};
use softgrasp::mesh::SurfaceMesher;

/// One object: ours beside Gmsh's.
#[derive(Debug, Default, Serialize)]
struct MeshRow {
    name: String,
    size_m: f64,
    mesher: String,
    /// Our mesh, or why not.
    vertices: Option<usize>,
    tets: Option<usize>,
    seconds: Option<f64>,
    /// (mesh volume − surface volume) / surface volume.
    volume_error: Option<f64>,
    min_dihedral_deg: Option<f64>,
    max_dihedral_deg: Option<f64>,
    error: Option<String>,
    gmsh_vertices: Option<u64>,
    gmsh_seconds: Option<f64>,
    vertices_over_gmsh: Option<f64>,
    seconds_over_gmsh: Option<f64>,
}

/// Meshes every surface of `dir/objects.json` (skipped ones included) with `mesher` at its
/// `size_m`, best time of `reps`, and reads Gmsh's figures from
/// `dir/gmsh_volume_reference.json`.
pub fn mesh_bench(
    dir: &Path,
    mesher: SurfaceMesher,
    only: &[String],
    reps: usize,
    json: bool,
) -> anyhow::Result<()> {
    let manifest = dir.join("objects.json");
    let entries: Vec<Value> = serde_json::from_str(
        &std::fs::read_to_string(&manifest).with_context(|| format!("cannot read {}", manifest.display()))?,
    )
    .with_context(|| format!("{} is not a list of objects", manifest.display()))?;
    let gmsh: Value = std::fs::read_to_string(dir.join("gmsh_volume_reference.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let mut rows = Vec::new();
    for e in &entries {
        let text = |k: &str| e.get(k).and_then(Value::as_str).unwrap_or_default().to_string();
        let name = text("name");
        if text("kind") != "surface" || (!only.is_empty() && !only.contains(&name)) {
            continue;
        }
        let size = e
            .get("size_m")
            .and_then(Value::as_f64)
            .with_context(|| format!("{name}: no size_m"))?;
        let options = SolidOptions {
            unit: text("unit").parse()?,
            up: text("up").parse()?,
            size: Some(size),
            mesher,
            ..SolidOptions::default()
        };
        let (source, volume) = match read_any(&dir.join(text("file")))? {
            AnyMeshSource::Solid(SolidSource::Surface(s)) => {
                let v = s.volume();
                (SolidSource::Surface(s), v)
            }
            AnyMeshSource::Solid(SolidSource::Soup { soup, refused }) => {
                let v = soup.volume();
                (SolidSource::Soup { soup, refused }, v)
            }
            _ => anyhow::bail!("{name}: not a surface"),
        };
        let surface_volume = volume * options.unit.metres().powi(3);
        let mut best: Option<(f64, softgrasp::mesh::TetMesh3d)> = None;
        let mut error = None;
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            match place_solid(source.clone(), &options, None) {
                Ok(p) => {
                    let s = t.elapsed().as_secs_f64();
                    if best.as_ref().is_none_or(|(b, _)| s < *b) {
                        best = Some((s, p.mesh));
                    }
                }
                Err(err) => {
                    error = Some(err.to_string());
                    break;
                }
            }
        }
        let g = &gmsh[&name];
        let gv = g.get("vertices").and_then(Value::as_u64);
        let gs = g.get("seconds").and_then(Value::as_f64);
        let mut row = MeshRow {
            name,
            size_m: size,
            mesher: mesher.name().to_string(),
            error,
            gmsh_vertices: gv,
            gmsh_seconds: gs,
            ..MeshRow::default()
        };
        if let Some((s, m)) = best {
            let q = m.quality();
            row.vertices = Some(m.num_vertices());
            row.tets = Some(m.num_tets());
            row.seconds = Some(s);
            row.volume_error = Some((m.volume() - surface_volume) / surface_volume);
            row.min_dihedral_deg = Some(q.min_dihedral_deg);
            row.max_dihedral_deg = Some(q.max_dihedral_deg);
            row.vertices_over_gmsh = gv.map(|g| m.num_vertices() as f64 / g as f64);
            row.seconds_over_gmsh = gs.map(|g| s / g);
        }
        if !json {
            print_row(&row);
        }
        rows.push(row);
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(())
}

fn print_row(r: &MeshRow) {
    let opt = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |v| format!("{v:.p$}"));
    match &r.error {
        Some(e) => println!("{:<20} {:>7.4} m  {}: {e}", r.name, r.size_m, r.mesher),
        None => println!(
            "{:<20} {:>7.4} m  {}: {:>6} vertices {:>7} tets {:>7} s  volume {:>+8.3}%  dihedral {:>5}°–{:>5}°  | Gmsh {:>6} vertices {:>7} s  | ×{} vertices ×{} time",
            r.name,
            r.size_m,
            r.mesher,
            r.vertices.unwrap_or(0),
            r.tets.unwrap_or(0),
            opt(r.seconds, 3),
            100.0 * r.volume_error.unwrap_or(f64::NAN),
            opt(r.min_dihedral_deg, 1),
            opt(r.max_dihedral_deg, 1),
            r.gmsh_vertices.map_or("-".into(), |v| v.to_string()),
            opt(r.gmsh_seconds, 3),
            opt(r.vertices_over_gmsh, 2),
            opt(r.seconds_over_gmsh, 2),
        ),
    }
}
