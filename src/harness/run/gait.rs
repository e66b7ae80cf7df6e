//! A run of a scenario with a `[gait]` (docs/model.md §9, docs/interface.md): the
//! [`GaitSystem`] under the variant's added-mass model, from zero total momentum unless the
//! scenario gives velocities, and the per-cycle measures of the swimming:
//!
//! ```text
//! displacement_per_cycle = (X(kT) − X(0)) / k        X: centre of mass of the cylinders
//! rotation_per_cycle     = ε (Θ̄(kT) − Θ̄(0)) / k      Θ̄ = mean Θ_i (radians)
//! work_per_cycle         = (W(kT) − W(0)) / k         k = ⌊t_end / T⌋ whole cycles
//! positive_work_per_cycle = (W⁺(kT) − W⁺(0)) / k      W⁺ = ∫ max(P, 0) dt, the actuators' input
//! efficiency             = |displacement_per_cycle| / positive_work_per_cycle
//! energy_balance_error   = max_steps |E − E0 − W| / max(max |W|, |E0|)
//! ```
//!
//! `X`, `Θ̄` and `W` at `kT` come from the method's dense output; the energy balance is checked
//! at every accepted step.

use super::{RunResult, RunSpec};
use crate::dynamics::Mechanical;
use crate::error::{Error, Result};
use crate::harness::scenario::gait::ScenarioGait;
use crate::integrators::{Observer, RunConfig, StepView};
use crate::model::{GaitSystem, Variant};
use serde::Serialize;

/// The `gait` object of `summary.json` and `run --json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct GaitSummary {
    /// Period `T` of the gait.
    pub period: f64,
    /// Whole cycles run, `k = ⌊t_end/T⌋`.
    pub cycles: usize,
    /// `(X(kT) − X(0))/k` of the cylinders' centre of mass (units a); `None` if `k = 0`.
    pub displacement_per_cycle: Option<[f64; 2]>,
    /// `(r0(kT) − r0(0))/k` of the ring centre (units a; fixed ring: zero).
    pub ring_displacement_per_cycle: Option<[f64; 2]>,
    /// Change of the ring's mean angle per cycle, `ε (Θ̄(kT) − Θ̄(0))/k` (radians).
    pub rotation_per_cycle: Option<f64>,
    /// `(W(kT) − W(0))/k`, the actuators' net work per cycle (units ρπa⁴ω_n²).
    pub work_per_cycle: Option<f64>,
    /// `(W⁺(kT) − W⁺(0))/k`, the work the actuators put in per cycle (`W⁺ = ∫ max(P, 0) dt`).
    pub positive_work_per_cycle: Option<f64>,
    /// Swimming efficiency `|displacement_per_cycle| / positive_work_per_cycle` (units a per
    /// ρπa⁴ω_n²); `None` without a whole cycle or without input work.
    pub efficiency: Option<f64>,
    /// `max |E − E0 − W| / max(max |W|, |E0|)` over every accepted step.
    pub energy_balance_error: f64,
}

/// What a gait run records besides the driver's samples.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitRun {
    /// The work `W` at each output sample (the `W` column of `trajectory.csv`).
    pub work: Vec<f64>,
    /// The summary.
    pub summary: GaitSummary,
}

/// One probed time: work, centre of mass, ring centre, mean angle.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Probe {
    work: f64,
    input: f64,
    com: [f64; 2],
    ring: [f64; 2],
    angle: f64,
}

/// Records [`Probe`]s on a grid of times by dense output, and the energy balance at every step.
struct GaitObserver {
    grid: Vec<f64>,
    next: usize,
    probes: Vec<Probe>,
    ns: usize,
    epsilon: f64,
    e0: f64,
    max_balance: f64,
    max_work: f64,
    buf: Vec<f64>,
}

impl GaitObserver {
    fn probe(&self, sys: &dyn Mechanical, t: f64, y: &[f64]) -> Result<Probe> {
        let o = sys.observe(t, y)?;
        let n = o.q.len() + 1 - self.ns;
        let th = &o.q[o.q.len() - n..];
        Ok(Probe {
            work: y[2 * self.ns],
            input: y[2 * self.ns + 1],
            com: o.centre_of_mass,
            ring: o.ring_centre,
            angle: self.epsilon * th.iter().sum::<f64>() / n as f64,
        })
    }
}

impl Observer for GaitObserver {
    fn observe(&mut self, s: &StepView) -> Result<()> {
        let w = s.state[2 * self.ns];
        self.max_work = self.max_work.max(w.abs());
        let balance = (s.invariants.energy - self.e0 - w).abs();
        self.max_balance = self.max_balance.max(balance);
        while self.next < self.grid.len() && self.grid[self.next] <= s.t * (1.0 + 1e-14) {
            let ts = self.grid[self.next];
            if (ts - s.t).abs() <= 1e-12 * s.t.abs().max(1.0) {
                self.buf.copy_from_slice(s.state);
            } else {
                s.stepper.interpolate(s.sys, ts, &mut self.buf)?;
            }
            let buf = self.buf.clone();
            let p = self.probe(s.sys, ts, &buf).map_err(|e| e.at_time(ts))?;
            self.probes.push(p);
            self.next += 1;
        }
        Ok(())
    }
}

/// Run `spec`, whose scenario has the gait `g`, with extra observers.
pub fn execute(
    spec: &RunSpec,
    g: &ScenarioGait,
    observers: Vec<&mut dyn Observer>,
) -> Result<RunResult> {
    super::check_budget(spec)?;
    let sc = &spec.scenario;
    if spec.variant == Variant::Locked {
        return Err(Error::input(
            sc.path.display().to_string(),
            "gait",
            "a ring with a gait cannot be run locked (variants: coupled, decoupled)",
        ));
    }
    let model = spec.fresh_model();
    let sys = GaitSystem::new(spec.variant.system(&sc.ring, &model), g.gait.clone())?;
    let ns = sys.free_dof();
    let rates: Option<Vec<f64>> = g.rates_given.then(|| {
        let (b, _) = sys.directions();
        (b.transpose() * nalgebra::DVector::from_column_slice(&sc.initial.qdot))
            .as_slice()
            .to_vec()
    });
    let y0 = sys
        .initial_state(&g.free, rates.as_deref())
        .map_err(|e| e.at_time(0.0))?;
    let e0 = sys
        .invariants(0.0, &y0, None)
        .map_err(|e| e.at_time(0.0))?
        .energy;
    let period = g.gait.period;
    let cycles = g.gait.cycles(spec.t_end);
    let n = spec.samples.max(2);
    let samples = (0..n).map(|k| spec.t_end * k as f64 / (n - 1) as f64);
    let mut grid: Vec<f64> = samples.collect();
    grid.extend((1..=cycles).map(|k| (k as f64 * period).min(spec.t_end)));
    grid.sort_by(f64::total_cmp);
    let mut obs = GaitObserver {
        grid: grid.clone(),
        next: 1,
        probes: Vec::new(),
        ns,
        epsilon: sc.ring.epsilon,
        e0,
        max_balance: 0.0,
        max_work: 0.0,
        buf: vec![0.0; y0.len()],
    };
    let first = obs.probe(&sys, 0.0, &y0).map_err(|e| e.at_time(0.0))?;
    obs.probes.push(first);
    let integrator = spec.method.integrator()?;
    let out = {
        let mut all: Vec<&mut dyn Observer> = vec![&mut obs];
        for o in observers {
            all.push(o);
        }
        let mut cfg = RunConfig::new(spec.t_end, spec.samples);
        cfg.max_steps = spec.budget();
        cfg.observers = std::cell::RefCell::new(all);
        integrator.integrate(&sys, &y0, &cfg)?
    };
    let mut summary = super::summarise(spec, &out, None);
    let gait = finish(&obs, &grid, period, cycles, spec.t_end, n);
    summary.gait = Some(gait.summary.clone());
    Ok(RunResult {
        spec: spec.clone(),
        output: out,
        summary,
        gait: Some(gait),
    })
}

/// The per-cycle measures and the work at the samples from the probes on `grid`.
fn finish(
    obs: &GaitObserver,
    grid: &[f64],
    period: f64,
    cycles: usize,
    t_end: f64,
    n: usize,
) -> GaitRun {
    let at = |t: f64| -> &Probe {
        let i = grid.partition_point(|g| *g < t - 1e-12 * t.abs().max(1.0));
        &obs.probes[i.min(obs.probes.len() - 1)]
    };
    let p0 = &obs.probes[0];
    let work: Vec<f64> = (0..n)
        .map(|k| at(t_end * k as f64 / (n - 1) as f64).work)
        .collect();
    let per = (cycles > 0).then(|| {
        let pk = at((cycles as f64 * period).min(t_end));
        let k = cycles as f64;
        (
            [(pk.com[0] - p0.com[0]) / k, (pk.com[1] - p0.com[1]) / k],
            [(pk.ring[0] - p0.ring[0]) / k, (pk.ring[1] - p0.ring[1]) / k],
            (pk.angle - p0.angle) / k,
            (pk.work - p0.work) / k,
            (pk.input - p0.input) / k,
        )
    });
    let efficiency = per.and_then(|p| (p.4 > 0.0).then(|| p.0[0].hypot(p.0[1]) / p.4));
    let scale = obs.max_work.max(obs.e0.abs());
    GaitRun {
        work,
        summary: GaitSummary {
            period,
            cycles,
            displacement_per_cycle: per.map(|p| p.0),
            ring_displacement_per_cycle: per.map(|p| p.1),
            rotation_per_cycle: per.map(|p| p.2),
            work_per_cycle: per.map(|p| p.3),
            positive_work_per_cycle: per.map(|p| p.4),
            efficiency,
            energy_balance_error: if scale > 0.0 {
                obs.max_balance / scale
            } else {
                obs.max_balance
            },
        },
    }
}
