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
    for key in ["nodes", "triangles", "area", "min_angle_deg", "loops"] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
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
            vec!["info".into(), dir.join("x.stl").display().to_string()],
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
