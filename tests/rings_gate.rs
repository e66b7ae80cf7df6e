//! `hydroring gate` on scenarios with several rings (docs/interface.md "Gate files"): the totals
//! of bodies + fluid are gated like one ring's invariants; a metric that has no meaning for the
//! rings is bad input (exit 2, naming the gates file and the metric).

mod common;

use std::path::PathBuf;
use std::process::Command;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hydroring-rings-gate-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `hydroring gate --bless` on one gate of `scenario` (in validation/rings) with `max`;
/// returns (status, stdout, stderr).
fn gate(tag: &str, scenario: &str, method: &str, max: &str) -> (i32, String, String) {
    let d = tmp(tag);
    let root = env!("CARGO_MANIFEST_DIR");
    let text = format!(
        "[regression]\nfactor = 2.0\nfloor = 1e-13\ncost_factor = 1.25\n\n[[gate]]\nid = \"{tag}\"\n\
         scenario = \"{root}/validation/rings/{scenario}\"\nmethod = \"{method}\"\nt_end = 2\n\
         [gate.max]\n{max}\n"
    );
    std::fs::write(d.join("gates.toml"), text).unwrap();
    let o = Command::new(common::bin())
        .current_dir(root)
        .args(["gate", "--bless", "--gates"])
        .arg(d.join("gates.toml"))
        .output()
        .unwrap();
    let s = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (o.status.code().unwrap_or(-1), s(&o.stdout), s(&o.stderr))
}

#[test]
fn a_symplectic_gate_on_two_free_rings_passes() {
    let max = "energy_rel = 1e-9\nh = 1e-10\npx = 1e-12\npy = 1e-12";
    let (code, out, err) = gate("two-fig07", "two-fig07.toml", "gauss4", max);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("0 violations"), "{out}");
}

#[test]
fn metrics_without_meaning_for_the_rings_are_refused() {
    let (code, _, err) = gate(
        "closed",
        "fixed-transfer.toml",
        "gauss4",
        "closed_form = 1e-6",
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("closed_form") && err.contains("several rings"),
        "{err}"
    );
    let (code, _, err) = gate("px", "fixed-transfer.toml", "gauss4", "px = 1e-12");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("px") && err.contains("no linear momentum"),
        "{err}"
    );
}
