//! The command line: bad input gives a clear message naming the file/key and exit status 2,
//! a run that fails gives exit status 1, and neither leaves output files behind.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

const GOOD: &str = r#"
[system]
n = 3
epsilon = 0.5
alpha = [0, "19*pi/24", "29*pi/24"]
springs = [1, 30, 1]
ring = "free"
[initial]
theta_dot = [0, 1, -1]
[run]
t_end = 1
samples = 11
"#;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `hydroring run FILE --out DIR` on `text`; return (status, stderr, files written).
fn run_text(tag: &str, text: &str, extra: &[&str]) -> (i32, String, Vec<String>) {
    let d = tmp(tag);
    let f = d.join("scenario.toml");
    std::fs::write(&f, text).unwrap();
    let out = d.join("out");
    let o = Command::new(common::bin())
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        list(&out),
    )
}

fn list(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

fn expect_bad(tag: &str, text: &str, needles: &[&str]) {
    let (code, err, files) = run_text(tag, text, &[]);
    assert_eq!(code, 2, "{tag}: exit status {code}, stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "{tag}: stderr lacks {n:?}: {err}");
    }
    assert!(
        err.contains("scenario.toml"),
        "{tag}: file not named: {err}"
    );
    assert!(!err.contains("panicked"), "{tag}: panic: {err}");
    assert!(files.is_empty(), "{tag}: output files written: {files:?}");
}

#[test]
fn good_scenario_runs_and_writes_both_files() {
    let (code, err, mut files) = run_text("good", GOOD, &[]);
    assert_eq!(code, 0, "{err}");
    files.sort();
    assert_eq!(files, ["summary.json", "trajectory.csv"]);
}

#[test]
fn json_flag_prints_only_the_summary() {
    let d = tmp("json");
    let f = d.join("s.toml");
    std::fs::write(&f, GOOD).unwrap();
    let o = Command::new(common::bin())
        .args(["run", f.to_str().unwrap(), "--json", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON only");
    assert_eq!(v["scenario"], "s");
    assert_eq!(v["variant"], "coupled");
    assert_eq!(v["added_mass"], "far-field");
    assert_eq!(v["method"]["integrator"], "rk45");
    assert!(v["invariants"]["max_abs_drift"]["px"].is_number());
    assert!(v["stats"]["rhs_evals"].as_u64().unwrap() > 0);
    let csv = std::fs::read_to_string(d.join("out/trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("t,x0,y0,theta1,theta2,theta3,x0_dot"));
    assert!(header.contains(",E,h,px,py,E_body,h_body,px_body,py_body,com_x,com_y,ring_x,ring_y"));
    assert_eq!(csv.lines().count(), 12);
}

#[test]
fn overlapping_cylinders_at_t0() {
    expect_bad(
        "overlap",
        &GOOD.replace("epsilon = 0.5", "epsilon = 1.2"),
        &["overlap", "t = 0"],
    );
}

#[test]
fn non_positive_epsilon() {
    expect_bad(
        "eps0",
        &GOOD.replace("epsilon = 0.5", "epsilon = 0"),
        &["system.epsilon", "> 0"],
    );
    expect_bad(
        "epsneg",
        &GOOD.replace("epsilon = 0.5", "epsilon = -0.5"),
        &["system.epsilon"],
    );
}

#[test]
fn too_few_cylinders() {
    let t = GOOD
        .replace("n = 3", "n = 1")
        .replace("alpha = [0, \"19*pi/24\", \"29*pi/24\"]\n", "")
        .replace("springs = [1, 30, 1]", "springs = 1")
        .replace("theta_dot = [0, 1, -1]", "");
    expect_bad("n1", &t, &["system.n", "at least 2"]);
}

#[test]
fn wrong_array_lengths() {
    expect_bad(
        "alpha",
        &GOOD.replace("alpha = [0, \"19*pi/24\", \"29*pi/24\"]", "alpha = [0, 1]"),
        &["system.alpha", "expected 3 values, got 2"],
    );
    expect_bad(
        "thetadot",
        &GOOD.replace("theta_dot = [0, 1, -1]", "theta_dot = [0, 1]"),
        &["initial.theta_dot", "expected 3"],
    );
}

#[test]
fn bad_order() {
    expect_bad(
        "order0",
        &GOOD.replace("ring = \"free\"", "ring = \"free\"\norder = 0"),
        &["system.order", "1..=200"],
    );
    expect_bad(
        "order300",
        &GOOD.replace("ring = \"free\"", "ring = \"free\"\norder = 300"),
        &["system.order"],
    );
}

#[test]
fn unknown_keys() {
    expect_bad(
        "unknown",
        &GOOD.replace("ring = \"free\"", "ring = \"free\"\nspring_constant = 3"),
        &["spring_constant"],
    );
    expect_bad(
        "unknowntable",
        &format!("{GOOD}\n[extra]\nx = 1\n"),
        &["extra"],
    );
}

#[test]
fn non_finite_numbers() {
    expect_bad(
        "nan",
        &GOOD.replace("epsilon = 0.5", "epsilon = nan"),
        &["system.epsilon", "finite"],
    );
    expect_bad(
        "inf",
        &GOOD.replace("t_end = 1", "t_end = inf"),
        &["run.t_end", "finite"],
    );
    expect_bad(
        "divzero",
        &GOOD.replace("theta_dot = [0, 1, -1]", "theta_dot = [0, \"1/0\", -1]"),
        &["initial.theta_dot[2]", "not finite"],
    );
}

#[test]
fn bad_expression() {
    expect_bad(
        "expr",
        &GOOD.replace("\"19*pi/24\"", "\"19*pi/\""),
        &["system.alpha[2]", "19*pi/"],
    );
    expect_bad(
        "exprname",
        &GOOD.replace("\"19*pi/24\"", "\"19*tau/24\""),
        &["system.alpha[2]", "unknown name \"tau\""],
    );
}

#[test]
fn collision_during_a_run_exits_1_without_output() {
    let text = r#"
[system]
n = 3
epsilon = 0.5
springs = 0.01
ring = "fixed"
[initial]
theta_dot = [3, 0, 0]
[run]
t_end = 10
samples = 101
"#;
    let (code, err, files) = run_text("collide", text, &["--variant", "decoupled"]);
    assert_eq!(code, 1, "exit status {code}: {err}");
    assert!(err.contains("overlap") && err.contains("at t = "), "{err}");
    assert!(files.is_empty(), "output written: {files:?}");
}

#[test]
fn bad_command_line_values_exit_2() {
    let d = tmp("flags");
    let f = d.join("s.toml");
    std::fs::write(&f, GOOD).unwrap();
    for args in [
        vec!["--variant", "floppy"],
        vec!["--locked-momentum", "some"],
        vec!["--added-mass", "nonsense"],
        vec!["--rtol", "-1"],
        vec!["--integrator", "euler"],
        vec!["--method", "no-such-method"],
        vec!["--samples", "1"],
        vec!["--samples", "100000000000"],
        vec!["--order", "zero"],
        vec!["--order", "300"],
        vec!["--rtol", "abc"],
    ] {
        let o = Command::new(common::bin())
            .args(["run", f.to_str().unwrap(), "--out"])
            .arg(d.join("out"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(list(&d.join("out")).is_empty(), "{args:?} wrote output");
    }
    let o = Command::new(common::bin())
        .args(["run", "/nonexistent/scenario.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/scenario.toml"));
}

#[test]
fn mass_json_at_initial_configuration() {
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation/figures/fig05.toml");
    let o = Command::new(common::bin())
        .args(["mass", f.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["centres"].as_array().unwrap().len(), 3);
    assert_eq!(v["added_mass"].as_array().unwrap().len(), 6);
    assert_eq!(v["mass"].as_array().unwrap().len(), 5);
    // Centre 1 at (1/ε, 0) = (2, 0); self block of the far-field model a² = 1.
    assert!((v["centres"][0][0].as_f64().unwrap() - 2.0).abs() < 1e-15);
    assert_eq!(v["added_mass"][0][0].as_f64().unwrap(), 1.0);
    // Total mass of the free ring in x: Σ_ij (M_cyl + M_add)_xx blocks.
    assert!(v["mass"][0][0].as_f64().unwrap() > 3.0);
}

fn added_mass_json(text: &str, extra: &[&str]) -> (i32, String, serde_json::Value) {
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = COUNT.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let d = tmp(&format!("am{k}"));
    let f = d.join("layout.toml");
    std::fs::write(&f, text).unwrap();
    let o = Command::new(common::bin())
        .args(["added-mass", "--json", "--cylinders"])
        .arg(&f)
        .args(extra)
        .output()
        .unwrap();
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        v,
    )
}

#[test]
fn added_mass_calculator_one_and_two_cylinders() {
    // One cylinder of radius 2: exactly a² I₂ = 4 I₂.
    let (code, err, v) = added_mass_json("cylinders = [{x = 1, y = -3, r = 2}]", &[]);
    assert_eq!(code, 0, "{err}");
    let m = &v["added_mass"];
    assert_eq!(m[0][0].as_f64(), Some(4.0));
    assert_eq!(m[1][1].as_f64(), Some(4.0));
    assert_eq!(m[0][1].as_f64(), Some(0.0));
    // Two equal cylinders at d/a = 2.1 along x: docs/model.md's table, m11 = 1.2245831726,
    // m12 (xx) = −0.5587113437, and +0.5587113437 across the line of centres.
    let (code, err, v) = added_mass_json("cylinders = [{x = 0, y = 0}, {x = \"2.1\", y = 0}]", &[]);
    assert_eq!(code, 0, "{err}");
    let m = &v["added_mass"];
    let g = |i: usize, j: usize| m[i][j].as_f64().unwrap();
    assert!((g(0, 0) - 1.2245831726).abs() < 1e-10, "{}", g(0, 0));
    assert!((g(0, 2) - -0.5587113437).abs() < 1e-10, "{}", g(0, 2));
    assert!((g(1, 3) - 0.5587113437).abs() < 1e-10, "{}", g(1, 3));
    assert!(v["order"].as_u64().unwrap() >= 1);
    // A fixed order is honoured and reported.
    let (_, _, v) = added_mass_json(
        "cylinders = [{x = 0, y = 0}, {x = 3, y = 0}]",
        &["--order", "12"],
    );
    assert_eq!(v["order"].as_u64(), Some(12));
}

#[test]
fn added_mass_calculator_rejects_bad_layouts() {
    for (text, needle) in [
        ("cylinders = [{x = 0, y = 0}, {x = 1.5, y = 0}]", "overlap"),
        ("cylinders = [{x = 0, y = 0, r = -1}]", "cylinders[1].r"),
        ("cylinders = [{x = 0, y = \"2*\"}]", "cylinders[1].y"),
        ("cylinders = [{x = 0, y = 0, z = 1}]", "z"),
        ("cylinders = []", "at least one"),
    ] {
        let (code, err, _) = added_mass_json(text, &[]);
        assert_eq!(code, 2, "{text}: {err}");
        assert!(
            err.contains(needle) && err.contains("layout"),
            "{text}: {err}"
        );
    }
}

#[test]
fn method_files_set_newton_options_and_reject_bad_ones() {
    let d = tmp("newton");
    let f = d.join("s.toml");
    std::fs::write(&f, GOOD).unwrap();
    let methods = d.join("methods");
    std::fs::create_dir_all(&methods).unwrap();
    let write = |name: &str, body: &str| {
        std::fs::write(methods.join(format!("{name}.toml")), body).unwrap()
    };
    write("mid", "integrator = \"implicit-midpoint\"\ndt = 0.01\n");
    write(
        "mid-loose",
        "integrator = \"implicit-midpoint\"\ndt = 0.01\nnewton_tolerance = 1e-6\n",
    );
    write(
        "mid-zero",
        "integrator = \"implicit-midpoint\"\ndt = 0.01\nnewton_max_iterations = 0\n",
    );
    write(
        "mid-typo",
        "integrator = \"implicit-midpoint\"\ndt = 0.01\nnewton_tol = 1e-6\n",
    );
    let run = |method: &str| {
        Command::new(common::bin())
            .args([
                "run",
                f.to_str().unwrap(),
                "--json",
                "--method",
                method,
                "--methods-dir",
            ])
            .arg(&methods)
            .arg("--out")
            .arg(d.join(format!("out-{method}")))
            .output()
            .unwrap()
    };
    let iters = |o: &std::process::Output| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["stats"]["newton_iterations"].as_u64().unwrap()
    };
    let (tight, loose) = (iters(&run("mid")), iters(&run("mid-loose")));
    // A residual tolerance of 1e-6 instead of round-off needs fewer iterations per step.
    assert!(
        loose < tight,
        "newton iterations: loose {loose}, default {tight}"
    );
    for (m, key) in [
        ("mid-zero", "newton_max_iterations"),
        ("mid-typo", "newton_tol"),
    ] {
        let o = run(m);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{m}: {err}");
        assert!(
            err.contains(key) && err.contains(&format!("{m}.toml")),
            "{m}: {err}"
        );
    }
}

/// `integrator = "compose"` names its base and scheme; a missing or unknown one, a base that is
/// not symmetric (Radau IIA, RK45), or `base` on another kind is bad input naming the file and
/// the key (exit 2). The same keys as flags: `--integrator compose --base gauss4 --scheme
/// triple-jump` runs.
#[test]
fn compose_method_files_name_base_and_scheme() {
    let d = tmp("compose");
    let f = d.join("s.toml");
    std::fs::write(&f, GOOD).unwrap();
    let methods = d.join("methods");
    std::fs::create_dir_all(&methods).unwrap();
    let cases = [
        ("no-base", "scheme = \"suzuki5\"", "base"),
        ("no-scheme", "base = \"gauss4\"", "scheme"),
        (
            "bad-scheme",
            "base = \"gauss4\"\nscheme = \"yoshida8\"",
            "scheme",
        ),
        (
            "radau-base",
            "base = \"radau3\"\nscheme = \"suzuki5\"",
            "base",
        ),
        ("rk45-base", "base = \"rk45\"\nscheme = \"suzuki5\"", "base"),
    ];
    for (name, keys, _) in cases {
        let body = format!("integrator = \"compose\"\ndt = 0.05\n{keys}\n");
        std::fs::write(methods.join(format!("{name}.toml")), body).unwrap();
    }
    std::fs::write(
        methods.join("stray.toml"),
        "integrator = \"gauss4\"\ndt = 0.05\nbase = \"gauss4\"\n",
    )
    .unwrap();
    let run = |args: &[&str]| {
        Command::new(common::bin())
            .args(["run", f.to_str().unwrap(), "--json", "--methods-dir"])
            .arg(&methods)
            .arg("--out")
            .arg(d.join("out"))
            .args(args)
            .output()
            .unwrap()
    };
    for (name, key) in cases.iter().map(|c| (c.0, c.2)).chain([("stray", "base")]) {
        let o = run(&["--method", name]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}.toml")) && err.contains(key),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let o = run(&[
        "--integrator",
        "compose",
        "--base",
        "gauss4",
        "--scheme",
        "triple-jump",
        "--dt",
        "0.05",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let drift = v["invariants"]["max_abs_drift"]["h"].as_f64().unwrap();
    assert!(drift < 1e-12, "triple jump of Gauss4 keeps h: {drift:e}");
}

/// `integrator = "adaptive"` (issue 23): a base that is not symmetric (radau5), unknown, or not
/// a Runge–Kutta kind, a `tol` that is ≤ 0, NaN or missing, and `tol` on another kind are bad
/// input naming the file and the key (exit 2); a good file runs and reports `dt_min`, `dt_max`.
#[test]
fn adaptive_method_files_name_base_and_tol() {
    let d = tmp("adaptive");
    let f = d.join("s.toml");
    std::fs::write(&f, GOOD).unwrap();
    let methods = d.join("methods");
    std::fs::create_dir_all(&methods).unwrap();
    let cases = [
        (
            "radau",
            "integrator = \"adaptive\"\nbase = \"radau5\"\ntol = 1e-6",
            "base",
        ),
        (
            "unknown",
            "integrator = \"adaptive\"\nbase = \"gauss5\"\ntol = 1e-6",
            "base",
        ),
        (
            "dg",
            "integrator = \"adaptive\"\nbase = \"discrete-gradient\"\ntol = 1e-6",
            "base",
        ),
        (
            "zero",
            "integrator = \"adaptive\"\nbase = \"gauss4\"\ntol = 0",
            "tol",
        ),
        (
            "negative",
            "integrator = \"adaptive\"\nbase = \"gauss4\"\ntol = -1e-6",
            "tol",
        ),
        (
            "nan",
            "integrator = \"adaptive\"\nbase = \"gauss4\"\ntol = nan",
            "tol",
        ),
        (
            "missing",
            "integrator = \"adaptive\"\nbase = \"gauss4\"",
            "tol",
        ),
        (
            "stray",
            "integrator = \"gauss4\"\ndt = 0.05\ntol = 1e-6",
            "tol",
        ),
        (
            "good",
            "integrator = \"adaptive\"\nbase = \"gauss4\"\ntol = 1e-6",
            "",
        ),
    ];
    for (name, body, _) in cases {
        std::fs::write(methods.join(format!("{name}.toml")), body).unwrap();
    }
    for (name, _, key) in cases {
        let o = Command::new(common::bin())
            .args(["run", f.to_str().unwrap(), "--json", "--t-end", "2"])
            .arg("--methods-dir")
            .arg(&methods)
            .arg("--out")
            .arg(d.join("out"))
            .args(["--method", name])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if key.is_empty() {
            assert!(o.status.success(), "{name}: {err}");
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let (lo, hi) = (&v["stats"]["dt_min"], &v["stats"]["dt_max"]);
            assert!(lo.as_f64().unwrap() <= hi.as_f64().unwrap(), "{v}");
            continue;
        }
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}.toml")) && err.contains(key),
            "{name}: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}
