//! The command line, run as a user would: exact JSON keys, one-line errors, non-zero exits.

use std::process::Command;

fn softgrasp(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_softgrasp"))
        .args(args)
        .output()
        .expect("runs")
}

fn meshes(name: &str) -> String {
    format!("{}/meshes/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn info_json_has_the_documented_keys() {
    let out = softgrasp(&["info", &meshes("square_tri3_751.msh"), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "nodes",
        "triangles",
        "area",
        "min_angle_deg",
        "loops",
        "dimension",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["dimension"], 2);
    assert_eq!(v["nodes"], 751);
    assert!((v["area"].as_f64().unwrap() - 0.01).abs() < 1e-12);
    let l = &v["loops"][0];
    assert_eq!(l["ccw"], true);
    assert!(l["nodes"].as_u64().unwrap() > 0 && l["length"].as_f64().unwrap() > 0.39);
}

#[test]
fn mesh_generates_and_converts() {
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let msh = dir.join("ring.msh");
    let out = softgrasp(&[
        "mesh",
        "--shape",
        "ring",
        "--a",
        "0.05",
        "--b",
        "0.04",
        "--wall",
        "0.006",
        "--size",
        "0.003",
        "-o",
        msh.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["loops"].as_array().unwrap().len(), 2);
    assert_eq!(v["loops"][1]["ccw"], false);
    let vtk = dir.join("ring.vtk");
    let out = softgrasp(&["mesh", msh.to_str().unwrap(), "-o", vtk.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        std::fs::read_to_string(&vtk)
            .unwrap()
            .starts_with("# vtk DataFile")
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_gets_a_one_line_error_and_a_non_zero_exit() {
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("broken.msh");
    std::fs::write(&broken, "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0\n2 0 0\n$EndNodes\n$Elements\n1 1 1 1\n2 1 2 1\n1 1 2 3\n$EndElements\n").unwrap();
    let bow = dir.join("bow.xy");
    std::fs::write(&bow, "0 0\n1 1\n1 0\n0 1\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["info".into(), broken.display().to_string()], "zero area"),
        (
            vec!["info".into(), bow.display().to_string()],
            "self-intersecting",
        ),
        (
            vec!["info".into(), dir.join("nope.msh").display().to_string()],
            "No such file",
        ),
        (
            vec!["info".into(), dir.join("x.step").display().to_string()],
            "unknown file format",
        ),
        (
            vec![
                "mesh".into(),
                "--shape".into(),
                "disk".into(),
                "--radius".into(),
                "-1".into(),
                "-o".into(),
                dir.join("d.msh").display().to_string(),
            ],
            "radius",
        ),
        (
            vec![
                "mesh".into(),
                "--shape".into(),
                "disk".into(),
                "--size".into(),
                "0".into(),
                "-o".into(),
                dir.join("d.msh").display().to_string(),
            ],
            "size",
        ),
        (
            vec![
                "mesh".into(),
                "--shape".into(),
                "disk".into(),
                "-o".into(),
                dir.join("d.stl").display().to_string(),
            ],
            "unknown file format",
        ),
    ];
    for (args, needle) in cases {
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let out = softgrasp(&a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{a:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{a:?}: not one line: {err}");
        assert!(err.starts_with("error: ") && err.contains(needle), "{a:?}: {err}");
        assert!(!err.contains("panicked"), "{a:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn squeeze_json_has_the_documented_keys() {
    let out = softgrasp(&[
        "squeeze",
        &meshes("lobed_tri3_3111.msh"),
        "--at",
        "0.06,0",
        "--at",
        "-0.04,0.0",
        "--rho",
        "0.1",
        "--mu",
        "0.5",
        "--young",
        "5e4",
        "--poisson",
        "0.3",
        "--thickness",
        "0.0254",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "nodes",
        "displacement",
        "fixed",
        "moving",
        "force_moving",
        "force_fixed",
        "cones",
        "grasp",
        "reason",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["nodes"].as_array().unwrap().len(), 3111);
    assert_eq!(v["displacement"].as_array().unwrap().len(), 3111);
    for key in ["half_angle", "before", "after"] {
        assert!(v["cones"].get(key).is_some(), "missing cones.{key}");
    }
    assert!((v["cones"]["half_angle"].as_f64().unwrap() - 0.5f64.atan()).abs() < 1e-12);
    // The fingers press toward each other with equal and opposite forces.
    let fm: Vec<f64> = v["force_moving"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let ff: Vec<f64> = v["force_fixed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((fm[0] + ff[0]).abs() < 1e-9 && (fm[1] + ff[1]).abs() < 1e-9);
    assert!(
        fm[0] > 0.0,
        "the moving finger (left) pushes right, toward the still one"
    );
    assert_eq!(v["grasp"], true);
    assert!(v["reason"].is_null());
    // The spectral engine gives the same answer.
    let spec = softgrasp(&[
        "squeeze",
        &meshes("square_tri3_751.msh"),
        "--at",
        "0.05,0.01",
        "--at",
        "-0.05,-0.01",
        "--rho",
        "0.1",
        "--mu",
        "0.3",
        "--engine",
        "spectral",
        "--json",
    ]);
    let comp = softgrasp(&[
        "squeeze",
        &meshes("square_tri3_751.msh"),
        "--at",
        "0.05,0.01",
        "--at",
        "-0.05,-0.01",
        "--rho",
        "0.1",
        "--mu",
        "0.3",
        "--json",
    ]);
    let (s, c): (serde_json::Value, serde_json::Value) = (
        serde_json::from_slice(&spec.stdout).unwrap(),
        serde_json::from_slice(&comp.stdout).unwrap(),
    );
    assert_eq!(s["grasp"], c["grasp"]);
    let f = |v: &serde_json::Value| v["force_moving"][0].as_f64().unwrap();
    assert!((f(&s) - f(&c)).abs() < 1e-8 * f(&c).abs());
}

#[test]
fn grasp_map_writes_json_and_png() {
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("map.png");
    let out = softgrasp(&[
        "grasp-map",
        &meshes("lobed_tri3_3111.msh"),
        "--mu",
        "0.5",
        "--rho",
        "0.1",
        "-o",
        png.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = v["arc_length"].as_array().unwrap().len();
    assert_eq!(m, 156);
    let matrix = v["matrix"].as_array().unwrap();
    assert_eq!(matrix.len(), m);
    for (i, row) in matrix.iter().enumerate() {
        for (j, cell) in row.as_array().unwrap().iter().enumerate() {
            assert_eq!(*cell, matrix[j][i], "symmetric");
        }
    }
    let a = v["segments"]["a"].as_array().unwrap();
    let b = v["segments"]["b"].as_array().unwrap();
    assert_eq!((a.len(), b.len()), (2, 2));
    let bytes = std::fs::read(&png).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 20_000,
        "a real image"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn grasp_commands_refuse_bad_input() {
    let lobed = meshes("lobed_tri3_3111.msh");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "squeeze", &lobed, "--at", "0,0", "--at", "-0.04,0", "--rho", "0.1", "--mu", "0.5",
            ],
            "nearest boundary node",
        ),
        (
            vec![
                "squeeze", &lobed, "--at", "0.06,0", "--at", "0.06,0", "--rho", "0.1", "--mu", "0.5",
            ],
            "both fingers",
        ),
        (
            vec![
                "squeeze", &lobed, "--at", "0.06,0", "--at", "-0.04,0", "--rho", "0.1", "--mu", "-0.2",
            ],
            "friction",
        ),
        (
            vec![
                "squeeze", &lobed, "--at", "0.06,0", "--at", "-0.04,0", "--rho", "0", "--mu", "0.5",
            ],
            "depth",
        ),
        (
            vec![
                "squeeze", &lobed, "--at", "0.06,0", "--at", "-0.04,0", "--rho", "1", "--mu", "0.5",
            ],
            "depth",
        ),
        (
            vec![
                "squeeze",
                &lobed,
                "--at",
                "0.06,0",
                "--at",
                "-0.04,0",
                "--rho",
                "0.1",
                "--mu",
                "0.5",
                "--poisson",
                "0.5",
            ],
            "Poisson",
        ),
        (
            vec![
                "squeeze", &lobed, "--at", "0.06,0", "--at", "-0.04,0", "--rho", "0.1", "--mu", "0.5",
                "--young", "0",
            ],
            "Young",
        ),
        (
            vec![
                "grasp-map",
                &lobed,
                "--mu",
                "0.5",
                "--rho",
                "0.1",
                "--loop",
                "2",
                "--json",
            ],
            "loop 2",
        ),
    ];
    for (args, needle) in cases {
        let out = softgrasp(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-gbad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("broken.msh");
    std::fs::write(&broken, "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n").unwrap();
    let out = softgrasp(&[
        "squeeze",
        broken.to_str().unwrap(),
        "--at",
        "0,0",
        "--at",
        "1,0",
        "--rho",
        "0.1",
        "--mu",
        "0.5",
    ]);
    assert_eq!(out.status.code(), Some(1));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn squeeze_area_json_has_the_documented_keys() {
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-area-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("profiles.png");
    let out = softgrasp(&[
        "squeeze-area",
        &meshes("square_tri3_751.msh"),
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
        "--young",
        "5e4",
        "--poisson",
        "0.3",
        "--thickness",
        "0.0254",
        "--json",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["success"], true);
    assert!(v["reason"].is_null());
    let e = &v["events"][0];
    for key in ["depth", "node", "finger", "kind"] {
        assert!(e.get(key).is_some(), "events[].{key}");
    }
    assert_eq!(e["kind"], "new_contact");
    let f = &v["final"];
    for key in ["depth", "force_finger1", "force_finger2", "contacts"] {
        assert!(f.get(key).is_some(), "final.{key}");
    }
    let c = &f["contacts"][0];
    for key in ["node", "finger", "state", "position", "force"] {
        assert!(c.get(key).is_some(), "final.contacts[].{key}");
    }
    let (f1, f2) = (
        f["force_finger1"][1].as_f64().unwrap(),
        f["force_finger2"][1].as_f64().unwrap(),
    );
    assert!(
        f1 > 0.0 && (f1 + f2).abs() < 1e-9 * f1,
        "the fingers press with balanced forces"
    );
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let bad = softgrasp(&[
        "squeeze-area",
        &meshes("square_tri3_751.msh"),
        "--at",
        "0,-0.05",
        "--at",
        "0,0.05",
        "--radius",
        "-1",
        "--depth",
        "0.01",
        "--mu",
        "0.3",
    ]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("radius"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_json_runs_the_section_8_4_ellipse_with_the_documented_keys() {
    let dir = std::env::temp_dir().join(format!("softgrasp-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("plan.png");
    let out = softgrasp(&["plan", "--json", "-o", png.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "goal",
        "raw_path",
        "path",
        "work",
        "straight_failure_fraction",
        "samples",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["goal"].as_array().unwrap().len(), 4);
    assert!(v["work"].as_f64().unwrap() > 0.0);
    let s = &v["samples"][0];
    for key in ["t", "psi", "cone_ratio", "support_force"] {
        assert!(s.get(key).is_some(), "missing sample key {key}");
    }
    assert!(v["samples"].as_array().unwrap().len() >= 400);
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    // Bad input: one line, non-zero exit.
    let out = softgrasp(&["plan", "--mu", "-1"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: "));
}

#[test]
fn plan_lifts_a_solid_mesh_with_the_same_keys() {
    let out = softgrasp(&[
        "plan",
        &meshes("square_tri3_751.msh"),
        "--at",
        "-0.05,0",
        "--at",
        "0.05,0",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "goal",
        "raw_path",
        "path",
        "work",
        "straight_failure_fraction",
        "samples",
        "rounds",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert!(v["rounds"].as_array().unwrap().len() >= 2);
    let out = softgrasp(&["plan", &meshes("square_tri3_751.msh"), "--at", "-0.05,0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("two fingertip placements"));
}

#[test]
fn bem_check_prints_the_documented_keys() {
    let out = softgrasp(&[
        "bem-check",
        &meshes("square_tri3_751.msh"),
        "--at",
        "0,-0.05",
        "--at",
        "0,0.05",
        "--rho",
        "0.05",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["boundary_nodes"], 80);
    assert!(v["max_rel_diff"].as_f64().unwrap() < 0.05);
    let (fb, ff) = (
        v["force_bem"].as_array().unwrap(),
        v["force_fem"].as_array().unwrap(),
    );
    assert_eq!(fb.len(), 2);
    let rel = (fb[1].as_f64().unwrap() - ff[1].as_f64().unwrap()).abs() / ff[1].as_f64().unwrap().abs();
    assert!(rel < 0.1, "{fb:?} vs {ff:?}");
    // The squeeze command takes the engine too.
    let out = softgrasp(&[
        "squeeze",
        &meshes("square_tri3_751.msh"),
        "--at",
        "0.05,0.01",
        "--at",
        "-0.05,-0.01",
        "--rho",
        "0.1",
        "--mu",
        "0.3",
        "--engine",
        "bem",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = softgrasp(&[
        "bem-check",
        &meshes("square_tri3_751.msh"),
        "--at",
        "0,-0.05",
        "--at",
        "0,-0.05",
        "--rho",
        "0.05",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: "));
}

#[test]
fn plan_lifts_a_ring_given_as_an_outline() {
    let dir = std::env::temp_dir().join(format!("softgrasp-ring-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ellipse.xy");
    let pts: String = (0..96)
        .map(|k| {
            let t = -std::f64::consts::FRAC_PI_2 + std::f64::consts::TAU * k as f64 / 96.0;
            format!("{} {}\n", 0.082 * t.cos(), 0.059 * t.sin())
        })
        .collect();
    std::fs::write(&path, pts).unwrap();
    let p = path.to_str().unwrap();
    let args = [
        "plan",
        p,
        "--support",
        "-0.006,-0.059",
        "--support",
        "0.006,-0.059",
        "--finger",
        "0.082,0",
        "--finger",
        "-0.082,0",
        "--json",
    ];
    let out = softgrasp(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The same ellipse as the built-in §8.4 case at 96 nodes: lift ≈ 1.18 cm.
    let lift = v["goal"][1].as_f64().unwrap();
    assert!((lift - 0.0118).abs() < 0.0005, "lift {lift}");
    let out = softgrasp(&["plan", p, "--support", "0,-0.059"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--support X,Y twice"));
}

const SOLID_KEYS: [&str; 9] = [
    "dimension",
    "nodes",
    "tetrahedra",
    "surface_triangles",
    "surface_nodes",
    "volume",
    "min_dihedral_deg",
    "max_dihedral_deg",
    "bbox",
];

#[test]
fn info_json_on_a_tet_mesh_has_the_3d_keys() {
    let out = softgrasp(&["info", &meshes("sphere_tet4_367.msh"), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in SOLID_KEYS {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["dimension"], 3);
    assert_eq!(v["nodes"], 367);
    let bbox: Vec<Vec<f64>> = serde_json::from_value(v["bbox"].clone()).unwrap();
    assert_eq!(bbox[0][2], 0.0, "rests on the table");
    // The sphere's lowest point is a vertex: it is set down on its resting facet (a little
    // lower than its diameter, 0.1 m, above the table).
    assert!(bbox[1][2] > 0.095 && bbox[1][2] < 0.1, "{bbox:?}");
    assert_eq!(v["placement"]["moved"], true);
    assert_eq!(v["placement"]["resting_facet"]["support_count"], 3);
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.05f64.powi(3);
    let vol = v["volume"].as_f64().unwrap();
    assert!(vol < exact && vol > 0.95 * exact, "{vol}");
    // The thesis's jelly.
    let out = softgrasp(&["info", &meshes("jelly_tet4_1085.msh"), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["nodes"], 1085);
    assert_eq!(v["bbox"][0][2], 0.0);
    // A closed surface is meshed first, at --size.
    let stl = format!(
        "{}/tests/data/3d/torus_gmsh_binary.stl",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = softgrasp(&["info", &stl, "--size", "0.005", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["dimension"], 3);
    // Text output names the tetrahedra.
    let out = softgrasp(&["info", &meshes("cube_tet4_1331.msh")]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("6000 tetrahedra"));
}

#[test]
fn mesh_generates_every_solid_and_writes_msh_or_vtu() {
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases: Vec<(Vec<&str>, f64)> = vec![
        (
            vec!["sphere", "--radius", "0.04"],
            4.0 / 3.0 * std::f64::consts::PI * 0.04f64.powi(3),
        ),
        (vec!["box", "--extent", "0.1,0.05,0.02"], 0.1 * 0.05 * 0.02),
        (
            vec!["ellipsoid", "--radii", "0.05,0.04,0.03"],
            4.0 / 3.0 * std::f64::consts::PI * 0.05 * 0.04 * 0.03,
        ),
        (
            vec!["cylinder", "--radius", "0.03", "--height", "0.05"],
            std::f64::consts::PI * 0.03f64.powi(2) * 0.05,
        ),
        (
            vec![
                "frustum",
                "--bottom-radius",
                "0.031",
                "--top-radius",
                "0.025",
                "--height",
                "0.031",
            ],
            std::f64::consts::PI * 0.031 / 3.0 * (0.031f64.powi(2) + 0.031 * 0.025 + 0.025f64.powi(2)),
        ),
        (
            vec!["torus", "--radius", "0.04", "--tube", "0.015"],
            2.0 * std::f64::consts::PI.powi(2) * 0.04 * 0.015f64.powi(2),
        ),
    ];
    for (shape, exact) in cases {
        let out_file = dir.join(format!("{}.msh", shape[0]));
        let mut args = vec!["mesh", "--shape"];
        args.extend(&shape);
        args.extend(["--size", "0.006", "-o", out_file.to_str().unwrap(), "--json"]);
        let out = softgrasp(&args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for key in SOLID_KEYS {
            assert!(v.get(key).is_some(), "{}: missing key {key}", shape[0]);
        }
        let vol = v["volume"].as_f64().unwrap();
        assert!(
            (vol - exact).abs() < 0.05 * exact,
            "{}: volume {vol} vs {exact}",
            shape[0]
        );
        assert_eq!(v["bbox"][0][2], 0.0, "{}: rests on the table", shape[0]);
        // The written file reads back as the same mesh.
        let back = softgrasp(&["info", out_file.to_str().unwrap(), "--json"]);
        let w: serde_json::Value = serde_json::from_slice(&back.stdout).unwrap();
        assert_eq!(w["nodes"], v["nodes"]);
        assert_eq!(w["tetrahedra"], v["tetrahedra"]);
    }
    // VTU by extension; a surface file as input.
    let vtu = dir.join("torus.vtu");
    let stl = format!(
        "{}/tests/data/3d/torus_gmsh_ascii.stl",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = softgrasp(&["mesh", &stl, "--size", "0.005", "-o", vtu.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let xml = std::fs::read_to_string(&vtu).unwrap();
    assert!(xml.contains("<VTKFile type=\"UnstructuredGrid\""));
    // A tet mesh converts from MSH to VTU.
    let out = softgrasp(&[
        "mesh",
        &meshes("jelly_tet4_1085.msh"),
        "-o",
        vtu.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        std::fs::read_to_string(&vtu)
            .unwrap()
            .contains("NumberOfPoints=\"1085\"")
    );
    // Errors: one line, non-zero exit.
    for (args, needle) in [
        (
            vec!["mesh", "--shape", "box", "--extent", "0.1,0.1", "-o", "x.msh"],
            "three numbers",
        ),
        (
            vec![
                "mesh", "--shape", "torus", "--radius", "0.01", "--tube", "0.02", "-o", "x.msh",
            ],
            "tube",
        ),
        (
            vec!["mesh", "--shape", "sphere", "--size", "1e-5", "-o", "x.msh"],
            "limit",
        ),
        (
            vec!["mesh", "--shape", "sphere", "-o", "x.vtk"],
            "unknown file format",
        ),
    ] {
        let out = softgrasp(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_ne!(out.status.code(), Some(0), "{args:?}");
        assert!(
            err.contains(needle) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn gravity_json_has_the_documented_keys_and_writes_vtu() {
    let dir = std::env::temp_dir().join(format!("softgrasp-gravity-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let vtu = dir.join("sag.vtu");
    let jelly = meshes("jelly_tet4_1085.msh");
    let material = ["--young", "3e3", "--poisson", "0.4", "--density", "960"];
    let mut args = vec!["gravity", jelly.as_str()];
    args.extend(material);
    args.extend(["--json", "-o", vtu.to_str().unwrap()]);
    let v = json_of(&softgrasp(&args));
    for key in [
        "nodes",
        "displacement",
        "fixed",
        "max_displacement",
        "height",
        "volume",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    let n = v["nodes"].as_array().unwrap().len();
    assert_eq!(n, 1085);
    assert_eq!(v["displacement"].as_array().unwrap().len(), n);
    assert_eq!(v["displacement"][0].as_array().unwrap().len(), 3);
    // The default supports: the base plane z = 0.
    for k in v["fixed"].as_array().unwrap() {
        let z = v["nodes"][k.as_u64().unwrap() as usize][2].as_f64().unwrap();
        assert!(z.abs() < 1e-12);
    }
    let h = v["height"].as_array().unwrap();
    assert!(h[1].as_f64().unwrap() < h[0].as_f64().unwrap());
    let text = std::fs::read_to_string(&vtu).unwrap();
    assert!(
        text.contains("<VTKFile") && text.contains("displacement") && text.contains("strain_energy_density")
    );
    // Other supports, and bad ones.
    let mut low = vec!["gravity", jelly.as_str()];
    low.extend(material);
    low.extend(["--json", "--fix-lowest", "10"]);
    assert_eq!(json_of(&softgrasp(&low))["fixed"].as_array().unwrap().len(), 10);
    let mut both = vec!["gravity", jelly.as_str()];
    both.extend(material);
    both.extend(["--fix-lowest", "10", "--fix-below", "0.001"]);
    assert!(!softgrasp(&both).status.success());
    let mut bad = vec![
        "gravity",
        jelly.as_str(),
        "--young",
        "3e3",
        "--poisson",
        "0.5",
        "--density",
        "960",
    ];
    let out = softgrasp(&bad);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("Poisson"));
    bad = vec!["gravity", jelly.as_str()];
    bad.extend(material);
    bad.extend(["--fix-below", "-1"]);
    assert!(!softgrasp(&bad).status.success());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gravity_in_mixed_precision_gives_the_double_precision_answer() {
    let jelly = meshes("jelly_tet4_1085.msh");
    let material = ["--young", "3e3", "--poisson", "0.4", "--density", "960"];
    let run = |precision: &str| {
        let mut args = vec!["gravity", jelly.as_str()];
        args.extend(material);
        args.extend(["--json", "--precision", precision]);
        json_of(&softgrasp(&args))
    };
    // The jelly's 0.5 M-entry factor is below the threshold: auto is double.
    let (auto, double, mixed) = (run("auto"), run("double"), run("mixed"));
    assert_eq!(auto["precision"], "double");
    assert_eq!(double["precision"], "double");
    assert_eq!(mixed["precision"], "mixed");
    let flat = |v: &serde_json::Value| -> Vec<f64> {
        v["displacement"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|d| d.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect()
    };
    let (a, b) = (flat(&double), flat(&mixed));
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = a.iter().zip(&b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(scale > 0.0 && diff <= 1e-10 * scale, "{diff} of {scale}");
    assert_eq!(flat(&auto), a);
    let mut bad = vec!["gravity", jelly.as_str()];
    bad.extend(material);
    bad.extend(["--precision", "half"]);
    assert!(!softgrasp(&bad).status.success());
}

#[test]
fn restore_json_has_the_documented_keys_even_when_it_diverges() {
    let dir = std::env::temp_dir().join(format!("softgrasp-restore-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (msh, png) = (dir.join("restored.msh"), dir.join("conv.png"));
    let jelly = meshes("jelly_tet4_1085.msh");
    let mut args = vec![
        "restore",
        jelly.as_str(),
        "--young",
        "3e3",
        "--poisson",
        "0.4",
        "--density",
        "960",
    ];
    args.extend([
        "--flip",
        "--json",
        "-o",
        msh.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    let v = json_of(&softgrasp(&args));
    for key in [
        "nodes",
        "restored",
        "fixed",
        "iterations",
        "converged",
        "diverged",
        "reason",
        "update_norms",
        "jacobian_ratios",
        "delta_norm",
        "height",
        "volume",
        "top_diameter",
        "bottom_diameter",
        "flipped",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["converged"], true);
    assert_eq!(v["reason"], "");
    for side in ["from_observed", "from_restored"] {
        for key in ["height", "top_diameter", "bottom_diameter", "volume"] {
            assert!(v["flipped"][side][key].as_f64().unwrap() > 0.0, "{side}.{key}");
        }
    }
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let back = json_of(&softgrasp(&["info", msh.to_str().unwrap(), "--json"]));
    assert_eq!(back["nodes"], 1085);
    // The sphere on its lowest facet with r = 1: a whole report, diverged, with the reason.
    let sphere = meshes("sphere_tet4_367.msh");
    let info = json_of(&softgrasp(&["info", &sphere, "--json"]));
    let facet = info["lowest_facet"].to_string();
    let out = softgrasp(&[
        "restore",
        &sphere,
        "--young",
        "2.5e5",
        "--poisson",
        "0.3",
        "--density",
        "700",
        "--fix-facet",
        &facet,
        "--json",
    ]);
    let v = json_of(&out);
    assert_eq!(v["converged"], false);
    assert_eq!(v["diverged"], true);
    assert!(v["reason"].as_str().unwrap().contains("contraction"));
    assert_eq!(v["fixed"].as_array().unwrap().len(), 3);
    // Bad input: an error line and no report.
    let out = softgrasp(&[
        "restore",
        &jelly,
        "--young",
        "3e3",
        "--poisson",
        "0.4",
        "--density",
        "960",
        "--r",
        "1.5",
    ]);
    assert!(!out.status.success() && out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("r = 1.5"));
    let out = softgrasp(&[
        "restore",
        &jelly,
        "--young",
        "3e3",
        "--poisson",
        "0.4",
        "--density",
        "960",
        "--fix-facet",
        "999999",
    ]);
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).ok();
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("softgrasp-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn one_line_error(out: &std::process::Output) -> String {
    assert!(!out.status.success() && out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    err
}

#[test]
fn match_json_has_the_documented_keys_in_2d_and_3d() {
    let dir = temp_dir("match");
    // Q with a header and comments; P = 2 R(0.5) q + (1, −2).
    let q = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [-0.5, 1.5], [0.3, -0.7]];
    let (s, th, t) = (2.0f64, 0.5f64, [1.0, -2.0]);
    let p: Vec<[f64; 2]> = q
        .iter()
        .map(|[x, y]| {
            [
                s * (th.cos() * x - th.sin() * y) + t[0],
                s * (th.sin() * x + th.cos() * y) + t[1],
            ]
        })
        .collect();
    let write = |name: &str, rows: &[Vec<f64>]| {
        let path = dir.join(name);
        let mut text = String::from("# measured\nx,y,z\n");
        for r in rows {
            text += &r
                .iter()
                .map(|v| format!("{v:.17e}"))
                .collect::<Vec<_>>()
                .join(",");
            text += "\n";
        }
        std::fs::write(&path, text).unwrap();
        path.to_str().unwrap().to_string()
    };
    let pp = write("p.csv", &p.iter().map(|r| r.to_vec()).collect::<Vec<_>>());
    let qq = write("q.csv", &q.iter().map(|r| r.to_vec()).collect::<Vec<_>>());
    let out = softgrasp(&["match", &pp, &qq, "--json"]);
    let v = json_of(&out);
    for key in ["scale", "rotation", "translation", "rms", "residuals"] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert!((v["scale"].as_f64().unwrap() - 2.0).abs() < 1e-12);
    assert!((v["rotation"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert!((v["translation"][0].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!((v["translation"][1].as_f64().unwrap() + 2.0).abs() < 1e-12);
    assert!(v["rms"].as_f64().unwrap() < 1e-12);
    assert_eq!(v["residuals"].as_array().unwrap().len(), 5);
    let out = softgrasp(&["match", &pp, &qq, "--no-scale", "--json"]);
    let v = json_of(&out);
    assert_eq!(v["scale"].as_f64().unwrap(), 1.0);
    assert!(v["rms"].as_f64().unwrap() > 0.1);
    let out = softgrasp(&["match", &pp, &qq]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("scale s"));

    // 3D: a quarter turn about z, scale 3.
    let q3 = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
    ];
    let p3: Vec<Vec<f64>> = q3
        .iter()
        .map(|[x, y, z]| vec![-3.0 * y + 0.5, 3.0 * x, 3.0 * z - 1.0])
        .collect();
    let pp3 = write("p3.csv", &p3);
    let qq3 = write("q3.csv", &q3.iter().map(|r| r.to_vec()).collect::<Vec<_>>());
    let v = json_of(&softgrasp(&["match", &pp3, &qq3, "--json"]));
    let r = v["rotation"].as_array().unwrap();
    assert_eq!(r.len(), 3);
    let want = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (r[i][j].as_f64().unwrap() - want[i][j]).abs() < 1e-12,
                "R[{i}][{j}]"
            );
        }
    }
    assert!((v["scale"].as_f64().unwrap() - 3.0).abs() < 1e-12);
    assert_eq!(v["translation"].as_array().unwrap().len(), 3);

    // Bad input: one error line each.
    let err = one_line_error(&softgrasp(&[
        "match",
        &pp,
        &write("q4.csv", &[vec![0.0, 0.0], vec![1.0, 1.0]]),
    ]));
    assert!(err.contains("5 and 2 points"), "{err}");
    let err = one_line_error(&softgrasp(&["match", &pp, &qq3]));
    assert!(err.contains("2D points") && err.contains("3D points"), "{err}");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "x,y\n1,2\n3,four\n").unwrap();
    let err = one_line_error(&softgrasp(&["match", bad.to_str().unwrap(), &qq]));
    assert!(err.contains("line 3") && err.contains("four"), "{err}");
    let nan = dir.join("nan.csv");
    std::fs::write(&nan, "1,2\nNaN,3\n4,5\n6,7\n8,9\n").unwrap();
    let err = one_line_error(&softgrasp(&["match", nan.to_str().unwrap(), &qq]));
    assert!(err.contains("line 2") && err.contains("not finite"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn calibrate_json_has_the_documented_keys() {
    // Two cuboids of E = 5×10⁴ Pa, Δa/a = 0.3 Δh/h.
    let sample = |h: f64, a: f64, b: f64, strain: f64| {
        let force = 5.0e4 * a * b * strain;
        [force, h, a, b, strain * h, 0.3 * strain * a, 0.3 * strain * b]
    };
    let s1 = sample(0.08, 0.06, 0.04, 0.01);
    let s2 = sample(0.1, 0.07, 0.05, 0.02);
    let names = ["--force", "--h", "--a", "--b", "--dh", "--da", "--db"];
    let mut args: Vec<String> = vec!["calibrate".into(), "--json".into()];
    for s in [s1, s2] {
        for (n, v) in names.iter().zip(s) {
            args.push(n.to_string());
            args.push(format!("{v:e}"));
        }
    }
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let v = json_of(&softgrasp(&argv));
    for key in ["young", "p1", "p2", "poisson", "samples", "spread"] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert!((v["young"].as_f64().unwrap() / 5.0e4 - 1.0).abs() < 1e-12);
    assert!((v["poisson"].as_f64().unwrap() - 0.3).abs() < 0.02);
    assert!((v["poisson_linear"].as_f64().unwrap() - 0.3).abs() < 1e-12);
    assert_eq!(v["samples"].as_array().unwrap().len(), 2);
    assert!(v["spread"]["p1"].as_f64().unwrap() > 0.0);
    assert_eq!(v["isotropy"]["isotropic"], true);

    // The same from a file with a header; one sample has no spread.
    let dir = temp_dir("calibrate");
    let path = dir.join("samples.csv");
    let row = |s: [f64; 7]| s.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(",");
    std::fs::write(&path, format!("force,h,a,b,dh,da,db\n{}\n{}\n", row(s1), row(s2))).unwrap();
    let w = json_of(&softgrasp(&[
        "calibrate",
        "--samples",
        path.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(w["poisson"], v["poisson"]);
    let one = dir.join("one.csv");
    std::fs::write(&one, format!("{}\n", row(s1))).unwrap();
    let w = json_of(&softgrasp(&[
        "calibrate",
        "--samples",
        one.to_str().unwrap(),
        "--json",
    ]));
    assert!(w["spread"].is_null());
    let out = softgrasp(&["calibrate", "--samples", one.to_str().unwrap()]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("isotropic"));

    // Bad input.
    let err = one_line_error(&softgrasp(&[
        "calibrate",
        "--force",
        "1",
        "--h",
        "0.08",
        "--a",
        "0.06",
        "--b",
        "0.04",
        "--dh",
        "0",
        "--da",
        "0.001",
        "--db",
        "0.001",
    ]));
    assert!(err.contains("dh = 0"), "{err}");
    let err = one_line_error(&softgrasp(&[
        "calibrate",
        "--force",
        "1",
        "--h",
        "-0.08",
        "--a",
        "0.06",
        "--b",
        "0.04",
        "--dh",
        "0.001",
        "--da",
        "0.001",
        "--db",
        "0.001",
    ]));
    assert!(err.contains("h = -0.08") && err.contains("positive"), "{err}");
    let err = one_line_error(&softgrasp(&[
        "calibrate",
        "--force",
        "1",
        "--force",
        "2",
        "--h",
        "0.08",
        "--a",
        "0.06",
        "--b",
        "0.04",
        "--dh",
        "0.001",
        "--da",
        "0.001",
        "--db",
        "0.001",
    ]));
    assert!(err.contains("once per sample"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn fit_material_json_has_the_documented_keys() {
    use softgrasp::fem::Material;
    use softgrasp::grasp::{EngineKind, SqueezeSolver};
    let mesh_path = meshes("square_tri3_751.msh");
    let mesh = std::sync::Arc::new(softgrasp::io::load_mesh(std::path::Path::new(&mesh_path), None).unwrap());
    let solver = SqueezeSolver::new(mesh.clone(), &Material::foam(), EngineKind::Compliance).unwrap();
    let still = solver.snap(nalgebra::Point2::new(-0.05, 0.0)).unwrap();
    let moving = solver.snap(nalgebra::Point2::new(0.05, 0.0)).unwrap();
    let sq = solver.pure_squeeze(still, moving, 0.1).unwrap();
    let u = solver.displacement(&sq);
    // The deformed outline's edge midpoints, in millimetres, turned by 0.2 rad.
    let v = mesh.vertices();
    let l = &mesh.loops()[0].nodes;
    let mut text = String::from("x_mm,y_mm\n");
    for k in 0..l.len() {
        let (a, b) = (l[k], l[(k + 1) % l.len()]);
        let x = 0.5 * (v[a].x + u[2 * a] + v[b].x + u[2 * b]) * 1000.0;
        let y = 0.5 * (v[a].y + u[2 * a + 1] + v[b].y + u[2 * b + 1]) * 1000.0;
        let (c, s) = (0.2f64.cos(), 0.2f64.sin());
        text += &format!("{:.12e},{:.12e}\n", c * x - s * y, s * x + c * y);
    }
    let dir = temp_dir("fit");
    let measured = dir.join("outline.csv");
    std::fs::write(&measured, text).unwrap();
    let m = measured.to_str().unwrap();
    let args = [
        "fit-material",
        &mesh_path,
        "--at",
        "-0.05,0",
        "--at",
        "0.05,0",
        "--rho",
        "0.1",
        "--measured",
        m,
    ];
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let v = json_of(&softgrasp(&with_json));
    for key in ["poisson", "rms", "aligned", "interval"] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert!(v.get("young").is_none());
    for key in ["scale", "rotation", "translation"] {
        assert!(v["aligned"].get(key).is_some(), "missing aligned.{key}");
    }
    assert!(
        (v["poisson"].as_f64().unwrap() - 0.3).abs() < 0.01,
        "{}",
        v["poisson"]
    );
    assert!((v["aligned"]["scale"].as_f64().unwrap() - 1e-3).abs() < 1e-7);
    assert!((v["aligned"]["rotation"].as_f64().unwrap() + 0.2).abs() < 1e-4);
    let iv = v["interval"].as_array().unwrap();
    assert!(
        iv[0].as_f64().unwrap() <= v["poisson"].as_f64().unwrap()
            && v["poisson"].as_f64().unwrap() <= iv[1].as_f64().unwrap()
    );
    // With the measured force: E.
    let force = format!("{}", sq.f);
    let mut with_force = with_json.clone();
    with_force.extend(["--force", &force]);
    let w = json_of(&softgrasp(&with_force));
    assert!(
        (w["young"].as_f64().unwrap() / 5.0e4 - 1.0).abs() < 0.01,
        "{}",
        w["young"]
    );
    let out = softgrasp(&args);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("ν = "));
    // Bad input.
    let err = one_line_error(&softgrasp(&[
        "fit-material",
        &mesh_path,
        "--at",
        "-0.05,0",
        "--rho",
        "0.1",
        "--measured",
        m,
    ]));
    assert!(err.contains("exactly two"), "{err}");
    let err = one_line_error(&softgrasp(&[
        "fit-material",
        &mesh_path,
        "--at",
        "-0.05,0",
        "--at",
        "0.05,0",
        "--rho",
        "0.1",
        "--measured",
        m,
        "--force",
        "-3",
    ]));
    assert!(err.contains("force = -3"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pickup_json_has_the_documented_keys_for_a_lift_and_a_failure() {
    let dir = std::env::temp_dir().join(format!("softgrasp-pickup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("profile.png");
    let cube = meshes("foam_cube_tet4_1331.msh");
    let common = [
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
    ];
    let mut args = vec![
        "pickup",
        cube.as_str(),
        "--at",
        "-0.025,0,0.02",
        "--at",
        "0.025,0,0.02",
        "--mu-finger",
        "0.8",
        "--verify",
        "-o",
        png.to_str().unwrap(),
    ];
    args.extend(common);
    let v = json_of(&softgrasp(&args));
    for key in [
        "success",
        "reason",
        "force_closure",
        "weight",
        "rest",
        "events",
        "liftable_weight",
        "lift_depth",
        "lifted_height",
        "final",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["success"], true);
    assert_eq!(v["reason"], "");
    assert_eq!(v["force_closure"], true);
    assert!(v["weight"].as_f64().unwrap() > 0.0);
    assert!(v["rest"]["table_contacts"].as_u64().unwrap() > 0);
    assert!(v["rest"]["max_displacement"].as_f64().unwrap() > 0.0);
    let events = v["events"].as_array().unwrap();
    assert!(!events.is_empty());
    for e in events {
        for key in ["depth", "node", "body", "kind", "phase"] {
            assert!(e.get(key).is_some(), "event without {key}");
        }
        assert!(["finger1", "finger2", "table"].contains(&e["body"].as_str().unwrap()));
        assert!(
            ["new_contact", "break", "stick_to_slip", "slip_to_stick"].contains(&e["kind"].as_str().unwrap())
        );
        assert!(["rest", "squeeze", "lift"].contains(&e["phase"].as_str().unwrap()));
    }
    for l in v["liftable_weight"].as_array().unwrap() {
        assert!(l["depth"].is_f64() && l["w"].is_f64());
    }
    assert!(v["lift_depth"].as_f64().unwrap() > 0.0);
    assert!(v["lifted_height"].as_f64().unwrap() > 0.0);
    let fin = &v["final"];
    assert_eq!(fin["force_finger1"].as_array().unwrap().len(), 3);
    assert_eq!(fin["force_finger2"].as_array().unwrap().len(), 3);
    let fz = fin["force_finger1"][2].as_f64().unwrap() + fin["force_finger2"][2].as_f64().unwrap();
    assert!((fz - v["weight"].as_f64().unwrap()).abs() < 1e-6);
    for c in fin["contacts"].as_array().unwrap() {
        assert!(["stick", "slip"].contains(&c["state"].as_str().unwrap()));
        assert_ne!(c["body"], "table", "hanging free");
        assert_eq!(c["force"].as_array().unwrap().len(), 3);
        assert!(c["node"].is_u64());
    }
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    // A failure still prints the whole report: both fingers on one face.
    let mut args = vec![
        "pickup",
        cube.as_str(),
        "--at",
        "0.025,-0.01,0.02",
        "--at",
        "0.025,0.01,0.03",
        "--dir",
        "-1,0,0",
        "--dir",
        "-1,0,0",
        "--mu-finger",
        "0.8",
    ];
    args.extend(common);
    let v = json_of(&softgrasp(&args));
    assert_eq!(v["success"], false);
    assert_eq!(v["force_closure"], false);
    assert!(v["reason"].as_str().unwrap().contains("force closure"));
    assert!(v["lift_depth"].is_null());
    // Bad input is a one-line error without a report.
    let mut args = vec![
        "pickup",
        cube.as_str(),
        "--at",
        "-0.025,0,0.02",
        "--at",
        "-0.025,0,0.02",
        "--mu-finger",
        "0.8",
    ];
    args.extend(common);
    let out = softgrasp(&args);
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("both fingers"));
    let mut args = vec![
        "pickup",
        cube.as_str(),
        "--at",
        "-0.025,0,0.02",
        "--at",
        "0.025,0,0.02",
        "--mu-finger",
        "-1",
    ];
    args.extend(common);
    let out = softgrasp(&args);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("mu_finger"));
    std::fs::remove_dir_all(&dir).ok();
}

/// A pick-up gives the same report in every process: nothing in it depends on the order of a
/// hash map (randomly seeded per process). The resting facet's weight shares were once summed
/// in a hash map's order, and two runs differed in the last bits of every force.
#[test]
fn a_pick_up_is_the_same_in_every_process() {
    let cube = meshes("foam_cube_tet4_1331.msh");
    let args = [
        "pickup",
        cube.as_str(),
        "--at",
        "-0.025,0,0.02",
        "--at",
        "0.025,0,0.02",
        "--radius",
        "0.01",
        "--mu-finger",
        "0.8",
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
    ];
    let runs: Vec<Vec<u8>> = (0..4)
        .map(|_| softgrasp(&args))
        .map(|o| {
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            o.stdout
        })
        .collect();
    for r in &runs[1..] {
        assert!(*r == runs[0], "two processes gave different pick-up reports");
    }
}
