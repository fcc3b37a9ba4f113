//! `softgrasp bench pickup`: the pick-up on the built-in solids and the corpus.

use indicatif::ProgressBar;
use serde::Serialize;

#[derive(Debug, Serialize)]
struct PickupBenchRow {
    object: String,
    vertices: usize,
    success: bool,
    reason: String,
    /// The whole pick-up: K assembled and factorised once, candidate compliance, rest,
    /// squeeze with the liftability test, lift.
    seconds: f64,
    states: usize,
    events: usize,
    /// Factorizations of K (one: every step reuses it and the candidate compliance).
    stiffness_factorizations: usize,
    /// Contact solves, Newton iterations and dense LU factorizations of Newton matrices.
    contact_solves: usize,
    newton_iterations: usize,
    newton_factorizations: usize,
    /// BiCGSTAB iterations (the Newton steps solved with a stale LU as preconditioner).
    krylov_iterations: usize,
}

/// One object of a corpus manifest, placed and meshed, with its pick-up.
struct CorpusCase {
    name: String,
    mesh: softgrasp::mesh::TetMesh3d,
    material: softgrasp::fem::SolidMaterial,
    params: softgrasp::pickup::PickupParams,
}

/// The pick-ups of a corpus directory's `objects.json` (entries with `skip` left out): each
/// object read in its unit and up axis, set down on its resting facet (meshed at its `size_m`),
/// the fingers at [`softgrasp::pickup::opposite_points`], the manifest's tips and friction.
fn corpus_cases(dir: &std::path::Path) -> anyhow::Result<Vec<CorpusCase>> {
    use anyhow::Context;
    use softgrasp::fem::SolidMaterial;
    use softgrasp::io::SolidOptions;
    use softgrasp::pickup::PickupParams;
    let manifest = dir.join("objects.json");
    let text =
        std::fs::read_to_string(&manifest).with_context(|| format!("cannot read {}", manifest.display()))?;
    let entries: Vec<serde_json::Value> = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a list of objects", manifest.display()))?;
    let mut out = Vec::new();
    for e in entries.iter().filter(|e| e.get("skip").is_none()) {
        let field = |k: &str| {
            e.get(k)
                .with_context(|| format!("{}: an object without `{k}`", manifest.display()))
        };
        let num = |v: &serde_json::Value, k: &str| {
            v.get(k)
                .and_then(serde_json::Value::as_f64)
                .with_context(|| format!("{}: `{k}` is not a number", manifest.display()))
        };
        let text_of = |k: &str| -> anyhow::Result<String> {
            field(k)?
                .as_str()
                .map(str::to_string)
                .with_context(|| format!("{}: `{k}` is not a string", manifest.display()))
        };
        let name = text_of("name")?;
        let options = SolidOptions {
            unit: text_of("unit")?.parse()?,
            up: text_of("up")?.parse()?,
            size: e.get("size_m").and_then(serde_json::Value::as_f64),
            ..SolidOptions::default()
        };
        let solid = softgrasp::io::load_solid(&dir.join(text_of("file")?), &options, None)
            .with_context(|| format!("cannot load the corpus object {name}"))?;
        let m = field("material")?;
        let material = SolidMaterial::new(num(m, "young")?, num(m, "poisson")?, num(m, "density")?)?;
        let k = field("pickup")?;
        let radius = num(k, "radius")?;
        let at = softgrasp::pickup::opposite_points(&solid.mesh, radius)
            .with_context(|| format!("{name}: no two opposite surface points"))?;
        let mut params = PickupParams::new(at, radius);
        params.mu_finger = num(k, "mu_finger")?;
        params.mu_table = num(k, "mu_table")?;
        params.step = num(k, "step")?;
        params.max_depth = num(k, "max_depth")?;
        params.lift = num(k, "lift")?;
        out.push(CorpusCase {
            name,
            mesh: solid.mesh,
            material,
            params,
        });
    }
    Ok(out)
}

pub(super) fn pickup_bench(large: usize, corpus: Option<&std::path::Path>, json: bool) -> anyhow::Result<()> {
    use nalgebra::Point3;
    use softgrasp::fem::SolidMaterial;
    use softgrasp::mesh::{SolidShape, TetMesh3d};
    use softgrasp::pickup::contact3d::{FACTORIZATIONS, ITERATIONS, KRYLOV, SOLVES};
    use softgrasp::pickup::{PickupParams, pickup};
    use std::sync::atomic::Ordering::Relaxed;
    let run = |object: &str, mesh: &TetMesh3d, material: &SolidMaterial, p: &PickupParams| {
        for c in [&SOLVES, &FACTORIZATIONS, &ITERATIONS, &KRYLOV] {
            c.store(0, Relaxed);
        }
        let t = std::time::Instant::now();
        let r = pickup(mesh, material, p, None)?;
        let seconds = t.elapsed().as_secs_f64();
        anyhow::Ok(PickupBenchRow {
            object: object.into(),
            vertices: mesh.num_vertices(),
            success: r.success,
            reason: r.reason.clone(),
            seconds,
            states: r.states.len(),
            events: r.events.len(),
            stiffness_factorizations: 1,
            contact_solves: SOLVES.load(Relaxed),
            newton_iterations: ITERATIONS.load(Relaxed),
            newton_factorizations: FACTORIZATIONS.load(Relaxed),
            krylov_iterations: KRYLOV.load(Relaxed),
        })
    };
    let spinner = ProgressBar::new_spinner();
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner.set_message("jelly");
    // The jelly case of the README: fingers low on the frustum, R = 11 mm, μ_F = 1.
    let jelly = SolidShape::Frustum {
        bottom_radius: 0.031,
        top_radius: 0.025,
        height: 0.031,
    }
    .mesh(0.0055)?;
    let x = 0.031 - 0.006 * 0.011 / 0.031 - 0.0002;
    let mut p = PickupParams::new([Point3::new(-x, 0.0, 0.011), Point3::new(x, 0.0, 0.011)], 0.011);
    p.mu_finger = 1.0;
    p.mu_table = 0.5;
    p.step = 5e-4;
    p.max_depth = 0.015;
    p.lift = 0.025;
    let mut rows = vec![run("jelly", &jelly, &SolidMaterial::jelly(), &p)?];
    if large > 0 {
        spinner.set_message(format!("sphere of ~{large} vertices"));
        // 7,815 vertices at 5.48 mm; the count grows as size⁻³.
        let size = 0.00548 * (7815.0 / large as f64).cbrt();
        let sphere = SolidShape::Sphere { radius: 0.05 }.mesh(size)?;
        // The README's sphere case: R = 20 mm fingertips on the equator.
        let mut p = PickupParams::new(
            [Point3::new(-0.05, 0.0, 0.05), Point3::new(0.05, 0.0, 0.05)],
            0.02,
        );
        p.step = 5e-4;
        p.lift = 0.01;
        rows.push(run("sphere", &sphere, &SolidMaterial::sphere(), &p)?);
    }
    if let Some(dir) = corpus {
        for c in corpus_cases(dir)? {
            spinner.set_message(c.name.clone());
            rows.push(run(&c.name, &c.mesh, &c.material, &c.params)?);
        }
    }
    spinner.finish_and_clear();
    if json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    for r in &rows {
        outln!(
            "{} ({} vertices): {} in {:.3} s; {} states, {} events; K factorised {}×, {} contact solves, {} Newton iterations, {} dense LUs, {} Krylov iterations{}",
            r.object,
            r.vertices,
            if r.success { "lifted" } else { "not lifted" },
            r.seconds,
            r.states,
            r.events,
            r.stiffness_factorizations,
            r.contact_solves,
            r.newton_iterations,
            r.newton_factorizations,
            r.krylov_iterations,
            if r.reason.is_empty() {
                String::new()
            } else {
                format!(" ({})", r.reason)
            }
        );
    }
    Ok(())
}
