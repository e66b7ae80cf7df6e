//! Hostile input and faults (docs/interface.md, "Limits" and "Output files"): one regression
//! test per reproducer, named after its class (`panic_`, `stack_`, `memory_`, `hang_`, `types_`,
//! `paths_`, `messages_`, `output_`). The contract: exit 2 for bad input naming file and key,
//! exit 1 for a failed run naming t, never a panic, an abort, a hang or a mixed output pair.

mod common;

use common::{hydroring, repo, stderr, tmp};
use std::path::Path;
use std::process::{Command, Output, Stdio};

const BASE: &str = r#"
[system]
n = 3
epsilon = 0.5
springs = 1
ring = "fixed"
[initial]
theta = [0.1, 0, 0]
[run]
t_end = 1
samples = 11
"#;

/// Exit status, after checking that the process neither panicked nor aborted.
fn code(o: &Output) -> i32 {
    common::status(o).0
}

/// Write `text` as `dir/name` and run `hydroring run` on it into `dir/out`.
fn run_text(dir: &Path, name: &str, text: &str, extra: &[&str]) -> Output {
    let f = dir.join(name);
    std::fs::write(&f, text).unwrap();
    let out = dir.join("out");
    let mut args = vec!["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(extra);
    hydroring(&args)
}

fn with_base(dir: &Path, extra: &str) -> String {
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    format!("base = \"base.toml\"\n{extra}")
}

/// Bad input: exit 2, the message naming `key`, nothing written.
fn assert_bad(o: &Output, key: &str, dir: &Path) {
    assert_eq!(code(o), 2, "{}", stderr(o));
    assert!(stderr(o).contains(key), "{key} not in {}", stderr(o));
    assert!(!dir.join("out").join("summary.json").exists());
}

#[test]
fn panic_failed_cholesky_in_stage() {
    let d = tmp("chol");
    let fig = repo("validation/figures/fig05.toml");
    let out = d.join("out");
    let o = hydroring(&[
        "run",
        &fig,
        "--rtol",
        "0.5",
        "--t-end",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("at t = ") && stderr(&o).contains("positive definite"));
    assert!(!out.join("summary.json").exists());
}

#[test]
fn panic_stiff_spring_sec_pi_half() {
    let d = tmp("sec");
    let text = with_base(&d, "[system]\nsprings = [1, \"sec(pi/2)\", 1]\n");
    let o = run_text(&d, "s.toml", &text, &[]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("at t = "), "{}", stderr(&o));
}

#[test]
fn panic_stdout_full_device() {
    let d = tmp("full");
    let f = d.join("s.toml");
    std::fs::write(&f, BASE).unwrap();
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full");
    let Ok(full) = full else { return }; // not every system has /dev/full
    let o = Command::new(common::bin())
        .args(["mass", f.to_str().unwrap(), "--json"])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("standard output"), "{}", stderr(&o));
}

#[test]
fn panic_stdout_closed_pipe() {
    let d = tmp("pipe");
    let f = d.join("s.toml");
    std::fs::write(&f, BASE).unwrap();
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader); // closed before the child writes
    let o = Command::new(common::bin())
        .args(["mass", f.to_str().unwrap(), "--json"])
        .stdout(writer)
        .output()
        .unwrap();
    assert!(stderr(&o).is_empty(), "quiet: {}", stderr(&o));
    assert_eq!(o.status.code(), Some(141));
}

#[test]
fn panic_stderr_closed_pipe() {
    let d = tmp("pipe2");
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(common::bin())
        .args(["run", d.join("missing.toml").to_str().unwrap()])
        .stderr(writer)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "the error status survives");
}

#[test]
fn panic_dt_factors_nan() {
    let d = tmp("nan");
    let s = d.join("report.toml");
    std::fs::write(&s, "[work_precision]\ndt_factors = [nan]\n").unwrap();
    let out = d.join("out");
    let o = hydroring(&[
        "report",
        "--quick",
        "--settings",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("work_precision.dt_factors"));
    assert!(!out.exists());
}

/// A gates file of one cheap gate with `extra` lines in it; `hydroring gate` on it.
fn gate(d: &Path, extra: &str, baselines: Option<&str>, bless: bool) -> Output {
    let g = d.join("gates.toml");
    let text = format!(
        "[regression]\nfactor = 2\nfloor = 1e-12\ncost_factor = 1.5\n[[gate]]\nid = \"g\"\n\
         scenario = {:?}\nmethod = \"rk45\"\nt_end = 1\n{extra}\n",
        repo("validation/figures/fig02.toml")
    );
    std::fs::write(&g, text).unwrap();
    if let Some(b) = baselines {
        std::fs::write(d.join("baselines.toml"), b).unwrap();
    }
    let m = repo("methods");
    let mut args = vec!["gate", "--gates", g.to_str().unwrap(), "--methods", &m];
    if bless {
        args.push("--bless");
    }
    hydroring(&args)
}

#[test]
fn panic_gate_samples_overflow() {
    let d = tmp("gsamples");
    let o = gate(
        &d,
        "samples = 9223372036854775807\ntrack = [\"steps\"]",
        Some(""),
        false,
    );
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("samples"));
}

#[test]
fn types_gate_nan_threshold_and_baseline() {
    let d = tmp("gnan");
    let o = gate(&d, "[gate.max]\nenergy_rel = nan", Some(""), false);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("max.energy_rel"));
    for bad in ["nan", "inf", "-inf"] {
        let o = gate(
            &d,
            "track = [\"steps\"]",
            Some(&format!("[g]\nsteps = {bad}\n")),
            false,
        );
        assert_eq!(code(&o), 2, "{}", stderr(&o));
        assert!(stderr(&o).contains("g.steps"), "{}", stderr(&o));
    }
}

#[test]
fn output_bless_writes_what_reads_back() {
    let d = tmp("bless");
    let track = "track = [\"steps\", \"energy_rel\"]";
    let o = gate(&d, track, Some(""), true);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = std::fs::read_to_string(d.join("baselines.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    assert!(t["g"]["steps"].as_float().unwrap() > 0.0, "{text}");
    // The next run reads the blessed file and passes against it.
    let o = gate(&d, track, None, false);
    assert_eq!(code(&o), 0, "{}", String::from_utf8_lossy(&o.stdout));
    assert_no_temporaries(&d);
}

#[test]
fn stack_depth_nested_parentheses_unary_minus_and_powers() {
    use hydroring::expr::eval;
    for deep in [
        format!("{}1{}", "(".repeat(4000), ")".repeat(4000)),
        format!("{}1", "-".repeat(9000)),
        format!("{}2", "2^".repeat(4000)),
        format!("{}1{}", "sin(".repeat(1500), ")".repeat(1500)),
    ] {
        let e = eval(&deep).unwrap_err();
        assert!(e.contains("nesting"), "{}", &e[..80.min(e.len())]);
    }
    assert_eq!(
        eval(&format!("{}1{}", "(".repeat(150), ")".repeat(150))),
        Ok(1.0)
    );
    // 30 000 levels in a file: exit 2, not a stack overflow.
    let d = tmp("stack");
    for expr in [
        format!("{}1{}", "(".repeat(30000), ")".repeat(30000)),
        format!("{}1", "-".repeat(30000)),
        format!("{}2", "2^".repeat(30000)),
    ] {
        let text = with_base(&d, &format!("[run]\nt_end = \"{expr}\"\n"));
        assert_bad(&run_text(&d, "s.toml", &text, &[]), "run.t_end", &d);
    }
}

#[test]
fn stack_energy_from_cycle_names_the_chain() {
    let d = tmp("cycle");
    let me = with_base(&d, "[initial]\nenergy_from = \"self.toml\"\n");
    let o = run_text(&d, "self.toml", &me, &[]);
    assert_bad(&o, "initial.energy_from", &d);
    assert!(stderr(&o).contains("self.toml -> "), "{}", stderr(&o));
    std::fs::write(
        d.join("b.toml"),
        with_base(&d, "[initial]\nenergy_from = \"a.toml\"\n"),
    )
    .unwrap();
    let a = with_base(&d, "[initial]\nenergy_from = \"b.toml\"\n");
    let o = run_text(&d, "a.toml", &a, &[]);
    assert_bad(&o, "cycle", &d);
    assert!(stderr(&o).contains("b.toml -> "), "{}", stderr(&o));
}

#[test]
fn memory_n_1e9() {
    let d = tmp("n");
    let text = "[system]\nn = 1e9\nepsilon = 0.5\nsprings = 1\n[run]\nt_end = 1\n";
    assert_bad(&run_text(&d, "s.toml", text, &[]), "system.n", &d);
}

#[test]
fn memory_fixed_ring_n_1e6_gamma() {
    let d = tmp("gamma");
    let text = "[system]\nn = 1000000\nepsilon = 1e-7\nsprings = 1\nring = \"fixed\"\n\
                [initial]\ngamma = [1]\n[run]\nt_end = 1\n";
    assert_bad(&run_text(&d, "s.toml", text, &[]), "system.n", &d);
}

#[test]
fn memory_added_mass_many_cylinders() {
    let d = tmp("layout");
    let grid = |n: usize| {
        let c: Vec<String> = (0..n)
            .map(|i| format!("{{x = {}, y = {}}}", 3 * (i % 40), 3 * (i / 40)))
            .collect();
        format!("cylinders = [{}]\n", c.join(", "))
    };
    let f = d.join("l.toml");
    std::fs::write(&f, grid(1001)).unwrap();
    let o = hydroring(&["added-mass", "--cylinders", f.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("at most 1000 cylinders"));
    std::fs::write(&f, grid(1000)).unwrap();
    let o = hydroring(&["added-mass", "--cylinders", f.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("GB"), "{}", stderr(&o));
}

#[test]
fn memory_samples_limits() {
    let d = tmp("samples");
    let o = run_text(&d, "s.toml", BASE, &["--samples", "1000001"]);
    assert_bad(&o, "--samples", &d);
    // The documented maximum is affordable for the paper's rings: 10⁶ samples of 17 values.
    let sc = hydroring::harness::Scenario::load(repo("validation/figures/fig02.toml")).unwrap();
    let mut spec = hydroring::harness::RunSpec::new(
        sc,
        hydroring::integrators::MethodConfig::default(),
        hydroring::model::Variant::Coupled,
    );
    spec.samples = hydroring::harness::scenario::MAX_SAMPLES;
    assert!(hydroring::harness::run::check_budget(&spec).is_ok());
}

#[test]
fn memory_and_hang_base_not_a_regular_file() {
    let d = tmp("fifo");
    let fifo = d.join("fifo.toml");
    let mut bases = vec!["/dev/zero".to_string()];
    if common::mkfifo(&fifo) {
        bases.push(fifo.display().to_string());
    }
    for b in bases {
        let o = run_text(&d, "s.toml", &format!("base = {b:?}\n"), &[]);
        assert_bad(&o, "not a regular file", &d);
    }
}

#[test]
fn memory_file_too_large() {
    let d = tmp("large");
    let text = format!("{}{BASE}", "\n".repeat(5 << 20));
    let o = run_text(&d, "s.toml", &text, &[]);
    assert_bad(&o, "exceeds the limit", &d);
}

#[test]
fn hang_t_end_1e300() {
    let d = tmp("budget");
    let text = format!("{BASE}max_steps = 2000\n");
    let o = run_text(&d, "s.toml", &text, &["--t-end", "1e300"]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("at t = ") && e.contains("2000 steps"), "{e}");
    assert!(!d.join("out").exists());
}

#[test]
fn hang_fixed_step_dt_1e_minus_12() {
    let d = tmp("dt");
    let o = run_text(
        &d,
        "s.toml",
        BASE,
        &["--integrator", "implicit-midpoint", "--dt", "1e-12"],
    );
    assert_bad(&o, "run.max_steps", &d);
    // Under the budget the same method runs.
    let o = run_text(
        &d,
        "s.toml",
        BASE,
        &["--integrator", "implicit-midpoint", "--dt", "0.01"],
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
}

#[test]
fn types_dates_are_not_numbers_or_paths() {
    let d = tmp("dates");
    for (extra, key) in [
        ("[run]\nt_end = 1979-05-27\n", "run.t_end"),
        (
            "[system]\nsprings = [1, 07:32:00, 1]\n",
            "system.springs[2]",
        ),
    ] {
        let text = with_base(&d, extra);
        assert_bad(&run_text(&d, "s.toml", &text, &[]), key, &d);
    }
    let o = run_text(&d, "s.toml", "base = 1979-05-27T07:32:00Z\n", &[]);
    assert_bad(&o, "base", &d);
}

#[test]
fn paths_scenario_name_escapes() {
    let d = tmp("names");
    for name in ["../../x", "/tmp/x", "..", ".hidden", "a/b"] {
        let text = with_base(&d, &format!("name = {name:?}\n"));
        let f = d.join("s.toml");
        std::fs::write(&f, &text).unwrap();
        // Without --out: the default runs/NAME-VARIANT must not escape.
        let o = hydroring(&["run", f.to_str().unwrap()]);
        assert_eq!(code(&o), 2, "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains("name"), "{}", stderr(&o));
    }
    let o = hydroring(&[
        "run",
        &repo("validation/figures/fig02.toml"),
        "--method",
        "../x",
    ]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
}

#[test]
fn paths_report_never_deletes_outside_out() {
    let d = tmp("report");
    let (sc, me) = (d.join("sc"), d.join("me"));
    std::fs::create_dir_all(&sc).unwrap();
    std::fs::create_dir_all(&me).unwrap();
    std::fs::write(sc.join("a.toml"), BASE).unwrap();
    std::fs::write(
        me.join("rk45-loose.toml"),
        "integrator = \"rk45\"\nrtol = 1e-6\natol = 1e-8\n",
    )
    .unwrap();
    let victim = d.join("victim.svg");
    std::fs::write(&victim, "keep me").unwrap();
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let listed = r#"[{"file": "../victim.svg"}, {"file": "/tmp/victim.svg"}]"#;
    std::fs::write(out.join("plots.json"), listed).unwrap();
    let (o, out) = common::quick_report(&d, &sc, &me, 0.5);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    assert!(out.join("index.md").exists());
    // A foreign file in the output directory: refused, nothing changed.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let (o, _) = common::quick_report(&d, &sc, &me, 0.5);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("notes.txt"));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(out.join("index.md").exists());
    assert_no_temporaries(&d);
}

#[test]
fn messages_far_cylinders_do_not_nearly_touch() {
    let d = tmp("far");
    let f = d.join("l.toml");
    std::fs::write(&f, "cylinders = [{x = 0, y = 0}, {x = 1e200, y = 0}]\n").unwrap();
    let o = hydroring(&["added-mass", "--cylinders", f.to_str().unwrap()]);
    assert!(!stderr(&o).contains("nearly"), "{}", stderr(&o));
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    // Far apart, each cylinder keeps its isolated added mass (ρπa² on the diagonal).
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("1.0000000000"), "{text}");
}

#[test]
fn messages_long_expression_is_cut() {
    let d = tmp("long");
    let text = with_base(
        &d,
        &format!("[run]\nt_end = \"1+{}\"\n", "x".repeat(1 << 20)),
    );
    let o = run_text(&d, "s.toml", &text, &[]);
    assert_bad(&o, "run.t_end", &d);
    assert!(stderr(&o).len() < 2000, "{} bytes", stderr(&o).len());
    let text = with_base(&d, &format!("[run]\nt_end = \"1+{}\"\n", "x".repeat(5000)));
    let o = run_text(&d, "s.toml", &text, &[]);
    assert_bad(&o, "unknown name", &d);
    assert!(stderr(&o).len() < 2000, "{} bytes", stderr(&o).len());
}

/// No staging directory or temporary file is left in `dir` or below it.
fn assert_no_temporaries(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(
            !(n.ends_with(".staging") || n.ends_with(".tmp") || n.ends_with(".old")),
            "left behind: {n}"
        );
        if e.file_type().unwrap().is_dir() {
            assert_no_temporaries(&e.path());
        }
    }
}

/// The published pair of `out`: `(t_end of summary.json, last t of trajectory.csv)`; both
/// absent is `None`.
fn pair(out: &Path) -> Option<(f64, f64)> {
    let s = std::fs::read_to_string(out.join("summary.json"));
    let c = std::fs::read_to_string(out.join("trajectory.csv"));
    match (s, c) {
        (Err(_), Err(_)) => None,
        (Ok(s), Ok(c)) => {
            let v: serde_json::Value = serde_json::from_str(&s).expect("whole summary");
            let last = c.lines().last().unwrap().split(',').next().unwrap();
            Some((v["t_end"].as_f64().unwrap(), last.parse().unwrap()))
        }
        (s, c) => panic!(
            "half a pair: summary {:?}, trajectory {:?}",
            s.is_ok(),
            c.is_ok()
        ),
    }
}

#[test]
fn output_fault_at_every_write_step_leaves_old_or_new_pair() {
    let d = tmp("fault");
    let f = d.join("s.toml");
    std::fs::write(&f, BASE).unwrap();
    let out = d.join("out");
    let run = |t_end: &str, fault: Option<usize>| {
        let mut c = Command::new(common::bin());
        c.args(["run", f.to_str().unwrap(), "--t-end", t_end, "--out"])
            .arg(&out);
        if let Some(k) = fault {
            c.env("HYDRORING_FAULT_AFTER", k.to_string());
        }
        c.output().unwrap()
    };
    assert!(run("1", None).status.success());
    let mut aborted = 0;
    for k in 0..12 {
        let t_new = format!("{}", 2 + k);
        let o = run(&t_new, Some(k));
        let (ts, tc) = pair(&out).expect("the old pair or the new one");
        assert_eq!(ts, tc, "a mixed pair after a fault at operation {k}");
        if o.status.success() {
            assert_eq!(
                ts,
                (2 + k) as f64,
                "a run that succeeded published its pair"
            );
        } else {
            aborted += 1;
            assert!(ts <= (2 + k) as f64);
        }
        // Leave only the published pair for the next round (a crash may leave a staging dir).
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".out.")
            {
                let _ = std::fs::remove_dir_all(&p);
            }
        }
    }
    assert!(
        aborted >= 5,
        "the hook interrupted the write phase ({aborted} times)"
    );
}

#[test]
fn output_sigterm_during_write_cleans_temporaries() {
    let d = tmp("sigterm");
    let f = d.join("s.toml");
    std::fs::write(&f, BASE).unwrap();
    let out = d.join("out");
    let start = |t_end: &str, samples: &str| {
        Command::new(common::bin())
            .args(["run", f.to_str().unwrap(), "--t-end", t_end])
            .args(["--samples", samples, "--out"])
            .arg(&out)
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    assert!(start("1", "11").wait().unwrap().success());
    // The write phase ends the run: signal at fractions of a whole run's wall time around it.
    let t0 = std::time::Instant::now();
    assert!(start("2", "200000").wait().unwrap().success());
    let whole = t0.elapsed();
    for (i, f) in [0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0, 1.1]
        .iter()
        .enumerate()
    {
        let mut c = start(&format!("{}", 3 + i), "200000");
        std::thread::sleep(whole.mul_f64(*f));
        // SAFETY: signalling our own child by its id.
        unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
        let _ = c.wait();
        let (ts, tc) = pair(&out).expect("a pair");
        assert_eq!(ts, tc, "mixed pair after SIGTERM at {f} of a run");
        assert_no_temporaries(&d);
    }
}

#[test]
fn output_concurrent_runs_publish_one_whole_pair() {
    let d = tmp("concurrent");
    let f = d.join("s.toml");
    std::fs::write(&f, BASE).unwrap();
    let out = d.join("out");
    for round in 0..3 {
        let kids: Vec<_> = (0..4)
            .map(|i| {
                Command::new(common::bin())
                    .args(["run", f.to_str().unwrap(), "--samples", "20001"])
                    .args(["--t-end", &format!("{}", 1 + i + 10 * round), "--out"])
                    .arg(&out)
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for k in kids {
            let o = k.wait_with_output().unwrap();
            let e = stderr(&o);
            match o.status.code() {
                Some(0) => {}
                Some(1) => assert!(e.contains("another hydroring process"), "{e}"),
                c => panic!("status {c:?}: {e}"),
            }
        }
        let (ts, tc) = pair(&out).expect("a pair");
        assert_eq!(ts, tc, "round {round}: the pair mixes two runs");
        assert_no_temporaries(&d);
    }
}

#[test]
fn output_directory_with_other_files_is_refused() {
    let d = tmp("foreign");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = run_text(&d, "s.toml", BASE, &[]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("notes.txt"));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(!out.join("summary.json").exists());
    assert_no_temporaries(&d);
}

/// The default budget follows the added-mass model: 10⁷ steps for the closed forms, 5·10⁵ for
/// the multipole series (a step costs 0.03–1 ms there), so a fixed-step multipole run of
/// 10⁶ steps is refused before it starts unless the budget is raised, and the same run under
/// the far field is accepted.
#[test]
fn hang_multipole_default_budget_follows_the_model() {
    let d = tmp("mp-budget");
    let fixed = ["--integrator", "implicit-midpoint", "--dt", "0.01"];
    let long = [&fixed[..], &["--t-end", "10000", "--samples", "3"]].concat();
    let o = run_text(
        &d,
        "s.toml",
        BASE,
        &[&long[..], &["--added-mass", "multipole"]].concat(),
    );
    assert_bad(&o, "run.max_steps", &d);
    assert!(stderr(&o).contains("500000"), "{}", stderr(&o));
    // A short multipole run under the default budget runs.
    let o = run_text(
        &d,
        "s.toml",
        BASE,
        &[&fixed[..], &["--t-end", "1", "--added-mass", "multipole"]].concat(),
    );
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let spec = |model| {
        let sc =
            hydroring::harness::Scenario::load(repo("validation/figures/fig04a.toml")).unwrap();
        let mut s = hydroring::harness::RunSpec::new(
            sc,
            hydroring::integrators::MethodConfig::default(),
            hydroring::model::Variant::Coupled,
        );
        s.added_mass = Model::build(model, hydroring::added_mass::Order::Auto);
        s
    };
    use hydroring::added_mass::Model;
    assert_eq!(spec(Model::FarField).budget(), 10_000_000);
    assert_eq!(spec(Model::Multipole).budget(), 500_000);
    let mut s = spec(Model::Multipole);
    s.max_steps = Some(600_000);
    assert_eq!(s.budget(), 600_000);
}
