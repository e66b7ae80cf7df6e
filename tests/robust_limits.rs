//! A limit that bounds time (issue 24, item 8), by class (`hang_`): the step budget counts
//! steps, not their cost, so a run whose steps cost a tenth of a second each (the multipole
//! series at order 200 on fig. 5) was allowed days; the wall-clock limit (`--max-seconds`,
//! default 3600 s) stops it with exit 1 naming t and the limit, and nothing is written.

mod common;

use common::{hydroring, repo, tmp};
use std::path::Path;
use std::time::{Duration, Instant};

fn run(d: &Path, args: &[&str]) -> (i32, String) {
    let (fig, out) = (repo("validation/figures/fig05.toml"), d.join("out"));
    let mut all = vec!["run", &fig, "--out", out.to_str().unwrap()];
    all.extend(args);
    common::status(&hydroring(&all))
}

#[test]
fn hang_costly_steps_stop_at_the_time_limit_naming_t() {
    let d = tmp("costly");
    let t0 = Instant::now();
    let args = [
        "--added-mass",
        "multipole",
        "--order",
        "200",
        "--max-seconds",
        "2",
    ];
    let (c, e) = run(&d, &args);
    let took = t0.elapsed();
    assert_eq!(c, 1, "{e}");
    assert!(
        e.contains("at t = ") && e.contains("time limit of 2 s"),
        "{e}"
    );
    assert!(took >= Duration::from_secs(2), "{took:?}");
    assert!(took < Duration::from_secs(30), "{took:?}");
    assert!(!d.join("out").exists(), "nothing partial is written");
    // Cheap steps too: 10^5 time units of fig. 5 under the far field stop at 0.3 s.
    let (c, e) = run(&d, &["--t-end", "1e5", "--max-seconds", "0.3"]);
    assert!(c == 1 && e.contains("time limit of 0.3 s"), "{e}");
    assert!(!d.join("out").exists());
}

#[test]
fn hang_time_limits_out_of_range_exit_2() {
    let d = tmp("range");
    for s in ["0", "nan", "inf", "1e300", "-1"] {
        let (c, e) = run(&d, &[&format!("--max-seconds={s}")]);
        assert!(c == 2 && e.contains("--max-seconds"), "{s}: {e}");
    }
}

/// A run with a `[gait]` goes through its own path (the gait system, its work observer): the
/// wall-clock limit watches it too (it did not after the merge of gaits and the limit).
#[test]
fn hang_gait_runs_stop_at_the_time_limit() {
    let d = tmp("gait");
    let (gait, out) = (repo("validation/gaits/loop-free.toml"), d.join("out"));
    let t0 = Instant::now();
    let args = [
        "run",
        &gait,
        "--t-end",
        "1e6",
        "--max-seconds",
        "0.5",
        "--out",
    ];
    let (c, e) = common::status(&hydroring(&[&args[..], &[out.to_str().unwrap()]].concat()));
    let took = t0.elapsed();
    assert_eq!(c, 1, "{e}");
    assert!(
        e.contains("at t = ") && e.contains("time limit of 0.5 s"),
        "{e}"
    );
    assert!(took < Duration::from_secs(20), "{took:?}");
    assert!(!d.join("out").exists(), "nothing partial is written");
}
