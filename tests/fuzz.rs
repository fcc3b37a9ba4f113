//! The in-test fuzz suite (issue 17): a few thousand mutated real files per loader, each of
//! which must load into a valid value or give a clean error — no panic, no invalid accepted
//! input, no case over the time limit. `SOFTGRASP_FUZZ_CASES` sets the cases per format
//! (default 3000); `softgrasp bench fuzz --cases N` runs any number outside the test suite.
//!
//! A failing case prints its case number: `softgrasp::fuzz::case_input(format, SEED, case)`
//! rebuilds the input.

use std::time::{Duration, Instant};

use proptest::prelude::*;
use softgrasp::fuzz::{Outcome, case_input, check, format};

/// Seed of the in-test cases (fixed: CI runs the same cases every time).
const SEED: u64 = 0x005e_ed17;

/// A case slower than this fails (the CLI's default limit is 5 s; a debug build is slower).
const LIMIT: Duration = Duration::from_secs(if cfg!(debug_assertions) { 20 } else { 2 });

fn cases() -> u32 {
    std::env::var("SOFTGRASP_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000)
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: cases(),
        // The inputs are case numbers, not structures: shrinking them means nothing.
        max_shrink_iters: 0,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn one_case(name: &str, case: u64) -> Result<(), TestCaseError> {
    let f = format(name).expect("a fuzz format");
    let data = case_input(f, SEED, case);
    let t = Instant::now();
    let out = check(f, &data);
    let took = t.elapsed();
    prop_assert!(
        !matches!(out, Outcome::Invalid(_)),
        "{name} case {case}: accepted an invalid input: {out:?}"
    );
    prop_assert!(took < LIMIT, "{name} case {case}: took {took:?}");
    Ok(())
}

macro_rules! fuzz_tests {
    ($($test:ident => $name:literal),* $(,)?) => {
        proptest! {
            #![proptest_config(config())]
            $(
                #[test]
                fn $test(case in any::<u64>()) {
                    one_case($name, case)?;
                }
            )*
        }
    };
}

fuzz_tests! {
    fuzz_msh22 => "msh22",
    fuzz_msh22_binary => "msh22_binary",
    fuzz_msh41 => "msh41",
    fuzz_msh41_binary => "msh41_binary",
    fuzz_obj => "obj",
    fuzz_stl => "stl",
    fuzz_ply => "ply",
    fuzz_medit => "medit",
    fuzz_tetgen => "tetgen",
    fuzz_svg => "svg",
    fuzz_polyline => "polyline",
    fuzz_scene => "scene",
    fuzz_points => "points",
}

#[test]
fn every_format_is_fuzzed_here() {
    let here = [
        "msh22",
        "msh22_binary",
        "msh41",
        "msh41_binary",
        "obj",
        "stl",
        "ply",
        "medit",
        "tetgen",
        "svg",
        "polyline",
        "scene",
        "points",
    ];
    for f in softgrasp::fuzz::FORMATS {
        assert!(here.contains(&f.name), "{} has no test in tests/fuzz.rs", f.name);
    }
}
