//! The grep-able rules of CONTRIBUTING.md, checked on the sources: no `.unwrap()` and no
//! `.expect(` without a literal message in `src/` outside `#[cfg(test)]` modules.

mod common;

use common::rust_files;
use std::path::Path;

/// The non-test lines of a source file: everything before its first `#[cfg(test)]`.
fn non_test_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .take_while(|(_, l)| !l.trim_start().starts_with("#[cfg(test)]"))
        .filter(|(_, l)| !l.trim_start().starts_with("//"))
        .map(|(i, l)| (i + 1, l))
}

#[test]
fn no_unwrap_and_every_expect_states_its_invariant() {
    let mut files = Vec::new();
    rust_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &mut files);
    let mut bad = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in non_test_lines(&text) {
            if line.contains(".unwrap()") {
                bad.push(format!(
                    "{}:{n}: .unwrap() (use ?, a typed error or an expect with its invariant)",
                    f.display()
                ));
            }
            if let Some(at) = line.find(".expect(") {
                let rest = line[at + ".expect(".len()..].trim_start();
                if !rest.starts_with('"') {
                    bad.push(format!(
                        "{}:{n}: .expect( without a literal message stating the invariant",
                        f.display()
                    ));
                }
            }
        }
    }
    assert!(bad.is_empty(), "CONTRIBUTING.md rule broken:\n{}", bad.join("\n"));
}
