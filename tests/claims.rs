//! Claims as data (issue 11), driven through the binary as a user would:
//!
//! - a scenario of its own in any directory, with its own `[[check]]` list, works with
//!   `report --scenarios DIR`: a check that cannot hold (`at_least = 1e9`) gives "not
//!   reproduced", a check that always holds (`at_least = 0` on a distance) gives "reproduced";
//! - malformed checks and panels are bad input: exit status 2, the message names the file and
//!   the key;
//! - `run --help` names every added-mass model and every integrator kind of the registries.

mod common;

use hydroring::added_mass::Model;
use hydroring::integrators::Kind;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-claims-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn hydroring(args: &[&str]) -> Output {
    Command::new(common::bin())
        .args(args)
        .current_dir(root())
        .output()
        .expect("binary runs")
}

fn text(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A scenario extending fig. 7 (same runs) with one check on the coupled net displacement.
fn displacement_claim(name: &str, bound: &str) -> String {
    format!(
        "base = \"fig07.toml\"\nname = \"{name}\"\ntitle = \"{name}\"\nclaim = \"a claim of my own\"\n\
         panels = [\"path-com: coupled\"]\n\n[[check]]\nsays = \"the coupled ring moves\"\n\
         measure = \"displacement\"\n{bound}\n"
    )
}

fn verdicts(report: &serde_json::Value, scenario: &str) -> Vec<String> {
    report["assessments"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["scenario"] == scenario)
        .map(|a| a["verdict"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_scenario_of_its_own_is_judged_by_its_checks() {
    let dir = temp("own");
    let (sc, me) = (dir.join("scenarios"), dir.join("methods"));
    std::fs::create_dir_all(&sc).unwrap();
    std::fs::create_dir_all(&me).unwrap();
    let copy = |from: &str, to: &Path| {
        std::fs::copy(
            root().join(from),
            to.join(Path::new(from).file_name().unwrap()),
        )
        .unwrap();
    };
    copy("validation/figures/fig07.toml", &sc);
    copy("methods/rk45-loose.toml", &me);
    std::fs::write(
        sc.join("impossible.toml"),
        displacement_claim("impossible", "at_least = 1e9"),
    )
    .unwrap();
    std::fs::write(
        sc.join("trivial.toml"),
        displacement_claim("trivial", "at_least = 0"),
    )
    .unwrap();
    let (o, out) = common::quick_report(&dir, &sc, &me, 2.0);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let (no, yes) = (
        verdicts(&report, "impossible"),
        verdicts(&report, "trivial"),
    );
    assert!(
        !no.is_empty() && no.iter().all(|v| v == "not-reproduced"),
        "{no:?}"
    );
    assert!(
        !yes.is_empty() && yes.iter().all(|v| v == "reproduced"),
        "{yes:?}"
    );
    // The rule text is generated from the check, and the declared panel is drawn.
    let md = std::fs::read_to_string(out.join("index.md")).unwrap();
    assert!(
        md.contains("impossible: the coupled ring moves: D(centre of mass, coupled) ≥ 1.000e9"),
        "{md}"
    );
    assert!(out.join("trivial/far-field-path-com.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

const RING: &str = "title = \"t\"\n[system]\nn = 3\nepsilon = 0.1\nsprings = 1\nring = \"fixed\"\n\
                    [initial]\ngamma_dot = [0, 1, 0]\n[run]\nt_end = 1\nsamples = 11\n\
                    [compare]\nvariants = [\"coupled\", \"decoupled\"]\n";

#[test]
fn malformed_checks_and_panels_exit_2_naming_file_and_key() {
    let dir = temp("malformed");
    let cases: [(&str, &str, &str); 9] = [
        ("unknown measure", "[[check]]\nsays = \"x\"\nmeasure = \"speed\"\nat_least = 1\n", "check[1].measure"),
        ("no bound", "[[check]]\nsays = \"x\"\nmeasure = \"gamma_last\"\n", "check[1]"),
        ("two bounds", "[[check]]\nsays = \"x\"\nmeasure = \"gamma_last\"\nat_least = 1\nbelow = 2\n", "check[1]"),
        ("relative without of", "[[check]]\nsays = \"x\"\nmeasure = \"gamma_last\"\nat_most_times = 2\n", "check[1].of"),
        ("parameter not read", "[[check]]\nsays = \"x\"\nmeasure = \"gamma_last\"\npoint = \"com\"\nat_least = 1\n", "check[1].point"),
        ("variant not run", "[[check]]\nsays = \"x\"\nmeasure = \"gamma_last\"\nvariant = \"locked\"\nat_least = 1\n", "check[1].variant"),
        ("missing says", "[[check]]\nmeasure = \"gamma_last\"\nat_least = 1\n", "check[1].says"),
        ("bad mode", "[[check]]\nsays = \"x\"\nmeasure = \"gamma_last\"\nmode = 4\nat_least = 1\n", "check[1].mode"),
        ("unknown panel", "", "panels[1]"),
    ];
    for (what, check, key) in cases {
        let f = dir.join("bad.toml");
        let body = if what == "unknown panel" {
            format!("panels = [\"spectrum\"]\n{RING}")
        } else {
            format!("{RING}\n{check}")
        };
        std::fs::write(&f, body).unwrap();
        let o = hydroring(&[
            "run",
            f.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", text(&o));
        assert!(
            err.contains("bad.toml") && err.contains(key),
            "{what}: wants {key}: {err}"
        );
        assert!(!dir.join("out").exists(), "{what}: output written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_help_names_every_model_and_integrator_kind() {
    let o = hydroring(&["run", "--help"]);
    assert_eq!(o.status.code(), Some(0));
    let help = String::from_utf8_lossy(&o.stdout);
    for m in Model::ALL {
        assert!(
            help.contains(m.name()),
            "run --help lacks model {m}:\n{help}"
        );
    }
    for k in Kind::ALL {
        assert!(
            help.contains(k.name()),
            "run --help lacks integrator {k}:\n{help}"
        );
    }
}

#[test]
fn flags_the_method_does_not_read_are_usage_errors() {
    let f = root().join("validation/figures/fig02.toml");
    for args in [
        vec!["--method", "gauss4", "--rtol", "1e-8"],
        vec![
            "--integrator",
            "implicit-midpoint",
            "--dt",
            "0.01",
            "--atol",
            "1e-9",
        ],
        vec!["--method", "rk45", "--dt", "0.01"],
    ] {
        let mut all = vec![
            "run",
            f.to_str().unwrap(),
            "--t-end",
            "0.1",
            "--out",
            "/nonexistent/never",
        ];
        all.extend(&args);
        let o = hydroring(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(err.contains("does not apply"), "{args:?}: {err}");
    }
}

/// Every measure and every panel of the registries is documented in `docs/interface.md`.
#[test]
fn every_measure_is_documented() {
    let doc = std::fs::read_to_string(root().join("docs/interface.md")).unwrap();
    for m in hydroring::harness::scenario::measures::Measure::all() {
        assert!(
            doc.contains(&format!("| `{}` |", m.name())),
            "docs/interface.md lacks measure {}",
            m.name()
        );
    }
    for m in Model::ALL {
        assert!(doc.contains(m.name()), "docs/interface.md lacks model {m}");
    }
    for k in Kind::ALL {
        assert!(
            doc.contains(k.name()),
            "docs/interface.md lacks integrator {k}"
        );
    }
}
