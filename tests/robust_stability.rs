//! Hostile `stability` options (issue 24, item 3), by class: every horizon and window bounded
//! before anything is allocated (`memory_`: `--window 1e-300` once overflowed a capacity,
//! `--window 1e-9` aborted allocating 80 GB), runaway integrations stopped by the work budget
//! with exit 1 naming t and the budget (`hang_`: `--lyapunov-t 1e7` or `--section-t 1e6` ran for
//! hours), and no staging directory left behind on any failure (`output_`).

mod common;

use common::{hydroring, repo, tmp};
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

/// `hydroring stability` of fig. 5 into `out` with `args`.
fn stability_output(out: &Path, args: &[&str]) -> Output {
    let (fig, methods) = (repo("validation/figures/fig05.toml"), repo("methods"));
    let mut all = vec!["stability", &fig, "--methods", &methods];
    all.extend(["--out", out.to_str().unwrap()]);
    all.extend(args);
    hydroring(&all)
}

fn stability(out: &Path, args: &[&str]) -> (i32, String) {
    common::status(&stability_output(out, args))
}

/// Nothing beside `out` in `dir` but `out` itself (no `.out.…staging`), and `out` absent.
fn assert_nothing_left(dir: &Path) {
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn memory_horizons_and_windows_are_bounded_before_any_work() {
    let d = tmp("bounds");
    let cases: [&[&str]; 10] = [
        &["--long", "--window", "1e-300"],
        &["--long", "--window", "1e-9"],
        &["--long", "--window", "40000"],
        &["--long", "--long-t-end", "1e300"],
        &["--long", "--long-t-end", "1e6"],
        &["--lyapunov-t", "1e9"],
        &["--lyapunov-t=-1"],
        &["--section", "gamma2_dot", "--section-t", "1e300"],
        &["--section-t", "nan"],
        &["--max-steps", "0"],
    ];
    for args in cases {
        let t0 = Instant::now();
        let (c, e) = stability(&d.join("out"), args);
        let flag = args
            .iter()
            .rev()
            .find(|a| a.starts_with("--") && **a != "--long")
            .unwrap();
        let flag = flag.split('=').next().unwrap();
        let flag = if flag == "--section" {
            "--section-t"
        } else {
            flag
        };
        assert_eq!(c, 2, "{args:?}: {e}");
        assert!(e.contains(flag), "{args:?}: {e}");
        assert!(t0.elapsed() < Duration::from_secs(10), "{args:?}");
        assert_nothing_left(&d);
    }
}

#[test]
fn hang_runaway_integrations_stop_at_the_budget_naming_t() {
    let d = tmp("budget");
    let cases: [&[&str]; 3] = [
        &["--lyapunov-t", "1e6", "--max-steps", "2000"],
        &[
            "--lyapunov-t",
            "0",
            "--section",
            "gamma2_dot",
            "--section-t",
            "1e6",
            "--max-steps",
            "5000",
        ],
        &[
            "--lyapunov-t",
            "0",
            "--long",
            "--long-t-end",
            "2000",
            "--max-steps",
            "1000",
        ],
    ];
    for args in cases {
        let t0 = Instant::now();
        let (c, e) = stability(&d.join("out"), args);
        let budget = args[args.len() - 1];
        assert_eq!(c, 1, "{args:?}: {e}");
        assert!(e.contains("at t = "), "{args:?}: {e}");
        assert!(
            e.contains(&format!("work budget exhausted: {budget} steps")),
            "{args:?}: {e}"
        );
        assert!(t0.elapsed() < Duration::from_secs(60), "{args:?}");
        // The section and the long study write through a staging directory: gone.
        assert_nothing_left(&d);
    }
}

/// The wall-clock limit (issue 24, items 3 and 8): every stability integration is under the
/// command's `--max-seconds` (default 3600 s), not only the step budget, which counts steps and
/// not their cost (at multipole order 200 a step of the tangent dynamics costs seconds). Each
/// case stops in the integration named by its horizon (`t_end` in the message): exit 1 naming
/// t and the limit, nothing printed, no staging directory.
#[test]
fn hang_stability_integrations_stop_at_the_time_limit_naming_t() {
    let d = tmp("seconds");
    let cases: [(&[&str], &str); 4] = [
        (&["--lyapunov-t", "1e6"], "1e6"),
        (
            &[
                "--lyapunov-t",
                "0",
                "--section",
                "gamma2_dot",
                "--section-t",
                "5e6",
            ],
            "5e6",
        ),
        (
            &["--lyapunov-t", "0", "--long", "--long-t-end", "2e5"],
            "2e5",
        ),
        // The shooting (its search to t = 200) under the costliest series.
        (&["--added-mass", "multipole", "--order", "200"], "2e2"),
    ];
    for (args, t_end) in cases {
        let t0 = Instant::now();
        let all = [args, &["--max-seconds", "0.5", "--json"]].concat();
        let o = stability_output(&d.join("out"), &all);
        let (c, e) = common::status(&o);
        assert_eq!(c, 1, "{args:?}: {e}");
        assert!(
            e.contains("at t = ")
                && e.contains(&format!(
                    "stopped before t_end = {t_end}: time limit of 0.5 s"
                )),
            "{args:?}: {e}"
        );
        assert!(o.stdout.is_empty(), "{args:?}: printed a partial result");
        assert!(t0.elapsed() < Duration::from_secs(30), "{args:?}");
        assert_nothing_left(&d);
    }
    for s in ["0", "nan", "-1", "1e300"] {
        let (c, e) = stability(&d.join("out"), &[&format!("--max-seconds={s}")]);
        assert!(c == 2 && e.contains("--max-seconds"), "{s}: {e}");
        assert_nothing_left(&d);
    }
}
