//! A ring built in Rust rather than from a scenario file: four cylinders of unequal radii on a
//! free ring with unequal springs, the exact (multipole) added mass, the fourth-order Gauss
//! method, and a user observer of the driver — a Poincaré section recording when Θ_1 crosses zero
//! upwards.
//!
//! ```sh
//! cargo run --release --example custom_ring
//! ```

use hydroring::added_mass::{Model, Order};
use hydroring::integrators::{Kind, MethodConfig, Observer, RunConfig, StepView};
use hydroring::model::{InitialCondition, LockedMomentum, Ring, RingKind, System};
use std::f64::consts::PI;

/// Times at which Θ_1 crosses zero from below (linear interpolation inside the step).
struct Section {
    /// Index of Θ_1 in the full coordinates.
    index: usize,
    /// `(t, Θ_1)` after the previous step.
    previous: Option<(f64, f64)>,
    /// The crossing times.
    crossings: Vec<f64>,
}

impl Observer for Section {
    fn observe(&mut self, step: &StepView) -> hydroring::Result<()> {
        let now = (step.t, step.state[self.index]);
        if let Some((t0, x0)) = self.previous {
            if x0 < 0.0 && now.1 >= 0.0 {
                self.crossings.push(t0 + (now.0 - t0) * x0 / (x0 - now.1));
            }
        }
        self.previous = Some(now);
        Ok(())
    }
}

fn main() -> hydroring::Result<()> {
    // Geometry (units of the reference radius a): ε = a/R = 0.4, cylinders of radii 1, 0.8, 1, 0.6.
    let radii = vec![1.0, 0.8, 1.0, 0.6];
    let alpha = (0..4).map(|i| PI / 2.0 * i as f64).collect();
    let springs = vec![1.0, 4.0, 1.0, 2.0];
    let ring = Ring::new(0.4, radii, alpha, springs, RingKind::Free)?;
    let sys = System::new(ring.clone(), Model::Multipole.build(Order::Auto));

    // The rest configuration, cylinders 1 and 3 set moving along the ring in opposite senses.
    let mut qdot = vec![0.0; ring.dof()];
    qdot[ring.offset()] = 0.5;
    qdot[ring.offset() + 2] = -0.5;
    let init = InitialCondition {
        q: vec![0.0; ring.dof()],
        qdot,
    };
    let y0 = init.state(&sys, &sys, LockedMomentum::Total)?;

    // A geometric method: two-stage Gauss–Legendre (symplectic, conserves h and p exactly).
    let method = MethodConfig {
        dt: Some(0.02),
        ..MethodConfig::of_kind(Kind::Gauss4)
    };
    method.check_applicable()?;
    let mut section = Section {
        index: ring.offset(),
        previous: None,
        crossings: Vec::new(),
    };
    let cfg = RunConfig::new(40.0, 401).observe(&mut section);
    let out = method.integrator()?.integrate(&sys, &y0, &cfg)?;
    drop(cfg);

    let (c0, c1) = (out.initial.centre_of_mass, out.last.centre_of_mass);
    println!(
        "{} steps, {} RHS evaluations, {} Newton iterations",
        out.stats.steps, out.stats.rhs_evals, out.stats.newton_iterations
    );
    println!(
        "max |ΔE|/E0 = {:.2e}, max |Δh| = {:.2e}, max |Δp_x| = {:.2e}",
        out.drift.energy_rel,
        out.drift.h,
        out.drift.px.unwrap_or(0.0)
    );
    println!(
        "centre of mass moved from ({:.4}, {:.4}) to ({:.4}, {:.4})",
        c0[0], c0[1], c1[0], c1[1]
    );
    println!("Θ1 upward zero crossings at t = {:.3?}", section.crossings);
    Ok(())
}
