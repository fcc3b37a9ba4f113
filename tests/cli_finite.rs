//! Every number the command line prints is finite (issue 17): each subcommand's JSON on its
//! sample inputs is walked, and any `null` — what serde_json writes for NaN and infinities —
//! outside the documented optional keys fails the test, as does a non-finite number.

use std::path::PathBuf;
use std::process::Command;

/// Keys documented as optional (`null` when absent), the only places a null may appear.
const OPTIONAL: &[&str] = &["reason", "straight_failure_fraction", "failure"];

fn meshes(name: &str) -> String {
    format!("{}/meshes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-finite-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Paths of nulls outside [`OPTIONAL`] keys and of non-finite numbers.
fn bad_values(v: &serde_json::Value, path: &str, key: &str, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null if !OPTIONAL.contains(&key) => out.push(path.to_string()),
        serde_json::Value::Number(n) if !n.as_f64().is_some_and(f64::is_finite) => out.push(path.to_string()),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                bad_values(x, &format!("{path}[{i}]"), key, out);
            }
        }
        serde_json::Value::Object(o) => {
            for (k, x) in o {
                bad_values(x, &format!("{path}.{k}"), k, out);
            }
        }
        _ => {}
    }
}

fn run_json(name: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_softgrasp"))
        .args(args)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("UTF-8 output");
    let v: serde_json::Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: not JSON ({e}): {text}"));
    let mut bad = Vec::new();
    bad_values(&v, name, "", &mut bad);
    assert!(bad.is_empty(), "{name}: non-finite numbers (null) at {bad:?}");
    v
}

#[test]
fn every_number_in_every_subcommands_json_is_finite() {
    let dir = temp_dir();
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (ring, map, plan_png) = (path("ring.msh"), path("map.png"), path("plan.png"));
    let (p, q, outline) = (path("p.csv"), path("q.csv"), path("outline.csv"));
    std::fs::write(
        &q,
        "# measured\nx,y,z\n0,0,0\n1,0,0\n1,2,0\n-0.5,1.5,1\n0.3,-0.7,2\n",
    )
    .unwrap();
    std::fs::write(
        &p,
        "# measured\nx,y,z\n1,-2,0\n3,-2,0.1\n3,2,0\n0,1,2\n1.6,-3.4,4\n",
    )
    .unwrap();
    // A measured outline of the squeezed square (mm): the boundary, narrowed in x.
    let mut text = String::from("x_mm,y_mm\n");
    for k in 0..40 {
        let t = k as f64 / 10.0;
        let s = t.fract();
        let (x, y) = match t as usize {
            0 => (-50.0 + 100.0 * s, -50.0),
            1 => (50.0, -50.0 + 100.0 * s),
            2 => (50.0 - 100.0 * s, 50.0),
            _ => (-50.0, 50.0 - 100.0 * s),
        };
        text += &format!("{},{}\n", 0.98 * x, 1.01 * y);
    }
    std::fs::write(&outline, text).unwrap();
    let cube = meshes("foam_cube_tet4_1331.msh");
    let (square, lobed, sphere, jelly) = (
        meshes("square_tri3_751.msh"),
        meshes("lobed_tri3_3111.msh"),
        meshes("sphere_tet4_367.msh"),
        meshes("jelly_tet4_1085.msh"),
    );
    let jelly_material = ["--young", "3e3", "--poisson", "0.4", "--density", "960"];
    let runs: Vec<(&str, Vec<&str>)> = vec![
        ("info 2d", vec!["info", &square, "--json"]),
        ("info 3d", vec!["info", &sphere, "--json"]),
        (
            "mesh",
            vec![
                "mesh", "--shape", "ring", "--a", "0.05", "--b", "0.04", "--wall", "0.006", "--size",
                "0.003", "-o", &ring, "--json",
            ],
        ),
        (
            "squeeze",
            vec![
                "squeeze",
                &lobed,
                "--at",
                "0.06,0",
                "--at",
                "-0.04,0.0",
                "--rho",
                "0.1",
                "--mu",
                "0.5",
                "--json",
            ],
        ),
        (
            "squeeze-area",
            vec![
                "squeeze-area",
                &square,
                "--at",
                "0,-0.05",
                "--at",
                "0,0.05",
                "--radius",
                "0.02",
                "--depth",
                "0.01",
                "--mu",
                "0.3",
                "--json",
            ],
        ),
        (
            "grasp-map",
            vec![
                "grasp-map",
                &square,
                "--mu",
                "0.5",
                "--rho",
                "0.1",
                "-o",
                &map,
                "--json",
            ],
        ),
        (
            "bem-check",
            vec![
                "bem-check",
                &square,
                "--at",
                "0,-0.05",
                "--at",
                "0,0.05",
                "--rho",
                "0.05",
                "--json",
            ],
        ),
        ("plan ring", vec!["plan", "--json", "-o", &plan_png]),
        (
            "plan solid",
            vec!["plan", &square, "--at", "-0.05,0", "--at", "0.05,0", "--json"],
        ),
        (
            "gravity",
            [
                vec!["gravity", jelly.as_str()],
                jelly_material.to_vec(),
                vec!["--json"],
            ]
            .concat(),
        ),
        (
            "restore",
            [
                vec!["restore", jelly.as_str()],
                jelly_material.to_vec(),
                vec!["--flip", "--json"],
            ]
            .concat(),
        ),
        ("match", vec!["match", &p, &q, "--json"]),
        (
            "calibrate",
            vec![
                "calibrate",
                "--json",
                "--force",
                "1.2",
                "--h",
                "0.08",
                "--a",
                "0.06",
                "--b",
                "0.04",
                "--dh",
                "0.0008",
                "--da",
                "0.00018",
                "--db",
                "0.00012",
                "--force",
                "7",
                "--h",
                "0.1",
                "--a",
                "0.07",
                "--b",
                "0.05",
                "--dh",
                "0.002",
                "--da",
                "0.00042",
                "--db",
                "0.0003",
            ],
        ),
        (
            "fit-material",
            vec![
                "fit-material",
                &square,
                "--at",
                "-0.05,0",
                "--at",
                "0.05,0",
                "--rho",
                "0.1",
                "--measured",
                &outline,
                "--json",
            ],
        ),
        (
            "pickup",
            vec![
                "pickup",
                &cube,
                "--at",
                "-0.025,0,0.02",
                "--at",
                "0.025,0,0.02",
                "--mu-finger",
                "0.8",
                "--radius",
                "0.01",
                "--mu-table",
                "0.5",
                "--young",
                "5e4",
                "--poisson",
                "0.3",
                "--density",
                "30",
                "--step",
                "5e-4",
                "--json",
            ],
        ),
        ("bench fuzz", vec!["bench", "fuzz", "--cases", "20", "--json"]),
    ];
    for (name, args) in &runs {
        run_json(name, args);
    }
}
