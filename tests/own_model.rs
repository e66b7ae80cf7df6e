//! Issue 20: a model of one's own is judged with its own mass matrix. A far field whose pair
//! coupling is scaled by 1.5 (an [`AddedMass`] of this test, delegating to the built-in far
//! field) runs fig. 3; the harness' angular-momentum split and the fig. 3 measures must equal
//! h_rot recomputed here from the run's samples with this model's matrix, and differ from the
//! same samples judged with the built-in far field (which the analysis used to rebuild from the
//! model's name).

mod common;

use hydroring::added_mass::{AddedMass, FarField};
use hydroring::error::Result;
use hydroring::harness::claims::measures;
use hydroring::harness::scenario::measures::{Measure, MeasureArgs};
use hydroring::harness::{analysis, execute, RunResult, RunSpec};
use hydroring::model::{System, Variant};
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// The far field with its pair blocks (the off-diagonal 2 × 2 blocks of `M_add`) times `scale`.
#[derive(Debug)]
struct ScaledFarField {
    scale: f64,
}

impl ScaledFarField {
    fn scale_pairs(&self, m: &mut DMatrix<f64>) {
        let n = m.nrows() / 2;
        for i in 0..2 * n {
            for j in 0..2 * n {
                if i / 2 != j / 2 {
                    m[(i, j)] *= self.scale;
                }
            }
        }
    }
}

impl AddedMass for ScaledFarField {
    fn name(&self) -> &str {
        "scaled-far-field"
    }

    fn matrix(&self, centres: &[[f64; 2]], radii: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        FarField.matrix(centres, radii, m)?;
        self.scale_pairs(m);
        Ok(())
    }

    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        FarField.matrix_and_derivatives(centres, radii, m, dm)?;
        self.scale_pairs(m);
        for d in dm.iter_mut() {
            self.scale_pairs(d); // the self blocks are constant: their derivatives are zero
        }
        Ok(())
    }
}

/// `h_rot = (VᵀMV)₁₁ Γ̇1` at every sample of `r` with the mass matrix of `model` (fixed ring:
/// the Θ block of `M` is all of it).
fn h_rot(r: &RunResult, model: Arc<dyn AddedMass>) -> Vec<f64> {
    let ring = &r.spec.scenario.ring;
    let sys = System::new(ring.clone(), model);
    let v1 = ring.modes().column(0).into_owned();
    r.output
        .samples
        .iter()
        .map(|s| {
            let m = sys.mass_matrix(&s.obs.q).unwrap();
            let qdot = DVector::from_column_slice(&s.obs.qdot);
            v1.dot(&(&m * &v1)) * v1.dot(&qdot)
        })
        .collect()
}

/// The fig. 3 measure `⟨h̄_rot⟩` (running mean over T = 5.2, averaged) of `hr` on `r`'s times.
fn running_mean_average(r: &RunResult, hr: &[f64]) -> f64 {
    let rm = analysis::running_mean(&analysis::times(r), hr, 5.2);
    rm.iter().map(|p| p.1).sum::<f64>() / rm.len() as f64
}

#[test]
fn a_scaled_far_field_is_judged_with_its_own_mass_matrix() {
    let sc = common::figure("fig03");
    assert_eq!(sc.ring.offset(), 0, "fig. 3 is a fixed ring");
    let model: Arc<dyn AddedMass> = Arc::new(ScaledFarField { scale: 1.5 });
    let mut spec = RunSpec::new(sc, common::rk45(1e-10, 1e-12), Variant::Coupled);
    spec.added_mass = model.clone();
    let r = execute(&spec).unwrap();
    assert_eq!(r.summary.added_mass, "scaled-far-field");

    let own = h_rot(&r, model);
    let builtin = h_rot(&r, Arc::new(FarField));
    let (_, split) = analysis::angular_momentum_split(&r).unwrap();
    let scale = own.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let worst = split
        .iter()
        .zip(&own)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale, "split vs own matrix: {worst:e}");

    let args = MeasureArgs {
        point: hydroring::harness::scenario::measures::PathPoint::CentreOfMass,
        mode: 1,
        window: Some(5.2),
        quantity: None,
        against: None,
        rings: [0, 1],
    };
    let split_of = |r: &RunResult| {
        analysis::angular_momentum_split(r)
            .map(std::rc::Rc::new)
            .map_err(|e| e.to_string())
    };
    let measured =
        measures::evaluate(Measure::HRotRunningMean, &args, &r, None, &split_of).unwrap();
    let (want, other) = (
        running_mean_average(&r, &own),
        running_mean_average(&r, &builtin),
    );
    eprintln!("⟨h̄_rot⟩: harness {measured}, own matrix {want}, built-in far field {other}");
    assert!(
        (measured - want).abs() <= 1e-12 * want.abs(),
        "{measured} vs {want}"
    );
    // The pair blocks enter (VᵀMV)₁₁ weakly (the self blocks dominate): the built-in matrix
    // changes h_rot by a few tenths of a per cent, 10⁹ times the agreement above.
    let apart = own
        .iter()
        .zip(&builtin)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(apart > 1e-3 * scale, "own vs built-in matrix: {apart:e}");
    assert!(
        (want - other).abs() > 1e-3 * other.abs(),
        "the scaled coupling must change ⟨h̄_rot⟩: {want} vs {other}"
    );
}

/// The harness as a library: a model of one's own beside the built-in far field through the
/// report (at scale 1 every verdict equals the built-in one's) and through the gate (a gates
/// file naming the harness' method and model, resolved from the values, not from files).
#[test]
fn the_harness_runs_values_through_the_report_and_the_gate() {
    use hydroring::harness::report::settings::ReportSettings;
    use hydroring::harness::{GateRun, Harness};
    let dir = std::env::temp_dir().join(format!("hydroring-own-model-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut settings = ReportSettings {
        reference_method: "rk45".into(),
        conservation_plots: Vec::new(),
        ..ReportSettings::default()
    };
    settings.work_precision.scenarios.clear();
    settings.long_time.scenarios.clear();
    let h = Harness::new()
        .scenario(common::figure("fig03"))
        .scenario(common::figure("fig07"))
        .method(common::rk45(1e-10, 1e-12))
        .model(Arc::new(FarField))
        .model(Arc::new(ScaledFarField { scale: 1.0 }))
        .settings(settings, "test")
        .quick(true);
    let s = h.report(dir.join("out")).unwrap();
    let of = |m: &str| -> Vec<_> {
        let mut v: Vec<_> = s
            .verdicts
            .iter()
            .filter(|x| x.1 == m)
            .map(|x| (x.0.clone(), x.2, x.3))
            .collect();
        v.sort_by(|a, b| format!("{a:?}").cmp(&format!("{b:?}")));
        v
    };
    // fig03 once, fig07 per locked mapping (total, bodies).
    assert_eq!(of("far-field").len(), 3, "{:?}", s.verdicts);
    assert_eq!(of("far-field"), of("scaled-far-field"));
    assert!(dir.join("out/index.md").exists());

    let fig07 = common::figure("fig07").path;
    let gates = dir.join("gates.toml");
    let gate = |model: &str| {
        format!(
            "[regression]\nfactor = 2.0\nfloor = 1e-13\ncost_factor = 1.25\n\n[[gate]]\nid = \"g\"\n\
             scenario = {:?}\nmethod = \"rk45\"\nadded_mass = \"{model}\"\nt_end = 1\n\
             [gate.max]\nenergy_rel = 1e-6\n",
            fig07.to_str().unwrap()
        )
    };
    let run = GateRun {
        baselines: Some(dir.join("baselines.toml")),
        methods_dir: Some(dir.join("no-method-files")),
        bless: true,
    };
    std::fs::write(&gates, gate("scaled-far-field")).unwrap();
    let o = h.gate(&gates, &run).unwrap();
    assert_eq!(o.violations, 0, "{:?}", o.rows);
    std::fs::write(&gates, gate("half-far-field")).unwrap();
    let e = h.gate(&gates, &run).unwrap_err().to_string();
    assert!(
        e.contains("added_mass") && e.contains("half-far-field"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
