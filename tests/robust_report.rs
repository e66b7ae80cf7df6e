//! Hostile report inputs (issue 24, item 7), by class (`types_`): two scenarios with one name
//! (the impostor's runs took the real one's place, verdicts and charts, exit 0), or a scenario
//! named like a report output (it ran everything, then failed at publication naming a hidden
//! staging path). Both exit 2 before any run, naming both files.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn tmp(tag: &str) -> PathBuf {
    let d = common::tmp(tag);
    std::fs::create_dir_all(d.join("scenarios")).unwrap();
    d
}

fn report(d: &Path) -> (i32, String) {
    let (sc, out) = (d.join("scenarios"), d.join("out"));
    let (sc, out) = (sc.to_str().unwrap(), out.to_str().unwrap());
    let methods = common::repo("methods");
    let args = [
        "report",
        "--quick",
        "--scenarios",
        sc,
        "--methods",
        &methods,
        "--out",
        out,
    ];
    common::status(&common::hydroring(&args))
}

fn fig05() -> String {
    std::fs::read_to_string(common::repo("validation/figures/fig05.toml")).unwrap()
}

#[test]
fn types_two_scenarios_with_one_name_exit_2_before_any_run() {
    let d = tmp("dup");
    let s = d.join("scenarios");
    std::fs::write(s.join("fig05.toml"), fig05()).unwrap();
    let impostor = fig05().replace("theta_dot = [0, 1, -1]", "theta_dot = [0, 2, -2]");
    let impostor = format!("name = \"fig05\"\n{impostor}");
    std::fs::write(s.join("zz-copy.toml"), impostor).unwrap();
    let t0 = Instant::now();
    let (c, e) = report(&d);
    assert_eq!(c, 2, "{e}");
    assert!(
        e.contains("fig05.toml") && e.contains("zz-copy.toml") && e.contains("name"),
        "{e}"
    );
    assert!(
        t0.elapsed() < Duration::from_secs(20),
        "ran before refusing"
    );
    assert!(!d.join("out").exists());
}

#[test]
fn types_a_scenario_named_like_a_report_output_exits_2_before_any_run() {
    for name in [
        "index.md",
        "report.json",
        "conservation",
        "long_time",
        "work-precision",
    ] {
        let d = tmp("reserved");
        let s = d.join("scenarios");
        std::fs::write(s.join("a.toml"), format!("name = {name:?}\n{}", fig05())).unwrap();
        let t0 = Instant::now();
        let (c, e) = report(&d);
        assert_eq!(c, 2, "{name}: {e}");
        assert!(
            e.contains("a.toml") && e.contains(name) && e.contains("report output"),
            "{e}"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{name}: ran before refusing"
        );
    }
}
