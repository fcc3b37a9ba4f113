//! `softgrasp bench finger-move` and `bench view`: what a workbench frame computes on the CPU.

#[cfg(feature = "gui")]
use serde::Serialize;
use softgrasp::bench::finger_move_bench;
use softgrasp::grasp::EngineKind;

/// Moves the moving finger over every boundary node of a lobed solid and times what one
/// workbench frame does on the CPU ([`softgrasp::bench::finger_move_bench`]).
pub(super) fn finger_move(vertices: usize, engine: EngineKind, json: bool) -> anyhow::Result<()> {
    if vertices < 100 {
        anyhow::bail!("give at least 100 vertices");
    }
    let mesh = std::sync::Arc::new(if vertices == 3_111 {
        softgrasp::mesh::reference::lobed_solid()
    } else {
        softgrasp::mesh::reference::lobed_solid_with_vertices(vertices)
    });
    let r = finger_move_bench(mesh, engine, 0.1, 0.5, 1.0)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        outln!(
            "{} vertices, {} finger moves ({:?} engine, fields: {}): state update {:.0} µs mean / {:.0} µs median / {:.0} µs worst; with the plate and edge arrays {:.0} µs mean / {:.0} µs median / {:.0} µs worst (60 Hz frame: {:.0} µs); set-up {:.3} s, field columns {:.3} s",
            r.nodes,
            r.moves,
            r.engine,
            r.field_path,
            r.solve_mean_us,
            r.solve_median_us,
            r.solve_max_us,
            r.frame_mean_us,
            r.frame_median_us,
            r.frame_max_us,
            r.budget_us,
            r.setup_s,
            r.interior_s
        );
    }
    Ok(())
}

#[cfg(feature = "gui")]
#[derive(Debug, Serialize)]
struct ViewReport {
    tets: usize,
    nodes: usize,
    surface_triangles: usize,
    frames: usize,
    /// Mean and worst CPU time of one redraw (µs).
    redraw_mean_us: f64,
    redraw_max_us: f64,
    /// Mean and worst CPU time of one redraw while the clipping plane moves (µs).
    clipped_redraw_mean_us: f64,
    clipped_redraw_max_us: f64,
    /// The budget per frame (µs).
    budget_us: f64,
    /// The gravity solve that gives the field (assembly, factorization, solve; ms).
    solve_ms: f64,
}

/// Times the redraw of a sagging Kuhn cube of `cells`³ cells as the exaggeration slider
/// moves: what the workbench does on the CPU in a frame where the drawn shape changes.
#[cfg(feature = "gui")]
pub(super) fn view_bench(cells: usize, frames: usize, json: bool) -> anyhow::Result<()> {
    use softgrasp::app::solid_bench::SolidBench;
    use softgrasp::app::solid_view;
    use softgrasp::mesh::SolidShape;
    use softgrasp::scene::{ColorMode, ObjectSource, SolidScene};
    use std::time::Instant;
    anyhow::ensure!((2..=60).contains(&cells), "--cells must be in 2..=60");
    anyhow::ensure!(frames >= 1, "--frames must be at least 1");
    let side = 0.1;
    let mesh = SolidShape::Box { extent: [side; 3] }.mesh(side / cells as f64)?;
    let scene = SolidScene::foam(ObjectSource::Builtin("bench cube".into()));
    let t0 = Instant::now();
    let mut solid = SolidBench::new(mesh, &scene, "bench".into()).map_err(anyhow::Error::msg)?;
    while solid.sag.is_none() {
        solid.poll().map_err(anyhow::Error::msg)?;
        std::thread::sleep(std::time::Duration::from_millis(2));
        anyhow::ensure!(t0.elapsed().as_secs() < 600, "the gravity solve did not finish");
    }
    let solve_ms = solid.sag.as_ref().map_or(0.0, |r| 1e3 * r.seconds);
    let mut times = Vec::with_capacity(frames);
    for f in 0..frames {
        let x = 1.0 + 999.0 * f as f64 / frames.max(2) as f64;
        let t = Instant::now();
        let drawn = solid_view::drawn_solid(&solid, None, ColorMode::Displacement, x);
        std::hint::black_box(drawn);
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    // The clipping plane's slider moving through the solid, the inside coloured by the
    // strain-energy density: the kept tetrahedra, their boundary and its edges every frame.
    let mut clipped = Vec::with_capacity(frames);
    for f in 0..frames {
        let clip = softgrasp::scene::ClipPlane {
            normal: [0.0, -1.0, 0.0],
            position: 0.2 + 0.6 * f as f64 / frames.max(2) as f64,
        };
        let t = Instant::now();
        let drawn = solid_view::drawn_solid(&solid, Some(&clip), ColorMode::StrainEnergy, 100.0);
        std::hint::black_box(drawn);
        clipped.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let r = ViewReport {
        tets: solid.mesh.num_tets(),
        nodes: solid.mesh.num_vertices(),
        surface_triangles: solid.mesh.surface_triangles().len(),
        frames,
        redraw_mean_us: times.iter().sum::<f64>() / frames as f64,
        redraw_max_us: times.iter().copied().fold(0.0, f64::max),
        clipped_redraw_mean_us: clipped.iter().sum::<f64>() / frames as f64,
        clipped_redraw_max_us: clipped.iter().copied().fold(0.0, f64::max),
        budget_us: 2000.0,
        solve_ms,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        outln!(
            "{} tets, {} nodes, {} surface triangles: redraw {:.0} µs mean / {:.0} µs worst over {} frames, with a moving clipping plane {:.0} µs / {:.0} µs (budget {:.0} µs); gravity solve {:.0} ms",
            r.tets,
            r.nodes,
            r.surface_triangles,
            r.redraw_mean_us,
            r.redraw_max_us,
            r.frames,
            r.clipped_redraw_mean_us,
            r.clipped_redraw_max_us,
            r.budget_us,
            r.solve_ms
        );
    }
    Ok(())
}
