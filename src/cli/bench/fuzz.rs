//! `softgrasp bench fuzz`: malformed files through the readers.

use serde::Serialize;

#[derive(Debug, Serialize)]
struct FuzzBenchReport {
    seed: u64,
    time_limit_s: f64,
    formats: Vec<softgrasp::fuzz::FuzzReport>,
}

pub(super) fn fuzz_bench(
    cases: u64,
    names: &[String],
    seed: u64,
    time_limit: f64,
    save: Option<&std::path::Path>,
    json: bool,
) -> anyhow::Result<()> {
    use softgrasp::fuzz::{FORMATS, format, fuzz_format, quiet_panics};
    if !(time_limit.is_finite() && time_limit > 0.0) {
        anyhow::bail!("--time-limit {time_limit} must be a positive number of seconds");
    }
    let selected: Vec<&'static softgrasp::fuzz::FuzzFormat> = if names.is_empty() {
        FORMATS.iter().collect()
    } else {
        names
            .iter()
            .map(|n| {
                format(n).ok_or_else(|| {
                    let all: Vec<&str> = FORMATS.iter().map(|f| f.name).collect();
                    anyhow::anyhow!("unknown fuzz format {n:?}; the formats are {}", all.join(", "))
                })
            })
            .collect::<anyhow::Result<_>>()?
    };
    let limit = std::time::Duration::from_secs_f64(time_limit);
    let mut reports = Vec::new();
    {
        let _quiet = quiet_panics();
        for f in selected {
            if !json {
                eprintln!("fuzzing {} ({}), {cases} cases …", f.name, f.what);
            }
            let r = fuzz_format(f, cases, seed, limit);
            if let Some(dir) = save {
                std::fs::create_dir_all(dir)?;
                for (case, _) in &r.failures {
                    let path = dir.join(format!("{}_{case}.bin", f.name));
                    std::fs::write(&path, softgrasp::fuzz::case_input(f, seed, *case))?;
                }
            }
            reports.push(r);
        }
    }
    if json {
        let out = FuzzBenchReport {
            seed,
            time_limit_s: time_limit,
            formats: reports.clone(),
        };
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "{:<14} {:>9} {:>7} {:>6} {:>13} {:>9} {:>8} {:>9} {:>11}",
            "format",
            "cases",
            "panics",
            "hangs",
            "clean_errors",
            "accepted",
            "invalid",
            "time (s)",
            "slowest (s)"
        );
        for r in &reports {
            outln!(
                "{:<14} {:>9} {:>7} {:>6} {:>13} {:>9} {:>8} {:>9.1} {:>11.3}",
                r.format,
                r.cases,
                r.panics,
                r.hangs,
                r.clean_errors,
                r.accepted,
                r.invalid,
                r.seconds,
                r.slowest_case
            );
            for (case, what) in &r.failures {
                outln!("    case {case}: {what}");
            }
        }
    }
    let bad: u64 = reports.iter().map(|r| r.panics + r.hangs + r.invalid).sum();
    if bad > 0 {
        anyhow::bail!("{bad} failing fuzz cases (panics, hangs or invalid accepted inputs)");
    }
    Ok(())
}
