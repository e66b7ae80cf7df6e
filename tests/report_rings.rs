//! Issue 22, the report's section "Several rings in one fluid" (`--rings DIR`, `[rings]`): it
//! runs a rings directory under both models, judges its checks (measures of several rings and
//! the totals) with physics bounds, and an absent directory gives no section; bad input to the
//! new key, the new measures or the directory exits 2 naming the file and the key.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-rrings-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Two identical fixed rings 6 a apart, ring 1 in mode 2, ring 2 at rest, with `checks`.
fn pair(checks: &str) -> String {
    format!(
        r#"title = "two fixed rings"
claim = "energy passes through the fluid"
[[rings]]
n = 3
epsilon = 0.5
springs = 1
ring = "fixed"
centre = [0, 0]
[rings.initial]
gamma_dot = [0, 1, 0]
[[rings]]
n = 3
epsilon = 0.5
springs = 1
ring = "fixed"
centre = [6, 0]
[run]
t_end = 20
samples = 201
[compare]
variants = ["coupled", "decoupled"]
{checks}"#
    )
}

/// Bounds from the physics: ring 2 starts at rest, so any energy it has came through the fluid
/// (coupled), none without coupling (decoupled); the energy is conserved to the quick mode's
/// tolerance (rtol 1e-6 over t = 20: 1e-4 is far above it).
const CHECKS: &str = r#"
[[check]]
says = "ring 2 receives energy through the fluid"
measure = "energy_transfer"
above = 0
show = [{ measure = "energy_transfer_time" }, { measure = "closest_approach" }]
[[check]]
says = "without coupling ring 2 stays at rest"
measure = "energy_transfer"
variant = "decoupled"
at_most = 1e-12
[[check]]
says = "fixed rings: the centre distance does not change"
all = [
  { measure = "centre_distance_change", at_most = 1e-12 },
  { measure = "centre_distance_change", at_least = -1e-12 },
]
[[check]]
says = "total E is conserved"
measure = "total_deviation"
quantity = "E"
at_most = 1e-4
"#;

/// `report --quick` (runs to t = 20) of fig. 7 with rk45 and gauss4, `--rings rings`, the
/// settings `extra` appended.
fn report(d: &Path, rings: &Path, extra: &str) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (sc, me) = (d.join("sc"), d.join("me"));
    for dir in [&sc, &me] {
        std::fs::create_dir_all(dir).unwrap();
    }
    std::fs::copy(
        root.join("validation/figures/fig07.toml"),
        sc.join("fig07.toml"),
    )
    .unwrap();
    for m in ["rk45", "gauss4"] {
        let f = format!("{m}.toml");
        std::fs::copy(root.join("methods").join(&f), me.join(&f)).unwrap();
    }
    let settings = d.join("report.toml");
    let s = "conservation_plots = []\n[quick]\nt_end = 20\n[work_precision]\nscenarios = []\n\
             [long_time]\nscenarios = []\n";
    std::fs::write(&settings, format!("{s}{extra}")).unwrap();
    Command::new(common::bin())
        .arg("report")
        .arg("--quick")
        .arg("--scenarios")
        .arg(&sc)
        .arg("--methods")
        .arg(&me)
        .arg("--settings")
        .arg(&settings)
        .arg("--out")
        .arg(d.join("out"))
        .arg("--gaits")
        .arg(d.join("no-gaits"))
        .arg("--rings")
        .arg(rings)
        .arg("--no-cache")
        .current_dir(root)
        .output()
        .unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number: {v}"))
}

#[test]
fn the_rings_section_runs_and_judges_its_checks() {
    let d = temp("section");
    let rings = d.join("rings");
    std::fs::create_dir_all(&rings).unwrap();
    std::fs::write(rings.join("pair.toml"), pair(CHECKS)).unwrap();
    let o = report(&d, &rings, "[rings]\nmethods = [\"rk45\", \"gauss4\"]\n");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(d.join("out/index.md")).unwrap();
    assert!(md.contains("\n## Several rings in one fluid\n"), "section");
    assert!(
        md.contains("### rings/pair — two fixed rings"),
        "scenario block"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/report.json")).unwrap()).unwrap();
    let g = &json["rings"];
    // far field: rk45 and gauss4, coupled and decoupled; multipole: rk45 (the default list),
    // its decoupled run shared with the far field's.
    let runs = g["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5, "{runs:?}");
    for r in runs {
        assert!(r["error"].is_null(), "{r}");
        assert_eq!(r["h_invariant"], false, "a pin off the origin: {r}");
        assert!((f(&r["centre_distance"][0]) - 6.0).abs() < 1e-12, "{r}");
        let e = f(&r["energy_transfer"]["value"]);
        match r["variant"].as_str().unwrap() {
            "decoupled" => assert_eq!(e, 0.0, "{r}"),
            _ => assert!(e > 0.0, "{r}"),
        }
    }
    let verdicts: Vec<(&str, &str, &str)> = g["assessments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            (
                a["added_mass"].as_str().unwrap(),
                a["method"].as_str().unwrap(),
                a["verdict"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        verdicts,
        [
            ("far-field", "rk45", "reproduced"),
            ("far-field", "gauss4", "reproduced"),
            ("multipole", "rk45", "reproduced"),
        ]
    );
    // The panels (comparison method): the energy shares; fixed rings draw no distance or path.
    let files: Vec<&str> = g["panels"][0][1]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(files, ["rings/pair/energy.svg"]);
    assert!(d.join("out/rings/pair/energy.svg").is_file());
    assert!(d.join("out/rings/pair/energy.csv").is_file());
    let c = &g["comparisons"][0];
    assert_eq!(c["method"], "rk45");
    assert!(f(&c["max_path_separation"]) == 0.0, "fixed rings: {c}");
    assert!(f(&c["max_share_difference"]) > 0.0, "{c}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_absent_rings_directory_gives_no_section() {
    let d = temp("none");
    let o = report(&d, &d.join("absent"), "");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(d.join("out/index.md")).unwrap();
    assert!(!md.contains("## Several rings in one fluid"), "no section");
    assert!(md.contains("rings: no [[rings]] scenarios"), "the note");
    let _ = std::fs::remove_dir_all(&d);
}

/// Exit 2 with a message naming `file` and `key`.
fn bad(o: &Output, file: &str, key: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(file) && err.contains(key),
        "{file} {key}: {err}"
    );
}

#[test]
fn bad_rings_input_exits_2_naming_file_and_key() {
    let d = temp("bad");
    let rings = d.join("rings");
    std::fs::create_dir_all(&rings).unwrap();
    std::fs::write(rings.join("pair.toml"), pair(CHECKS)).unwrap();
    let o = report(&d, &rings, "[rings]\nmodels = { nonsense = [\"rk45\"] }\n");
    bad(&o, "report.toml", "rings.models.nonsense");
    let o = report(&d, &rings, "[rings]\nmodels = { decoupled = [\"rk45\"] }\n");
    bad(&o, "report.toml", "rings.models.decoupled");
    let o = report(&d, &rings, "[rings]\nmethod = [\"rk45\"]\n");
    bad(&o, "report.toml", "method");
    // A one-ring measure, a ring pair that is no pair, a scenario of one ring in the directory.
    let cases = [
        ("[[check]]\nsays = \"x\"\nmeasure = \"displacement\"\nat_least = 1\n", "check[1].measure"),
        ("[[check]]\nsays = \"x\"\nmeasure = \"energy_transfer\"\nrings = [1, 1]\nat_least = 0\n", "check[1].rings"),
        ("[[check]]\nsays = \"x\"\nmeasure = \"closest_approach\"\nrings = [1, 3]\nat_least = 0\n", "check[1].rings"),
    ];
    for (check, key) in cases {
        std::fs::write(rings.join("pair.toml"), pair(check)).unwrap();
        bad(&report(&d, &rings, ""), "pair.toml", key);
    }
    std::fs::remove_file(rings.join("pair.toml")).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        root.join("validation/figures/fig05.toml"),
        rings.join("fig05.toml"),
    )
    .unwrap();
    bad(&report(&d, &rings, ""), "fig05.toml", "rings");
    // A measure of several rings in a scenario of one ring.
    let one = d.join("one.toml");
    let fig = std::fs::read_to_string(root.join("validation/figures/fig02.toml")).unwrap();
    let check = "\n[[check]]\nsays = \"x\"\nmeasure = \"energy_transfer\"\nat_least = 0\n";
    std::fs::write(&one, format!("{fig}{check}")).unwrap();
    let o = Command::new(common::bin())
        .arg("run")
        .arg(&one)
        .arg("--out")
        .arg(d.join("run"))
        .current_dir(root)
        .output()
        .unwrap();
    bad(&o, "one.toml", "measure");
    let _ = std::fs::remove_dir_all(&d);
}
