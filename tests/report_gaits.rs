//! Issue 21, item 5: the report's section "Swimming by shape change" (`--gaits DIR`), judged
//! against theory (docs/model.md §9): a reciprocal stroke gives no net motion, the loop's
//! rotation per cycle is the geometric-phase prediction to its O(a²) remainder, the symplectic
//! method keeps the momenta at round-off, and an absent or empty gaits directory gives no section.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-rgaits-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `report --quick` of fig. 5 with rk45 and gauss4 and the given `--gaits`; the report.json.
fn report(d: &Path, gaits: &Path) -> (String, serde_json::Value) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (sc, me) = (d.join("sc"), d.join("me"));
    for dir in [&sc, &me] {
        std::fs::create_dir_all(dir).unwrap();
    }
    std::fs::copy(
        root.join("validation/figures/fig05.toml"),
        sc.join("fig05.toml"),
    )
    .unwrap();
    for m in ["rk45", "gauss4"] {
        let f = format!("{m}.toml");
        std::fs::copy(root.join("methods").join(&f), me.join(&f)).unwrap();
    }
    let settings = d.join("report.toml");
    std::fs::write(
        &settings,
        "conservation_plots = []\n[work_precision]\nscenarios = []\n[long_time]\nscenarios = []\n",
    )
    .unwrap();
    let out = d.join("out");
    let o = Command::new(common::bin())
        .arg("report")
        .arg("--quick")
        .args([
            "--scenarios".as_ref(),
            sc.as_os_str(),
            "--methods".as_ref(),
            me.as_os_str(),
        ])
        .args([
            "--settings".as_ref(),
            settings.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
        .arg("--gaits")
        .arg(gaits)
        .arg("--no-cache")
        .current_dir(root)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("index.md")).unwrap();
    let json = std::fs::read_to_string(out.join("report.json")).unwrap();
    (md, serde_json::from_str(&json).unwrap())
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number: {v}"))
}

#[test]
fn the_gait_section_holds_the_theory() {
    let d = temp("section");
    let gaits = d.join("gaits");
    std::fs::create_dir_all(&gaits).unwrap();
    for g in ["loop-free", "reciprocal-free"] {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("validation/gaits/{g}.toml"));
        std::fs::copy(src, gaits.join(format!("{g}.toml"))).unwrap();
    }
    let (md, json) = report(&d, &gaits);
    assert!(md.contains("\n## Swimming by shape change\n"), "section");
    let html = std::fs::read_to_string(d.join("out/index.html")).unwrap();
    assert!(html.contains("Swimming by shape change"));
    let g = &json["gaits"];
    let runs = g["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 8, "2 gaits x 2 models x 2 methods");
    for r in runs {
        assert!(r["error"].is_null(), "{r}");
        let rot = f(&r["rotation_per_cycle"]);
        match r["scenario"].as_str().unwrap() {
            // (a) The scallop theorem: no net motion to the integration tolerance.
            "gaits/reciprocal-free" => {
                assert!(rot.abs() < 1e-9, "{r}");
                assert!(f(&r["displacement_per_cycle"]) < 1e-9, "{r}");
            }
            // (b) The loop (a = 0.2): the rotation's remainder is O(a²) relative (4e-4 and
            // 7e-4 measured in tests/gaits.rs), the ring step's O(a) (about a).
            _ => {
                assert!(rot < -0.005, "{r}");
                assert!(f(&r["rotation_relative_difference"]) < 2e-3, "{r}");
                assert!(f(&r["ring_step_relative_difference"]) < 0.3, "{r}");
            }
        }
        // Symplectic: p_x, p_y, h at round-off and E − E0 = W to O(dt⁴) (gate thresholds).
        if r["method"] == "gauss4" {
            for x in r["max_abs_drift"].as_array().unwrap() {
                assert!(f(x) < 1e-12, "{r}");
            }
            assert!(f(&r["energy_balance_error"]) < 1e-6, "{r}");
        }
    }
    let coasting = g["coasting"].as_array().unwrap();
    assert_eq!(coasting.len(), 2, "fig05 x 2 models against the loop");
    for c in coasting {
        let q = f(&c["coasting_displacement"]) / f(&c["gait_displacement_per_cycle"]);
        assert!((f(&c["cycles_to_coasting"]) - q).abs() <= 1e-12 * q, "{c}");
    }
    let svgs: Vec<&str> = g["panels"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| p[2].as_array().unwrap().iter().map(|s| s.as_str().unwrap()))
        .collect();
    assert!(
        svgs.contains(&"gaits/loop-free/far-field-path-com.svg"),
        "{svgs:?}"
    );
    for s in svgs {
        assert!(d.join("out").join(s).is_file(), "{s}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_absent_or_empty_gaits_directory_gives_no_section() {
    let d = temp("none");
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    for gaits in [d.join("absent"), empty] {
        let (md, json) = report(&d, &gaits);
        assert!(!md.contains("Swimming by shape change"), "no section");
        assert!(json["gaits"]["runs"].as_array().unwrap().is_empty());
    }
    let _ = std::fs::remove_dir_all(&d);
}
