//! Butcher tableaux as method files (`integrator = "explicit-rk"` / `"implicit-rk"`,
//! docs/methods.md "Tableau files"), through the command line: bad input exits 2 naming the file
//! and the key; a false order claim names the first failing tree and its residual; the example
//! files run end to end with the orders theory gives; a Gauss tableau file reproduces the
//! built-in `gauss4`; `run --json` reports the method's properties.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-tab-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `hydroring run validation/figures/fig02.toml --t-end T --json --method M ARGS…`.
fn run(dir: &Path, method: &str, t_end: &str, args: &[&str]) -> Output {
    Command::new(common::bin())
        .arg("run")
        .arg(root().join("validation/figures/fig02.toml"))
        .args(["--t-end", t_end, "--json", "--method", method, "--out"])
        .arg(dir.join("out"))
        .args(args)
        .output()
        .unwrap()
}

fn json(o: &Output) -> serde_json::Value {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    serde_json::from_slice(&o.stdout).unwrap()
}

fn example(name: &str) -> String {
    root()
        .join("examples/methods")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

const RK4: &str = "integrator = \"explicit-rk\"\nc = [0, \"1/2\", \"1/2\", 1]\n\
                   a = [[], [\"1/2\"], [0, \"1/2\"], [0, 0, 1]]\nb = [\"1/6\", \"1/3\", \"1/3\", \"1/6\"]\n";
const HEUN_IMPLICIT: &str = "integrator = \"implicit-rk\"\nc = [0, 1]\na = [[0, 0], [1, 0]]\n\
                             b = [0.5, 0.5]\ndt = 0.01\n";
const PAIR: &str = "integrator = \"explicit-rk\"\nc = [0, 1]\na = [[], [1]]\nb = [0.5, 0.5]\n\
                    order = 2\n";

/// Every kind of bad tableau input is exit status 2 naming the file and the key, never a panic.
#[test]
fn bad_tableau_files_exit_2_naming_file_and_key() {
    let d = tmp("bad");
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "ragged",
            format!("{RK4}order = 4\ndt = 0.1\n")
                .replace("[0, \"1/2\"], [0, 0, 1]", "[0], [0, 0, 1]"),
            "a",
            "ragged: row 3 has 1 entries, expected 2",
        ),
        (
            "non-square",
            HEUN_IMPLICIT.replace("[1, 0]]", "[1]]") + "order = 2\n",
            "a",
            "square",
        ),
        (
            "not-lower",
            format!("{PAIR}dt = 0.1\n").replace("a = [[], [1]]", "a = [[0, 0], [0.5, 0.5]]"),
            "a",
            "strictly lower",
        ),
        (
            "short-c",
            format!("{RK4}order = 4\ndt = 0.1\n")
                .replace("c = [0, \"1/2\", \"1/2\", 1]", "c = [0, 0.5, 0.5]"),
            "c",
            "expected 4",
        ),
        (
            "row-sum",
            format!("{RK4}order = 4\ndt = 0.1\n")
                .replace("c = [0, \"1/2\", \"1/2\", 1]", "c = [0, 0.5, 0.4, 1]"),
            "c",
            "row sum",
        ),
        (
            "short-b-hat",
            format!("{PAIR}b_hat = [1]\nembedded_order = 1\n"),
            "b_hat",
            "expected 2",
        ),
        (
            "b-hat-alone",
            format!("{PAIR}b_hat = [1, 0]\n"),
            "embedded_order",
            "required with b_hat",
        ),
        (
            "order-alone",
            format!("{PAIR}embedded_order = 1\ndt = 0.1\n"),
            "embedded_order",
            "only with b_hat",
        ),
        ("no-dt", PAIR.to_string(), "dt", "required"),
        (
            "fixed-rtol",
            format!("{PAIR}dt = 0.1\nrtol = 1e-8\n"),
            "rtol",
            "embedded pair",
        ),
        ("no-order", format!("{RK4}dt = 0.1\n"), "order", "required"),
        (
            "no-a",
            format!("{PAIR}dt = 0.1\n").replace("a = [[], [1]]\n", ""),
            "a",
            "required",
        ),
        (
            "syntax",
            format!("{RK4}order = 4\ndt = 0.1\n").replace("\"1/3\", \"1/3\"", "\"1/3\", \"1/\""),
            "b",
            "does not evaluate",
        ),
        (
            "unknown-fn",
            format!("{RK4}order = 4\ndt = 0.1\n")
                .replace("\"1/3\", \"1/3\"", "\"1/3\", \"cbrt(1)\""),
            "b",
            "does not evaluate",
        ),
        (
            "nan",
            format!("{RK4}order = 4\ndt = 0.1\n")
                .replace("\"1/3\", \"1/3\"", "\"1/3\", \"sqrt(-1)\""),
            "b",
            "not finite",
        ),
        (
            "infinite",
            format!("{RK4}order = 4\ndt = 0.1\n").replace("c = [0,", "c = [\"1/0\","),
            "c",
            "not finite",
        ),
        (
            "boolean",
            format!("{PAIR}dt = 0.1\n").replace("b = [0.5, 0.5]", "b = [true, 0.5]"),
            "b",
            "a number or an expression string",
        ),
        (
            "b-hat-implicit",
            HEUN_IMPLICIT.to_string() + "order = 2\nb_hat = [1, 0]\n",
            "b_hat",
            "explicit-rk",
        ),
        (
            "stray-b",
            "integrator = \"gauss4\"\ndt = 0.01\nb = [0.5, 0.5]\n".into(),
            "b",
            "tableau file",
        ),
        (
            "false-embedded",
            read(&example("dopri5")).replace("embedded_order = 4", "embedded_order = 5"),
            "embedded_order",
            // Σ b̂_i c_i⁴ − 1/5 = −71/270000 (exact fractions).
            "order-5 condition of tree [τ⁴] fails: Σ b_i Φ_i − 1/γ = -2.630e-4",
        ),
    ];
    for (name, body, key, reason) in &cases {
        let f = d.join(format!("{name}.toml"));
        std::fs::write(&f, body).unwrap();
        let o = run(&d, f.to_str().unwrap(), "0.1", &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(&format!("{name}.toml")),
            "{name}: file not named: {err}"
        );
        assert!(
            err.contains(key) && err.contains(reason),
            "{name}: lacks {key:?}, {reason:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap()
}

/// A false `order` names the first failing condition: classical RK4 claimed of order 5 fails
/// at the bushy tree `[τ⁴]`, `Σ b_i c_i⁴ − 1/5 = 5/24 − 1/5 = 1/120 ≈ 8.333e-3`; Heun's
/// method claimed of order 3 (as an implicit-rk file) at `[τ²]`, `1/2 − 1/3 ≈ 1.667e-1`.
#[test]
fn false_order_names_the_first_failing_tree() {
    let d = tmp("order");
    for (name, body, tree, residual) in [
        (
            "rk4-5",
            format!("{RK4}order = 5\ndt = 0.1\n"),
            "tree [τ⁴]",
            "8.333e-3",
        ),
        (
            "heun-3",
            HEUN_IMPLICIT.to_string() + "order = 3\n",
            "tree [τ²]",
            "1.667e-1",
        ),
    ] {
        let f = d.join(format!("{name}.toml"));
        std::fs::write(&f, body).unwrap();
        let o = run(&d, f.to_str().unwrap(), "0.1", &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        for needle in [&format!("{name}.toml"), "order", tree, residual] {
            assert!(err.contains(needle), "{name}: lacks {needle:?}: {err}");
        }
    }
    // The true claims run.
    std::fs::write(
        d.join("heun-2.toml"),
        HEUN_IMPLICIT.to_string() + "order = 2\n",
    )
    .unwrap();
    json(&run(
        &d,
        d.join("heun-2.toml").to_str().unwrap(),
        "0.1",
        &[],
    ));
}

/// `max_i |q_i − r_i|` of the final coordinates.
fn q_distance(a: &serde_json::Value, b: &serde_json::Value) -> f64 {
    let q = |v: &serde_json::Value| -> Vec<f64> {
        v["final"]["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    q(a).iter()
        .zip(q(b))
        .fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// The example files end to end (fig. 2 to t = 2): the final-state error of RK4 at a fixed step
/// falls as `dt⁴` (16× per halving), those of Dormand–Prince 5(4) and of Tsitouras 5(4) (diffsol's
/// coefficients) at a fixed step as `dt⁵` (32×), against DOP853 at rtol = 1e-13; Dormand–Prince
/// under error control reaches its tolerance.
#[test]
fn example_tableaux_converge_at_their_orders() {
    let d = tmp("converge");
    let reference = json(&run(
        &d,
        "dop853",
        "2",
        &["--rtol", "1e-13", "--atol", "1e-15"],
    ));
    for (name, order, dts) in [
        ("rk4", 4.0, ["0.1", "0.05"]),
        ("dopri5", 5.0, ["0.1", "0.05"]),
        ("tsit45-core", 5.0, ["0.05", "0.025"]),
    ] {
        let e: Vec<f64> = dts
            .iter()
            .map(|dt| {
                q_distance(
                    &json(&run(&d, &example(name), "2", &["--dt", dt])),
                    &reference,
                )
            })
            .collect();
        let observed = (e[0] / e[1]).log2();
        eprintln!("{name}: errors {e:?}, observed order {observed:.2}");
        assert!(
            (observed - order).abs() < 0.3,
            "{name}: order {observed} ≠ {order}"
        );
    }
    let adaptive = json(&run(&d, &example("dopri5"), "2", &[]));
    let e = q_distance(&adaptive, &reference);
    assert!(e < 1e-7 && e > 1e-13, "dopri5 at rtol 1e-10: error {e:e}");
    assert!(adaptive["stats"]["rejected"].as_u64().is_some());
}

/// The 2-stage Gauss tableau file (closed-form entries, evaluated in double precision) gives the
/// same final state as the built-in `gauss4` (coefficients by collocation) at the same step,
/// to 1e-13.
#[test]
fn gauss_tableau_file_matches_built_in_gauss4() {
    let d = tmp("gauss");
    let file = json(&run(&d, &example("gauss4-tableau"), "2", &[]));
    let built_in = json(&run(&d, "gauss4", "2", &["--dt", "0.01"]));
    let e = q_distance(&file, &built_in);
    eprintln!("gauss4 file vs built-in: {e:e}");
    assert!(e <= 1e-13, "{e:e}");
}

/// `method.properties` of `run --json`: the tableau's order, symplecticity, stiff accuracy,
/// explicitness and first-same-as-last as theory gives them (Gauss: symplectic, not stiffly
/// accurate; Radau IIA: stiffly accurate, not symplectic; RK4: explicit, none of the others;
/// Dormand–Prince and DOP853: explicit, FSAL).
#[test]
fn run_json_reports_method_properties() {
    let d = tmp("props");
    let props = |method: &str, args: &[&str]| {
        let v = json(&run(&d, method, "0.1", args));
        let p = &v["method"]["properties"];
        let b = |k: &str| p[k].as_bool();
        (
            p["order"].as_u64(),
            b("symplectic"),
            b("stiffly_accurate"),
            b("explicit"),
            b("fsal"),
        )
    };
    let (t, f) = (Some(true), Some(false));
    assert_eq!(props(&example("rk4"), &[]), (Some(4), f, f, t, f));
    assert_eq!(props(&example("dopri5"), &[]), (Some(5), f, t, t, t));
    assert_eq!(
        props(&example("gauss4-tableau"), &[]),
        (Some(4), t, f, f, f)
    );
    assert_eq!(props("gauss4", &["--dt", "0.01"]), (Some(4), t, f, f, f));
    assert_eq!(props("radau5", &[]), (Some(5), f, t, f, f));
    assert_eq!(props("dop853", &[]), (Some(8), f, t, t, t));
    assert_eq!(props("verner98", &[]), (Some(9), f, t, t, t));
    // A method without a tableau: what is known, no tableau keys.
    assert_eq!(props("variational", &[]), (Some(2), t, None, f, None));
    assert_eq!(props("triple-jump", &[]), (Some(4), t, None, f, None));
}

fn hydroring(args: &[&str]) -> Output {
    Command::new(common::bin()).args(args).output().unwrap()
}

/// Standard output and error of a successful command.
fn ok(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    String::from_utf8_lossy(&o.stdout).into_owned() + &err
}

/// A tableau file runs where a method file does: a sweep's `[method] file`, a gate's `method`
/// given as a path (RK4 keeps the linear invariant `p_x` to round-off, as every Runge–Kutta
/// method), and `report --methods DIR`.
#[test]
fn tableau_files_run_through_sweep_gate_and_report() {
    let d = tmp("harness");
    let (r, rk4) = (root().display().to_string(), example("rk4"));
    let sweep = d.join("sweep.toml");
    std::fs::write(
        &sweep,
        format!(
            "title = \"rk4 over dt\"\nscenario = \"{r}/validation/sweeps/fig05-short.toml\"\n\
             measures = [\"max_energy_error\"]\n[method]\nfile = \"{rk4}\"\n\
             [axes]\n\"method.dt\" = [0.04, 0.02]\n"
        ),
    )
    .unwrap();
    let out = d.join("sweep-out");
    ok(&hydroring(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let csv = std::fs::read_to_string(out.join("points.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.contains(",ok,")).count(),
        2,
        "{csv}"
    );

    let gates = d.join("gates.toml");
    std::fs::write(
        &gates,
        format!(
            "[regression]\nfactor = 2.0\nfloor = 1e-13\ncost_factor = 1.25\n[[gate]]\n\
             id = \"fig07-rk4\"\nscenario = \"{r}/validation/figures/fig07.toml\"\n\
             method = \"{rk4}\"\nt_end = 2\ntheory = \"p_x linear invariant\"\n\
             [gate.max]\npx = 1e-12\n"
        ),
    )
    .unwrap();
    let baselines = d.join("baselines.toml");
    let gate = |extra: &[&str]| {
        let mut a = vec!["gate", "--gates", gates.to_str().unwrap(), "--baselines"];
        a.push(baselines.to_str().unwrap());
        a.extend(extra);
        hydroring(&a)
    };
    ok(&gate(&["--bless"]));
    assert!(ok(&gate(&[])).contains("0 violations"));

    let (sc, me) = (d.join("scenarios"), d.join("methods"));
    std::fs::create_dir_all(&sc).unwrap();
    std::fs::create_dir_all(&me).unwrap();
    std::fs::copy(
        root().join("validation/figures/fig02.toml"),
        sc.join("fig02.toml"),
    )
    .unwrap();
    std::fs::copy(root().join("methods/rk45.toml"), me.join("rk45.toml")).unwrap();
    for m in ["rk4", "dopri5", "gauss4-tableau"] {
        std::fs::copy(example(m), me.join(format!("{m}.toml"))).unwrap();
    }
    let rep = d.join("report");
    let args = [
        "report",
        "--quick",
        "--scenarios",
        sc.to_str().unwrap(),
        "--methods",
    ];
    let mut args = args.to_vec();
    args.extend([me.to_str().unwrap(), "--out", rep.to_str().unwrap()]);
    assert!(ok(&hydroring(&args)).contains("0 failed"));
    let index = std::fs::read_to_string(rep.join("index.md")).unwrap();
    for m in ["rk4", "dopri5", "gauss4-tableau"] {
        assert!(index.contains(m), "report lacks {m}");
    }
}
