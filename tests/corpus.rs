//! Real objects written by tools no one here wrote (`tests/data/objects`, made by its
//! `make_objects.py`: CAD parts shipped with Gmsh, surfaces shipped in PyPI packages, everyday
//! objects built with Gmsh's OpenCASCADE kernel), each run through the command line as a user
//! would: `mesh` → `info` → `gravity` → `restore` → `pickup` at two opposite surface points.
//! Each must be meshed (or read), rest upright on z = 0 on its resting facet, be held by the
//! default support, sag as scikit-fem computes on the same mesh (`skfem_reference.json`, made
//! by `skfem_sag.py`), restore or say why not, and end its pick-up in a report.

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::{Matrix3, Point3, Vector3};
use serde::Deserialize;
use serde_json::Value;

#[derive(Debug, Deserialize)]
struct Material {
    young: f64,
    poisson: f64,
    density: f64,
}

#[derive(Debug, Deserialize)]
struct PickupSpec {
    radius: f64,
    mu_finger: f64,
    mu_table: f64,
    step: f64,
    max_depth: f64,
    lift: f64,
}

#[derive(Debug, Deserialize)]
struct Entry {
    name: String,
    file: String,
    unit: String,
    up: String,
    kind: String,
    size_m: Option<f64>,
    material: Material,
    pickup: PickupSpec,
    /// Why the object is not run yet (a surface the uniform mesher cannot resolve).
    #[serde(default)]
    skip: Option<String>,
}

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/objects")
}

fn entries() -> Vec<Entry> {
    let text = std::fs::read_to_string(dir().join("objects.json")).expect("the manifest");
    serde_json::from_str(&text).expect("a valid manifest")
}

/// Runs softgrasp; returns its exit status, its JSON output and its stderr.
fn run(args: &[String]) -> (bool, Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_softgrasp"))
        .args(args)
        .output()
        .expect("softgrasp runs");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let json = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (out.status.success(), json, err)
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// The flags that describe how to read the file.
fn read_flags(e: &Entry) -> Vec<String> {
    let mut a = vec!["--unit".into(), e.unit.clone(), "--up".into(), e.up.clone()];
    if let Some(s) = e.size_m {
        let unit: softgrasp::mesh::placement::Unit = e.unit.parse().expect("a unit");
        a.push("--size".into());
        a.push(format!("{}", s / unit.metres()));
    }
    a
}

fn material_flags(e: &Entry) -> Vec<String> {
    vec![
        "--young".into(),
        e.material.young.to_string(),
        "--poisson".into(),
        e.material.poisson.to_string(),
        "--density".into(),
        e.material.density.to_string(),
    ]
}

/// x_file = Rᵀ (x_table − t) / s, from a report's `placement`.
fn to_file(placement: &Value, p: &Point3<f64>) -> Point3<f64> {
    let r = Matrix3::from_fn(|i, j| num(&placement["rotation"][i][j]));
    let t = Vector3::from_fn(|i, _| num(&placement["translation"][i]));
    let s = num(&placement["scale"]);
    Point3::from(r.transpose() * (p.coords - t) / s)
}

/// One object through the five commands; the README row or the reasons it failed.
fn one(e: &Entry, out: &Path, reference: &Value) -> Result<String, String> {
    let file = dir().join(&e.file).to_string_lossy().to_string();
    let msh = out.join(format!("{}.msh", e.name)).to_string_lossy().to_string();
    let mut fail = Vec::new();
    // mesh: the solid set down on its resting facet, written in metres.
    let mut args: Vec<String> = vec!["mesh".into(), file.clone()];
    args.extend(read_flags(e));
    args.extend(["-o".into(), msh.clone(), "--json".into()]);
    let (ok, meshed, err) = run(&args);
    if !ok {
        return Err(format!("mesh failed: {err}"));
    }
    let nodes = meshed["nodes"].as_u64().unwrap_or(0);
    let support = meshed["placement"]["resting_facet"]["support_count"]
        .as_u64()
        .unwrap_or(0);
    if support < 3 {
        fail.push(format!("{support} support nodes"));
    }
    let mesh = match softgrasp::io::read_any(Path::new(&msh)) {
        Ok(softgrasp::io::AnyMeshSource::Solid(softgrasp::io::SolidSource::Tets(m))) => m,
        other => {
            return Err(format!(
                "the written mesh does not read back as tetrahedra: {other:?}"
            ));
        }
    };
    let (lo, hi) = mesh.bounding_box();
    let diag = (hi - lo).norm();
    if lo.z.abs() > 1e-9 * diag {
        fail.push(format!("lowest z {:.3e} m, not on the table", lo.z));
    }
    // info on the user's file: the same object and support.
    let mut args: Vec<String> = vec!["info".into(), file.clone()];
    args.extend(read_flags(e));
    args.push("--json".into());
    let (ok, info, err) = run(&args);
    if !ok {
        fail.push(format!("info failed: {err}"));
    } else {
        if info["nodes"].as_u64() != Some(nodes) {
            fail.push(format!("info gives {} nodes, mesh {nodes}", info["nodes"]));
        }
        if info["placement"]["resting_facet"]["support_count"].as_u64() != Some(support) {
            fail.push("info gives another support".into());
        }
    }
    // gravity on the written mesh: it rests as it is, on the same support.
    let mut args: Vec<String> = vec!["gravity".into(), msh.clone()];
    args.extend(material_flags(e));
    args.push("--json".into());
    let (ok, sag, err) = run(&args);
    let mut max_sag = f64::NAN;
    if !ok {
        fail.push(format!("gravity failed: {err}"));
    } else {
        max_sag = num(&sag["max_displacement"]);
        if sag["placement"]["changed"] != Value::Bool(false) {
            fail.push("the written mesh was moved again".into());
        }
        if sag["fixed"].as_array().map(|a| a.len() as u64) != Some(support) {
            fail.push(format!("{} fixed nodes, {support} support nodes", sag["fixed"]));
        }
        if !(max_sag.is_finite() && max_sag > 0.0) {
            fail.push(format!("max sag {max_sag}"));
        }
        match reference.get(&e.name) {
            Some(r) => {
                let want = num(&r["max_displacement"]);
                if r["nodes"].as_u64() != Some(nodes) {
                    fail.push(format!(
                        "the reference was made on a mesh of {} nodes",
                        r["nodes"]
                    ));
                } else if (max_sag - want).abs() > 1e-6 * want {
                    fail.push(format!("max sag {max_sag:e} m, scikit-fem {want:e} m"));
                }
                // Sampled nodes: every component to 1e-6 of the largest displacement.
                for s in r["samples"].as_array().into_iter().flatten() {
                    let k = s["node"].as_u64().unwrap_or(0) as usize;
                    for c in 0..3 {
                        let ours = num(&sag["displacement"][k][c]);
                        let theirs = num(&s["displacement"][c]);
                        if (ours - theirs).abs().is_nan() || (ours - theirs).abs() > 1e-6 * want {
                            fail.push(format!(
                                "node {k} component {c}: {ours:e} vs scikit-fem {theirs:e}"
                            ));
                        }
                    }
                }
            }
            None => fail.push("no scikit-fem reference".into()),
        }
    }
    // restore: converges or says why not.
    let mut args: Vec<String> = vec!["restore".into(), msh.clone()];
    args.extend(material_flags(e));
    args.push("--json".into());
    let (ok, res, err) = run(&args);
    let restored = if !ok {
        fail.push(format!("restore failed: {err}"));
        String::new()
    } else if res["converged"] == Value::Bool(true) {
        format!("{} iterations", res["iterations"])
    } else {
        let reason = res["reason"].as_str().unwrap_or("").to_string();
        if reason.is_empty() {
            fail.push("a restoration that did not converge gave no reason".into());
        }
        reason
    };
    // pickup at two opposite surface points, given in the file's own frame and unit.
    let p = &e.pickup;
    let verdict = match softgrasp::pickup::opposite_points(&mesh, p.radius) {
        None => {
            fail.push("no opposite surface points".into());
            String::new()
        }
        Some(points) => {
            let at = points.map(|q| to_file(&meshed["placement"], &q));
            let mut args: Vec<String> = vec!["pickup".into(), file.clone()];
            args.extend(read_flags(e));
            args.extend(material_flags(e));
            for q in at {
                args.push("--at".into());
                args.push(format!("{},{},{}", q.x, q.y, q.z));
            }
            for (flag, value) in [
                ("--radius", p.radius),
                ("--mu-finger", p.mu_finger),
                ("--mu-table", p.mu_table),
                ("--step", p.step),
                ("--max-depth", p.max_depth),
                ("--lift", p.lift),
            ] {
                args.push(flag.into());
                args.push(value.to_string());
            }
            args.push("--json".into());
            eprintln!("  softgrasp {}", args.join(" "));
            let start = std::time::Instant::now();
            let (ok, r, err) = run(&args);
            let secs = start.elapsed().as_secs_f64();
            if r.is_null() {
                fail.push(format!("pickup gave no report: {err}"));
                String::new()
            } else {
                if r["unsolved"] == Value::Bool(true) || !ok {
                    fail.push(format!("pickup: a state could not be solved: {}", r["reason"]));
                }
                for (i, f) in r["fingers"].as_array().into_iter().flatten().enumerate() {
                    let d = num(&f["surface_distance"]);
                    if d.is_nan() || d >= 1e-9 * diag {
                        fail.push(format!("finger {} is {d:e} m from the surface", i + 1));
                    }
                }
                let reason = r["reason"].as_str().unwrap_or("");
                format!(
                    "{} ({} states, {:.1} s){}",
                    if r["success"] == Value::Bool(true) {
                        "lifted"
                    } else {
                        "not lifted"
                    },
                    r["states"],
                    secs,
                    if reason.is_empty() {
                        String::new()
                    } else {
                        format!(": {reason}")
                    }
                )
            }
        }
    };
    let row = format!(
        "| {} | {} | {support} | {:.3e} | {restored} | {verdict} |",
        e.name, nodes, max_sag
    );
    if fail.is_empty() {
        Ok(row)
    } else {
        Err(format!("{row}\n    {}", fail.join("\n    ")))
    }
}

#[test]
fn every_real_object_meshes_rests_sags_restores_and_is_picked_up_with_a_report() {
    let out = std::env::temp_dir().join(format!("softgrasp-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let reference: Value = std::fs::read_to_string(dir().join("skfem_reference.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let all = entries();
    assert!(all.len() >= 12, "the corpus has {} objects", all.len());
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    // SOFTGRASP_CORPUS=cup,ball runs only those objects.
    let only: Option<Vec<String>> = std::env::var("SOFTGRASP_CORPUS")
        .ok()
        .map(|s| s.split(',').map(str::to_string).collect());
    let mut skipped = Vec::new();
    for e in &all {
        assert!(e.kind == "surface" || e.kind == "tets");
        if only.as_ref().is_some_and(|o| !o.contains(&e.name)) {
            continue;
        }
        if let Some(why) = &e.skip {
            skipped.push(format!("{}: {why}", e.name));
            continue;
        }
        let start = std::time::Instant::now();
        let r = one(e, &out, &reference);
        eprintln!(
            "{} ({:.1} s): {}",
            e.name,
            start.elapsed().as_secs_f64(),
            match &r {
                Ok(row) => row.clone(),
                Err(why) => format!("FAILED {why}"),
            }
        );
        match r {
            Ok(row) => rows.push(row),
            Err(why) => failures.push(why),
        }
    }
    for s in &skipped {
        println!("skipped {s}");
    }
    if only.is_none() {
        assert!(
            rows.len() + failures.len() >= 12,
            "fewer than 12 objects were run"
        );
    }
    println!("| object | vertices | support nodes | max sag (m) | restoration | pick-up |");
    println!("|---|---:|---:|---:|---|---|");
    for r in &rows {
        println!("{r}");
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        failures.is_empty(),
        "{} objects failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
