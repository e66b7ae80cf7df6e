//! Hostile `stability` options (issue 24, item 3), by class: every horizon and window bounded
//! before anything is allocated (`memory_`: `--window 1e-300` once overflowed a capacity,
//! `--window 1e-9` aborted allocating 80 GB), runaway integrations stopped by the work budget
//! with exit 1 naming t and the budget (`hang_`: `--lyapunov-t 1e7` or `--section-t 1e6` ran for
//! hours), and no staging directory left behind on any failure (`output_`).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-rstab-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stability(out: &Path, args: &[&str]) -> (i32, String) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o: Output = Command::new(common::bin())
        .arg("stability")
        .arg(root.join("validation/figures/fig05.toml"))
        .arg("--methods")
        .arg(root.join("methods"))
        .arg("--out")
        .arg(out)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!e.contains("panicked") && !e.contains("overflow"), "{e}");
    (o.status.code().expect("exited, not killed by a signal"), e)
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
