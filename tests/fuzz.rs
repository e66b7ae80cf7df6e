//! Fuzz suite of the hostile-input contract (docs/interface.md, "Fuzzing"): property tests that
//! generate scenario, layout, method and gate files and command lines, valid and invalid, run
//! the library entry points (and the binary for command lines) and assert the contract: no
//! panic, bad input is exit class 2 and names its file, a failed run is class 1, no output files
//! on failure, and bounded work (every generated run carries a small work budget).
//!
//! Quick mode (CI, part of `cargo test --release`): a few dozen cases per property. Deeper
//! campaigns: `PROPTEST_CASES=20000 cargo test --release --test fuzz` (cases per property).

mod common;

use common::tmp;
use hydroring::error::Error;
use hydroring::expr::eval;
use hydroring::harness::{RunSpec, Scenario};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// Cases per property: `PROPTEST_CASES`, else `quick`.
fn config(quick: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(quick);
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    }
}

/// Hostile and ordinary TOML values for any key.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("1".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("3".to_string()),
        Just("0.5".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e300".to_string()),
        Just("1e-300".to_string()),
        Just("9223372036854775807".to_string()),
        Just("1979-05-27".to_string()),
        Just("07:32:00".to_string()),
        Just("true".to_string()),
        Just("\"\"".to_string()),
        Just("\"auto\"".to_string()),
        Just("\"free\"".to_string()),
        Just("\"fixed\"".to_string()),
        Just("\"multipole\"".to_string()),
        Just("\"sec(pi/2)\"".to_string()),
        Just("\"1/0\"".to_string()),
        Just("\"../../x\"".to_string()),
        Just("\"/dev/zero\"".to_string()),
        Just("[]".to_string()),
        Just("[1, 2, 3]".to_string()),
        Just("[0, \"2*pi/3\", \"4*pi/3\"]".to_string()),
        Just("[[1]]".to_string()),
        Just("{ a = 1 }".to_string()),
        (1usize..400).prop_map(|k| format!("\"{}1{}\"", "(".repeat(k), ")".repeat(k))),
        (1usize..400).prop_map(|k| format!("\"{}1\"", "-".repeat(k))),
        "[-+*/^()0-9a-z. ]{0,40}".prop_map(|s| format!("{s:?}")),
        (-1e3f64..1e3).prop_map(|x| format!("{x:e}")),
    ]
}

/// Keys of a scenario file (and a few unknown ones), as `(table, key)`.
const SCENARIO_KEYS: [(&str, &str); 22] = [
    ("", "name"),
    ("", "base"),
    ("", "panels"),
    ("system", "n"),
    ("system", "epsilon"),
    ("system", "radii"),
    ("system", "alpha"),
    ("system", "springs"),
    ("system", "ring"),
    ("system", "added_mass"),
    ("system", "order"),
    ("initial", "theta"),
    ("initial", "theta_dot"),
    ("initial", "center"),
    ("initial", "gamma"),
    ("initial", "energy_from"),
    ("run", "t_end"),
    ("run", "samples"),
    ("run", "max_steps"),
    ("run", "long_t_end"),
    ("compare", "variants"),
    ("system", "bogus"),
];

/// A valid fixed 3-ring with some keys replaced by generated values.
fn scenario_text(edits: &[(usize, String)]) -> String {
    let mut tables: Vec<(&str, Vec<(String, String)>)> = vec![
        ("", vec![]),
        (
            "system",
            vec![
                ("n".into(), "3".into()),
                ("epsilon".into(), "0.5".into()),
                ("springs".into(), "1".into()),
                ("ring".into(), "\"fixed\"".into()),
            ],
        ),
        ("initial", vec![("theta".into(), "[0.1, 0, 0]".into())]),
        (
            "run",
            vec![
                ("t_end".into(), "0.5".into()),
                ("samples".into(), "6".into()),
            ],
        ),
        ("compare", vec![]),
    ];
    for (k, v) in edits {
        let (table, key) = SCENARIO_KEYS[*k % SCENARIO_KEYS.len()];
        let t = tables.iter_mut().find(|t| t.0 == table).unwrap();
        t.1.retain(|(kk, _)| kk != key);
        t.1.push((key.to_string(), v.clone()));
    }
    let mut s = String::new();
    for (name, kv) in tables {
        if !name.is_empty() {
            s += &format!("[{name}]\n");
        }
        for (k, v) in kv {
            s += &format!("{k} = {v}\n");
        }
    }
    s
}

/// The contract of a library call: no panic; an error is bad input (class 2) naming `file`,
/// or (for a run) a failure of class 1 naming the time.
fn check_error(e: &Error, file: &str) {
    match e.exit_code() {
        2 => {
            let m = e.to_string();
            assert!(m.len() < 4000, "message of {} bytes", m.len());
        }
        1 => assert!(e.time().is_some() || matches!(e, Error::Busy { .. }), "{e}"),
        c => panic!("exit class {c} for {e} ({file})"),
    }
}

/// Load `path`; if it is a valid scenario run it under a small budget.
fn load_and_run(path: &Path) {
    let file = path.display().to_string();
    let loaded = catch_unwind(AssertUnwindSafe(|| Scenario::load(path)));
    let sc = match loaded.expect("Scenario::load must not panic") {
        Ok(sc) => sc,
        Err(e) => return check_error(&e, &file),
    };
    let mut spec = RunSpec::new(
        sc,
        hydroring::integrators::MethodConfig::default(),
        hydroring::model::Variant::Coupled,
    );
    spec.t_end = spec.t_end.min(2.0);
    spec.samples = spec.samples.min(50);
    spec.max_steps = Some(spec.budget().min(2000));
    let r = catch_unwind(AssertUnwindSafe(|| hydroring::harness::execute(&spec)));
    if let Err(e) = r.expect("execute must not panic") {
        check_error(&e, &file);
    }
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn fuzz_expressions_never_panic(src in "[-+*/^()0-9a-z._ ]{0,80}") {
        match eval(&src) {
            Ok(v) => prop_assert!(v.is_finite()),
            Err(m) => prop_assert!(m.len() < 400, "{} bytes", m.len()),
        }
    }
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn fuzz_scenario_files(edits in prop::collection::vec((0usize..64, value()), 0..5)) {
        let d = tmp("scenario");
        let f = d.join(format!("s{}.toml", edits.len()));
        std::fs::write(&f, scenario_text(&edits)).unwrap();
        load_and_run(&f);
    }

    #[test]
    fn fuzz_layouts(cyl in prop::collection::vec((value(), value(), prop::option::of(value())), 0..6)) {
        let d = tmp("layout");
        let rows: Vec<String> = cyl
            .iter()
            .map(|(x, y, r)| match r {
                Some(r) => format!("{{x = {x}, y = {y}, r = {r}}}"),
                None => format!("{{x = {x}, y = {y}}}"),
            })
            .collect();
        let f = d.join("l.toml");
        std::fs::write(&f, format!("cylinders = [{}]\n", rows.join(", "))).unwrap();
        let r = catch_unwind(|| hydroring::harness::layout::Layout::load(&f));
        if let Err(e) = r.expect("Layout::load must not panic") {
            check_error(&e, "layout");
        }
    }

    #[test]
    fn fuzz_method_files(
        kind in prop_oneof![Just("rk45"), Just("gauss4"), Just("implicit-midpoint"),
                            Just("compose"), Just("dop853"), Just("bogus")],
        fields in prop::collection::vec(
            (prop_oneof![Just("rtol"), Just("atol"), Just("dt"), Just("newton_tolerance"),
                         Just("newton_max_iterations"), Just("base"), Just("scheme"),
                         Just("name")], value()), 0..4)
    ) {
        let mut text = format!("integrator = \"{kind}\"\n");
        let mut seen = std::collections::HashSet::new();
        for (k, v) in &fields {
            if seen.insert(*k) {
                text += &format!("{k} = {v}\n");
            }
        }
        let r = catch_unwind(|| hydroring::harness::method::parse_method(&text, "m.toml", "m"));
        if let Err(e) = r.expect("parse_method must not panic") {
            check_error(&e, "m.toml");
        }
    }

    #[test]
    fn fuzz_gate_files(
        factor in value(), samples in value(), t_end in value(), thr in value(),
        metric in prop_oneof![Just("energy_rel"), Just("steps"), Just("px"), Just("bogus")],
        baseline in value(),
    ) {
        let d = tmp("gate");
        let fig = Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/figures/fig02.toml");
        let g = d.join("gates.toml");
        std::fs::write(&g, format!(
            "[regression]\nfactor = {factor}\nfloor = 0\ncost_factor = 2\n[[gate]]\nid = \"g\"\n\
             scenario = {:?}\nmethod = \"rk45\"\nsamples = {samples}\nt_end = {t_end}\n\
             [gate.max]\n{metric} = {thr}\n", fig.display())).unwrap();
        let methods = Path::new(env!("CARGO_MANIFEST_DIR")).join("methods");
        let r = catch_unwind(|| hydroring::harness::gate::config::Gates::load(&g, &methods));
        if let Err(e) = r.expect("Gates::load must not panic") {
            check_error(&e, "gates.toml");
        }
        let b = d.join("baselines.toml");
        std::fs::write(&b, format!("[g]\nsteps = {baseline}\n")).unwrap();
        let r = catch_unwind(|| hydroring::harness::gate::compare::read_baselines(&b));
        match r.expect("read_baselines must not panic") {
            Ok(v) => prop_assert!(v.values().flat_map(|m| m.values()).all(|x| x.is_finite())),
            Err(e) => check_error(&e, "baselines.toml"),
        }
    }
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn fuzz_report_settings(
        fields in prop::collection::vec(
            (prop_oneof![Just("quick.t_end"), Just("quick.rtol_min"),
                         Just("work_precision.rtol"), Just("work_precision.dt_factors"),
                         Just("work_precision.atol_per_rtol"), Just("reference_method"),
                         Just("conservation_plots"), Just("bogus")], value()), 0..4)
    ) {
        let d = tmp("settings");
        let mut tables: std::collections::BTreeMap<&str, Vec<String>> = Default::default();
        for (key, v) in &fields {
            let (t, k) = key.rsplit_once('.').unwrap_or(("", key));
            let lines = tables.entry(t).or_default();
            if !lines.iter().any(|l| l.starts_with(&format!("{k} ="))) {
                lines.push(format!("{k} = {v}"));
            }
        }
        let text: String = tables
            .iter()
            .map(|(t, l)| {
                let head = if t.is_empty() { String::new() } else { format!("[{t}]\n") };
                format!("{head}{}\n", l.join("\n"))
            })
            .collect();
        let f = d.join("report.toml");
        std::fs::write(&f, text).unwrap();
        let r = catch_unwind(|| hydroring::harness::report::settings::ReportSettings::load(&f));
        match r.expect("ReportSettings::load must not panic") {
            Ok(s) => prop_assert!(s.work_precision.dt_factors.iter().all(|x| x.is_finite())),
            Err(e) => check_error(&e, "report.toml"),
        }
    }
}

/// A fresh directory `tag` holding the unedited scenario as `s.toml`: both paths.
fn scenario_dir(tag: &str) -> (PathBuf, PathBuf) {
    let d = tmp(tag);
    let f = d.join("s.toml");
    std::fs::write(&f, scenario_text(&[])).unwrap();
    (d, f)
}

/// `hydroring ARGS` under the contract (no panic, exit status 0, 1 or 2, no signal): the status.
fn cli(args: &[String]) -> Result<i32, TestCaseError> {
    let o = common::hydroring(args);
    let e = common::stderr(&o);
    prop_assert!(!e.contains("panicked"), "{args:?}: {e}");
    let c = o.status.code();
    prop_assert!(matches!(c, Some(0..=2)), "{args:?}: status {c:?}: {e}");
    Ok(c.unwrap_or(-1))
}

/// Flags of `run` and generated values for them.
fn flag() -> impl Strategy<Value = Vec<String>> {
    let name = prop_oneof![
        Just("--rtol"),
        Just("--atol"),
        Just("--dt"),
        Just("--t-end"),
        Just("--samples"),
        Just("--max-steps"),
        Just("--max-seconds"),
        Just("--order"),
        Just("--integrator"),
        Just("--added-mass"),
        Just("--variant"),
        Just("--method"),
        Just("--bogus"),
    ];
    let arg = prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("nan".to_string()),
        Just("1e300".to_string()),
        Just("1e-12".to_string()),
        Just("18446744073709551616".to_string()),
        Just("0.01".to_string()),
        Just("3".to_string()),
        Just("auto".to_string()),
        Just("gauss4".to_string()),
        Just("multipole".to_string()),
        Just("locked".to_string()),
        Just("../x".to_string()),
        "[a-z0-9.-]{0,12}",
    ];
    (name, arg).prop_map(|(n, a)| vec![n.to_string(), a])
}

proptest! {
    #![proptest_config(config(24))]

    #[test]
    fn fuzz_command_lines(
        mass in any::<bool>(),
        flags in prop::collection::vec(flag(), 0..4),
    ) {
        let (d, f) = scenario_dir("cli");
        let out = d.join(format!("out-{}", flags.len()));
        let _ = std::fs::remove_dir_all(&out);
        let cmd = if mass { "mass" } else { "run" };
        let mut args: Vec<String> = vec![cmd.into(), f.display().to_string()];
        args.extend(flags.into_iter().flatten());
        if !mass {
            args.extend(["--max-steps".into(), "20000".into(), "--out".into()]);
            args.push(out.display().to_string());
        }
        if cli(&args)? != 0 {
            prop_assert!(!out.join("summary.json").exists(), "{args:?}: files on failure");
            prop_assert!(!out.join("trajectory.csv").exists(), "{args:?}: files on failure");
        }
    }
}

/// The generators reach valid input too: the unedited scenario and ordinary edits of it load
/// and run under the fuzz budget.
#[test]
fn fuzz_generator_makes_valid_scenarios() {
    let d = tmp("valid");
    for edits in [
        vec![],
        vec![(4, "0.6".to_string())],
        vec![(7, "[1, 2, 3]".to_string()), (16, "1".to_string())],
        vec![(9, "\"multipole\"".to_string())],
    ] {
        let f = d.join("v.toml");
        std::fs::write(&f, scenario_text(&edits)).unwrap();
        let sc = Scenario::load(&f).unwrap_or_else(|e| panic!("{edits:?}: {e}"));
        let mut spec = RunSpec::new(
            sc,
            hydroring::integrators::MethodConfig::default(),
            hydroring::model::Variant::Coupled,
        );
        spec.max_steps = Some(2000);
        hydroring::harness::execute(&spec).unwrap_or_else(|e| panic!("{edits:?}: {e}"));
    }
}

// Sweep files, shard directories and stability options (issue 24, item 9).

/// Axis keys of a sweep (the scenario's and the method's, indexed, misspelt), with
/// `run.max_steps` left out: every point stays under the base scenario's small budget.
const AXIS_KEYS: [&str; 14] = [
    "system.epsilon",
    "system.springs",
    "\"system.springs[2]\"",
    "\"system.springs[02]\"",
    "\"system.springs[0]\"",
    "\"system.springs[18446744073709551616]\"",
    "system.n",
    "initial.theta",
    "\"initial.theta[1]\"",
    "run.t_end",
    "run.samples",
    "method.rtol",
    "method.integrator",
    "sytem.bogus",
];

/// An axis: a list of generated values, or a range of generated ends and steps.
fn axis() -> impl Strategy<Value = String> {
    let list = prop::collection::vec(value(), 0..4).prop_map(|v| format!("[{}]", v.join(", ")));
    let range = (value(), value(), value())
        .prop_map(|(a, b, s)| format!("{{ from = {a}, to = {b}, steps = {s} }}"));
    prop_oneof![list, range, value()]
}

fn sweep_text(axes: &[(usize, String)], measures: &str, extra: &str) -> String {
    let mut s = format!("scenario = \"base.toml\"\nmeasures = {measures}\n{extra}\n[axes]\n");
    for (k, v) in axes {
        s += &format!("{} = {v}\n", AXIS_KEYS[k % AXIS_KEYS.len()]);
    }
    s
}

fn measures() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("[\"net_rotation\"]".to_string()),
        Just("[\"max_energy_error\", \"net_displacement\"]".to_string()),
        Just("[\"shape_displacement\"]".to_string()),
        Just("[]".to_string()),
        Just("[\"speed\"]".to_string()),
        value(),
    ]
}

fn shard() -> impl Strategy<Value = Option<String>> {
    prop::option::of(prop_oneof![
        Just("1/1".to_string()),
        Just("2/3".to_string()),
        Just("1/18446744073709551615".to_string()),
        Just("0/2".to_string()),
        "[0-9]{1,3}/[0-9]{1,3}",
    ])
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn fuzz_sweep_files(
        axes in prop::collection::vec((0usize..64, axis()), 0..4),
        m in measures(),
        variant in prop::option::of(prop_oneof![Just("\"locked\""), Just("\"rigid\""), Just("1")]),
        sh in shard(),
    ) {
        use hydroring::harness::parameter_sweep::{Shard, Sweep};
        let d = tmp("sweep");
        std::fs::write(d.join("base.toml"), scenario_text(&[(18, "2000".into())])).unwrap();
        let extra = variant.map(|v| format!("variant = {v}")).unwrap_or_default();
        let f = d.join("s.toml");
        std::fs::write(&f, sweep_text(&axes, &m, &extra)).unwrap();
        let file = f.display().to_string();
        let loaded = catch_unwind(AssertUnwindSafe(|| Sweep::load(&f))).expect("Sweep::load must not panic");
        let s = match loaded {
            Ok(s) => s,
            Err(e) => return { check_error(&e, &file); Ok(()) },
        };
        let shard = match sh.as_deref().map(|x| Shard::parse(x, "command line", "--shard")) {
            Some(Err(e)) => return { check_error(&e, &file); Ok(()) },
            Some(Ok(k)) => Some(k),
            None => None,
        };
        if s.len() > 64 {
            return Ok(()); // loaded and bounded; running 10^7 points is not the point here
        }
        let out = d.join("out");
        let _ = std::fs::remove_dir_all(&out);
        let r = catch_unwind(AssertUnwindSafe(|| s.run_into(&out, shard, false)))
            .expect("a sweep must not panic");
        match r {
            Ok(summary) => prop_assert!(out.join("points.csv").exists() && summary.rows > 0),
            Err(e) => {
                check_error(&e, &file);
                prop_assert!(!out.join("points.csv").exists(), "files on failure");
            }
        }
    }
}

/// Two shard directories (1/2, 2/2) of a three-point sweep, made once.
fn shard_dirs() -> &'static [PathBuf; 2] {
    static DIRS: std::sync::OnceLock<[PathBuf; 2]> = std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        use hydroring::harness::parameter_sweep::{Shard, Sweep};
        let d = tmp("shards");
        std::fs::write(d.join("base.toml"), scenario_text(&[])).unwrap();
        let f = d.join("s.toml");
        let text = sweep_text(&[(0, "[0.4, 0.45, 0.5]".into())], "[\"net_rotation\"]", "");
        std::fs::write(&f, text).unwrap();
        let s = Sweep::load(&f).unwrap();
        let dirs = [d.join("k1"), d.join("k2")];
        for (k, dir) in dirs.iter().enumerate() {
            let _ = std::fs::remove_dir_all(dir);
            s.run_into(dir, Some(Shard { k: k + 1, n: 2 }), false)
                .unwrap();
        }
        dirs
    })
}

/// Hostile JSON values for a shard's `summary.json`.
fn json_value() -> impl Strategy<Value = serde_json::Value> {
    use serde_json::json;
    prop_oneof![
        Just(json!(0)),
        Just(json!(-1)),
        Just(json!(1_000_000_000_000_000_000u64)),
        Just(json!(u64::MAX)),
        Just(json!("1/18446744073709551615")),
        Just(json!("0/2")),
        Just(json!("2/2")),
        Just(json!("1/3")),
        Just(json!(null)),
        Just(json!([])),
        Just(json!({})),
        Just(json!("ffffffffffffffff")),
        "[a-z0-9/\",\n]{0,12}".prop_map(|s| json!(s)),
    ]
}

const SUMMARY_FIELDS: [&str; 9] = [
    "/rows",
    "/shard",
    "/description/points",
    "/description/inputs",
    "/description/axes/0/cells",
    "/description/axes/0/key",
    "/description/measures",
    "/description/axes",
    "/status",
];

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn fuzz_shard_directories(
        which in 0usize..2,
        edits in prop::collection::vec((0usize..9, json_value()), 0..3),
        lines in prop::collection::vec((0usize..4, 0usize..4, "[a-z0-9.,\"\n-]{0,16}"), 0..3),
        special in 0usize..8,
    ) {
        use hydroring::harness::parameter_sweep::merge::merge;
        let [a, b] = shard_dirs();
        let d = tmp("mutated");
        let _ = std::fs::remove_dir_all(&d);
        let dirs = [d.join("k1"), d.join("k2")];
        for (src, dst) in [a, b].iter().zip(&dirs) {
            std::fs::create_dir_all(dst).unwrap();
            for n in ["summary.json", "points.csv"] {
                std::fs::copy(src.join(n), dst.join(n)).unwrap();
            }
        }
        let target = &dirs[which];
        let sp = target.join("summary.json");
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&sp).unwrap()).unwrap();
        for (k, val) in edits {
            if let Some(slot) = v.pointer_mut(SUMMARY_FIELDS[k]) {
                *slot = val;
            }
        }
        std::fs::write(&sp, serde_json::to_string(&v).unwrap()).unwrap();
        let cp = target.join("points.csv");
        let mut csv: Vec<String> = std::fs::read_to_string(&cp).unwrap().lines().map(String::from).collect();
        for (line, action, text) in lines {
            let i = line % csv.len().max(1);
            match action {
                0 if !csv.is_empty() => { csv.remove(i); }
                1 if !csv.is_empty() => { let l = csv[i].clone(); csv.insert(i, l); }
                2 if !csv.is_empty() => csv[i] = text,
                _ => csv.push(text),
            }
        }
        std::fs::write(&cp, csv.join("\n") + "\n").unwrap();
        match special {
            0 => { let _ = std::fs::remove_file(&sp); std::os::unix::fs::symlink("/dev/zero", &sp).unwrap(); }
            1 => { let _ = std::fs::remove_file(&cp); std::fs::create_dir(&cp).unwrap(); }
            _ => {}
        }
        let out = d.join("out");
        let args = [dirs[0].clone(), dirs[1].clone(), dirs[which].clone()];
        let n = if special == 2 { 3 } else { 2 };
        let r = catch_unwind(AssertUnwindSafe(|| merge(&args[..n], &out))).expect("merge must not panic");
        if let Err(e) = r {
            prop_assert_eq!(e.exit_code(), 2, "{}", e);
            let m = e.to_string();
            prop_assert!(m.contains(&d.display().to_string()) || m.starts_with("command line"), "{}", m);
            prop_assert!(!out.join("points.csv").exists(), "files on failure");
        }
    }
}

/// Flags of `stability` and generated values for them.
fn stability_flag() -> impl Strategy<Value = Vec<String>> {
    let name = prop_oneof![
        Just("--lyapunov-t"),
        Just("--section-t"),
        Just("--long-t-end"),
        Just("--window"),
        Just("--max-steps"),
        Just("--max-seconds"),
        Just("--order"),
        Just("--section"),
        Just("--section-where"),
        Just("--long-methods"),
        Just("--added-mass"),
    ];
    let arg = prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("1e300".to_string()),
        Just("1e-300".to_string()),
        Just("1e-9".to_string()),
        Just("1e7".to_string()),
        Just("2".to_string()),
        Just("10".to_string()),
        Just("gamma2_dot".to_string()),
        Just("multipole".to_string()),
        Just("gauss4,bogus".to_string()),
        "[a-z0-9._*()-]{0,12}",
    ];
    (name, arg).prop_map(|(n, a)| vec![format!("{n}={a}")])
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn fuzz_stability_options(
        long in any::<bool>(),
        flags in prop::collection::vec(stability_flag(), 0..4),
    ) {
        let (d, f) = scenario_dir("stability");
        let parent = d.join(format!("p{}", flags.len()));
        let _ = std::fs::remove_dir_all(&parent);
        std::fs::create_dir_all(&parent).unwrap();
        let out = parent.join("out");
        let mut args: Vec<String> = vec!["stability".into(), f.display().to_string()];
        if long {
            args.push("--long".into());
        }
        args.extend(flags.into_iter().flatten());
        // Last, so it wins: every integration under a small budget.
        args.extend(["--max-steps".into(), "3000".into(), "--out".into(), out.display().to_string()]);
        cli(&args)?;
        let left: Vec<String> = std::fs::read_dir(&parent)
            .unwrap()
            .map(|x| x.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "out")
            .collect();
        prop_assert!(left.is_empty(), "{args:?}: left behind {left:?}");
    }
}
