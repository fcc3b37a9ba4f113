//! No import cycles between the files of src/ (issue 30): a file's dependencies are the
//! `crate::…` and `super::…` paths in its code (comments and the `mod tests` block left out),
//! each resolved to the longest prefix that names a module file. The library (src/lib.rs and
//! its modules) and the binary (src/main.rs, src/cli/) are separate crates.
//!
//! Neither the core nor the workbench (src/app: one plugin per mode, shared items in leaf
//! files) has one.

mod common;

use common::rust_files;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The module path of a file relative to src/ (`mesh/graded.rs` → [mesh, graded];
/// `mesh/mod.rs` → [mesh]; `lib.rs`, `main.rs` → []).
fn module_of(rel: &str) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(str::to_string)
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

/// The code of a file without comments and without its `mod tests` block.
fn code(text: &str) -> String {
    let body = text.split("#[cfg(test)]\nmod tests").next().unwrap_or(text);
    body.lines()
        .map(|l| {
            let t = l.trim_start();
            if t.starts_with("//") {
                ""
            } else {
                l.split(" //").next().unwrap_or(l)
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The `crate`/`super` paths in `code`, each as its segments after the head (a braced group
/// `{a::b, c}` gives one path per item).
fn paths(code: &str) -> Vec<(String, Vec<String>)> {
    let bytes = code.as_bytes();
    let ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let head = ["crate::", "super::"]
            .into_iter()
            .find(|h| bytes[i..].starts_with(h.as_bytes()));
        let boundary = i == 0 || !ident(bytes[i - 1]);
        let Some(head) = head.filter(|_| boundary) else {
            i += 1;
            continue;
        };
        let name = head.trim_end_matches("::").to_string();
        let mut j = i + head.len();
        let mut segs = Vec::new();
        let mut braced = false;
        loop {
            if bytes[j..].starts_with(b"{") {
                // One level of braces: the leading path of each item.
                let end = bytes[j..]
                    .iter()
                    .position(|&b| b == b'}')
                    .map_or(bytes.len(), |e| j + e);
                for item in code[j + 1..end].split(',') {
                    let item: Vec<String> = item
                        .split("::")
                        .map(|s| s.split_whitespace().next().unwrap_or("").to_string())
                        .filter(|s| !s.is_empty() && s.bytes().all(ident))
                        .collect();
                    let mut p = segs.clone();
                    p.extend(item);
                    out.push((name.clone(), p));
                }
                j = end;
                braced = true;
                break;
            }
            let start = j;
            while j < bytes.len() && ident(bytes[j]) {
                j += 1;
            }
            if j > start {
                segs.push(code[start..j].to_string());
            }
            if j > start && bytes[j..].starts_with(b"::") {
                j += 2;
                continue;
            }
            break;
        }
        if !braced {
            out.push((name, segs));
        }
        i = j.max(i + 1);
    }
    out
}

/// The dependency graph between the files of one crate.
fn graph(files: &[(String, String)]) -> BTreeMap<String, BTreeSet<String>> {
    let modules: BTreeMap<Vec<String>, String> = files
        .iter()
        .map(|(rel, _)| (module_of(rel), rel.clone()))
        .collect();
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (rel, text) in files {
        let me = module_of(rel);
        let deps = g.entry(rel.clone()).or_default();
        for (head, segs) in paths(&code(text)) {
            let mut full = if head == "crate" {
                Vec::new()
            } else {
                me[..me.len().saturating_sub(1)].to_vec()
            };
            full.extend(segs);
            let target = (0..=full.len())
                .rev()
                .find_map(|k| modules.get(&full[..k]))
                .filter(|t| *t != rel);
            if let Some(t) = target {
                deps.insert(t.clone());
            }
        }
    }
    g
}

/// The strongly connected components with more than one file (Tarjan).
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<BTreeSet<String>> {
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<BTreeSet<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let n = t.index.len();
        t.index.insert(v, n);
        t.low.insert(v, n);
        t.stack.push(v);
        t.on.insert(v);
        let g = t.g;
        for w in g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low[v];
                t.low.insert(v, lv.min(lw));
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low[v];
                t.low.insert(v, lv.min(iw));
            }
        }
        if t.low[v] == t.index[v] {
            let mut c = BTreeSet::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                c.insert(w.to_string());
                if w == v {
                    break;
                }
            }
            if c.len() > 1 {
                t.out.push(c);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

#[test]
fn no_file_of_src_imports_itself_through_others() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut all = Vec::new();
    rust_files(&src, &mut all);
    let read = |p: &PathBuf| {
        let rel = p.strip_prefix(&src).unwrap().to_string_lossy().replace('\\', "/");
        (rel, std::fs::read_to_string(p).unwrap())
    };
    let files: Vec<(String, String)> = all.iter().map(read).collect();
    let is_bin = |rel: &str| rel == "main.rs" || rel.starts_with("cli/");
    let lib: Vec<_> = files.iter().filter(|(r, _)| !is_bin(r)).cloned().collect();
    let bin: Vec<_> = files.iter().filter(|(r, _)| is_bin(r)).cloned().collect();
    let lib_graph = graph(&lib);
    // The resolver sees real edges (a check that it is not vacuous).
    assert!(
        lib_graph["mesh/graded.rs"].contains("mesh/stuffing.rs"),
        "{:?}",
        lib_graph["mesh/graded.rs"]
    );
    let mut found = cycles(&lib_graph);
    found.extend(cycles(&graph(&bin)));
    assert!(found.is_empty(), "import cycles between files of src/: {found:?}");
}

#[test]
fn the_path_reader_finds_braced_and_nested_paths() {
    let p = paths("use super::{dense::trailing_inverse, SolveError};\nlet x = crate::mesh::graded::f();");
    assert!(
        p.contains(&("super".into(), vec!["dense".into(), "trailing_inverse".into()])),
        "{p:?}"
    );
    assert!(
        p.contains(&("crate".into(), vec!["mesh".into(), "graded".into(), "f".into()])),
        "{p:?}"
    );
    let g = graph(&[
        ("a.rs".into(), "use crate::b::x;".into()),
        ("b.rs".into(), "fn f() { crate::a::y() }".into()),
        ("c.rs".into(), "use crate::a;".into()),
    ]);
    let c = cycles(&g);
    assert_eq!(c.len(), 1);
    assert_eq!(c[0], BTreeSet::from(["a.rs".to_string(), "b.rs".to_string()]));
}
