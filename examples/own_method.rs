//! A method and an added-mass model of one's own, run beside the built-in ones through the whole
//! report, using only the public API as an outside crate would (docs/interface.md, "Extending"):
//!
//! - `rk4-user`: the classical fourth-order Runge–Kutta method written here against
//!   `fixed_step::{OneStep, FixedStepMethod}`, fixed step dt = 0.01, made a harness method by
//!   implementing `integrators::Method`;
//! - `scaled-far-field`: the far field (the paper's eqs. 4.1–4.3) with its pair coupling (the
//!   off-diagonal 2 × 2 blocks of `M_add`) multiplied by `--scale S` (default 1), an
//!   `added_mass::AddedMass` delegating to the built-in `FarField`;
//!
//! run with the built-in `rk45` and `gauss4` method files and the built-in far field on every
//! figure of `validation/figures` into `--out DIR`; prints the report's summary lines. At
//! `--scale 1` the two models have the same matrix, so every verdict (every scenario, method and
//! locked mapping) under `scaled-far-field` must equal the built-in far field's: the program
//! checks that and exits 1 if one differs.
//!
//! Budget: every figure runs to its own `t_end` under 3 methods × 2 models (231 runs, 180
//! distinct: about 19 s measured on two shared cores); the report's conservation plots,
//! work–precision and long-time studies are left out (they would add the long runs).
//! `--quick` uses the report's quick mode instead (`[quick]` of the report settings: every run
//! cut at `--t-end`, default 2.5, adaptive tolerances at least 1e-6/1e-8, as
//! `hydroring report --quick` and tests/report.rs run it; under a second).
//!
//! ```sh
//! cargo run --release --example own_method -- --out /tmp/own-method [--scale 1.5] [--quick]
//! ```

use clap::Parser;
use hydroring::added_mass::{AddedMass, FarField};
use hydroring::dynamics::Mechanical;
use hydroring::harness::report::settings::ReportSettings;
use hydroring::harness::Harness;
use hydroring::integrators::fixed_step::{FixedStepMethod, OneStep};
use hydroring::integrators::{Integrator, Method, StepControl};
use hydroring::Result;
use nalgebra::DMatrix;
use std::path::PathBuf;
use std::sync::Arc;

/// One step of the classical Runge–Kutta method: `k1 = f(t, y)`, `k2 = f(t + h/2, y + h k1/2)`,
/// `k3 = f(t + h/2, y + h k2/2)`, `k4 = f(t + h, y + h k3)`,
/// `y1 = y + h (k1 + 2 k2 + 2 k3 + k4)/6` (order 4).
struct Rk4Step {
    k: [Vec<f64>; 4],
    stage: Vec<f64>,
}

impl OneStep for Rk4Step {
    fn name(&self) -> &'static str {
        "rk4-user"
    }

    fn advance(
        &mut self,
        sys: &dyn Mechanical,
        t: f64,
        h: f64,
        _nominal: bool,
        y0: &[f64],
        y1: &mut [f64],
    ) -> Result<()> {
        let [k1, k2, k3, k4] = &mut self.k;
        sys.rhs(t, y0, k1)?;
        for (s, (y, k)) in self.stage.iter_mut().zip(y0.iter().zip(k1.iter())) {
            *s = y + 0.5 * h * k;
        }
        sys.rhs(t + 0.5 * h, &self.stage, k2)?;
        for (s, (y, k)) in self.stage.iter_mut().zip(y0.iter().zip(k2.iter())) {
            *s = y + 0.5 * h * k;
        }
        sys.rhs(t + 0.5 * h, &self.stage, k3)?;
        for (s, (y, k)) in self.stage.iter_mut().zip(y0.iter().zip(k3.iter())) {
            *s = y + h * k;
        }
        sys.rhs(t + h, &self.stage, k4)?;
        for i in 0..y0.len() {
            y1[i] = y0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }

    fn newton_iterations(&self) -> usize {
        0
    }
}

/// RK4 at a fixed step: a `FixedStepMethod`, hence an `Integrator` on the shared fixed-step clock.
struct Rk4 {
    dt: f64,
}

impl FixedStepMethod for Rk4 {
    type Scheme = Rk4Step;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn scheme(&self, sys: &dyn Mechanical) -> Rk4Step {
        let n = sys.state_len();
        Rk4Step {
            k: std::array::from_fn(|_| vec![0.0; n]),
            stage: vec![0.0; n],
        }
    }
}

/// `rk4-user` as the harness runs it.
#[derive(Debug)]
struct UserRk4 {
    name: String,
    dt: f64,
}

impl Method for UserRk4 {
    fn name(&self) -> &str {
        &self.name
    }

    fn description(&self) -> String {
        format!(
            "{}: classical Runge–Kutta 4 written in Rust (examples/own_method.rs), dt {}",
            self.name, self.dt
        )
    }

    fn integrator(&self) -> Result<Box<dyn Integrator>> {
        Ok(Box::new(Rk4 { dt: self.dt }))
    }

    fn control(&self) -> StepControl {
        StepControl::Fixed { dt: self.dt }
    }

    fn with_control(&self, name: &str, control: StepControl) -> Option<Arc<dyn Method>> {
        match control {
            StepControl::Fixed { dt } => Some(Arc::new(UserRk4 {
                name: name.to_string(),
                dt,
            })),
            StepControl::Adaptive { .. } => None,
        }
    }
}

/// The far field with its pair blocks multiplied by `scale`.
#[derive(Debug)]
struct ScaledFarField {
    scale: f64,
}

impl ScaledFarField {
    /// Multiply the off-diagonal 2 × 2 blocks (cylinder i ≠ j) of `m` by the scale.
    fn scale_pairs(&self, m: &mut DMatrix<f64>) {
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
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
            self.scale_pairs(d); // self blocks are constant: their derivatives are zero
        }
        Ok(())
    }

    /// `½ Vᵀ (∂M_add/∂X) V`: only the pair blocks depend on X, so the far field's gradient
    /// times the scale.
    fn kinetic_gradient(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        FarField.kinetic_gradient(centres, radii, v, g)?;
        g.iter_mut().for_each(|x| *x *= self.scale);
        Ok(())
    }
}

/// Command line.
#[derive(Parser, Debug)]
struct Args {
    /// Factor of the pair coupling of `scaled-far-field`.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Output directory of the report.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The report's quick mode: every run stops at --t-end.
    #[arg(long)]
    quick: bool,
    /// Quick mode: every run stops at this time.
    #[arg(long, value_name = "T", default_value_t = 2.5)]
    t_end: f64,
}

/// `(scenario, method, locked mapping) → verdict` of `model` in `report.json`.
fn verdicts(report: &serde_json::Value, model: &str) -> Vec<(String, String)> {
    let all = report["assessments"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    all.iter()
        .filter(|a| a["added_mass"] == model)
        .map(|a| {
            let key = format!("{} / {} / {}", a["scenario"], a["method"], a["locked"]);
            (key, a["verdict"].as_str().unwrap_or("").to_string())
        })
        .collect()
}

fn main() -> std::process::ExitCode {
    let a = Args::parse();
    match run(&a) {
        Ok(true) => std::process::ExitCode::SUCCESS,
        Ok(false) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("own_method: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

/// Run the report; `false` when a verdict differs at scale 1.
fn run(a: &Args) -> Result<bool> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut settings = ReportSettings {
        reference_method: "rk45".into(),
        conservation_plots: Vec::new(),
        ..ReportSettings::default()
    };
    settings.work_precision.scenarios.clear();
    settings.long_time.scenarios.clear();
    settings.quick.t_end = a.t_end;
    let summary = Harness::new()
        .scenarios(root.join("validation/figures"))?
        .method(hydroring::harness::load_method(
            &root.join("methods/rk45.toml"),
        )?)
        .method(hydroring::harness::load_method(
            &root.join("methods/gauss4.toml"),
        )?)
        .method(Arc::new(UserRk4 {
            name: "rk4-user".into(),
            dt: 0.01,
        }) as Arc<dyn Method>)
        .model(Arc::new(FarField))
        .model(Arc::new(ScaledFarField { scale: a.scale }))
        .settings(settings, "examples/own_method.rs")
        .quick(a.quick)
        .report(&a.out)?;
    println!(
        "report: {} ({} runs, {} distinct, {} failed) in {:.1} s",
        summary.index.display(),
        summary.runs,
        summary.distinct_runs,
        summary.failed_runs,
        summary.wall_seconds
    );
    for line in summary.lines() {
        println!("{line}");
    }
    if a.scale != 1.0 {
        return Ok(true);
    }
    let text = std::fs::read_to_string(a.out.join("report.json"))
        .map_err(|e| hydroring::error::Error::input("report.json", "read", e.to_string()))?;
    let report: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| hydroring::error::Error::input("report.json", "parse", e.to_string()))?;
    let (builtin, own) = (
        verdicts(&report, "far-field"),
        verdicts(&report, "scaled-far-field"),
    );
    let differ: Vec<String> = own
        .iter()
        .filter(|o| !builtin.contains(o))
        .map(|(k, v)| format!("{k}: {v}"))
        .collect();
    if own.len() != builtin.len() || !differ.is_empty() {
        eprintln!(
            "at scale 1 the verdicts differ from the built-in far field's ({} vs {} verdicts): {}",
            own.len(),
            builtin.len(),
            differ.join("; ")
        );
        return Ok(false);
    }
    println!(
        "scale 1: all {} verdicts of scaled-far-field equal the built-in far field's",
        own.len()
    );
    Ok(true)
}
