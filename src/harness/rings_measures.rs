//! Measures of several rings in one fluid (issue 22, docs/model.md §8), read from the samples of
//! a run of a `[[rings]]` scenario: the distance between two ring centres over time, the closest
//! approach of their cylinders, the energy one ring receives from another, and the relative
//! phase of two oscillating rings. Rings are numbered from 0 here (1-based in files and
//! messages). Units: lengths a, time 1/ω_n, energies ρπa²·a²ω_n², phases radians.

use crate::error::{Error, Result};
use crate::harness::RunResult;
use crate::model::RingKind;

/// `(t, |r_O,a − r_O,b|)` at every sample.
pub fn centre_distance(r: &RunResult, a: usize, b: usize) -> Result<Vec<(f64, f64)>> {
    check(r, a, b)?;
    Ok(r.output
        .samples
        .iter()
        .map(|s| {
            let (ca, cb) = (s.obs.rings[a].ring_centre, s.obs.rings[b].ring_centre);
            (s.t, (ca[0] - cb[0]).hypot(ca[1] - cb[1]))
        })
        .collect())
}

/// The closest approach of rings `a` and `b` over the samples: `(t, gap)` with `gap` the
/// smallest `|r_i − r_j| − a_i − a_j` over cylinders `i` of `a` and `j` of `b` (0 at contact).
pub fn closest_approach(r: &RunResult, a: usize, b: usize) -> Result<(f64, f64)> {
    check(r, a, b)?;
    let rings = &r.spec.scenario.rings;
    let centres = |k: usize, q: &[f64]| -> Vec<[f64; 2]> {
        let s = &rings[k];
        let mut c = s.ring.centres(q);
        if s.ring.kind == RingKind::Fixed {
            c.iter_mut()
                .for_each(|x| *x = [x[0] + s.centre[0], x[1] + s.centre[1]]);
        }
        c
    };
    let mut best = (0.0, f64::INFINITY);
    for s in &r.output.samples {
        let (ca, cb) = (centres(a, &s.obs.rings[a].q), centres(b, &s.obs.rings[b].q));
        for (i, x) in ca.iter().enumerate() {
            for (j, y) in cb.iter().enumerate() {
                let gap = (x[0] - y[0]).hypot(x[1] - y[1])
                    - rings[a].ring.radii[i]
                    - rings[b].ring.radii[j];
                if gap < best.1 {
                    best = (s.t, gap);
                }
            }
        }
    }
    Ok(best)
}

/// Energy received by ring `to` from ring `from`: `(t, max_t (E_to(t) − E_to(0)) / E_from(0))`,
/// with `E_r` the ring's share of the energy (`½ q̇_r·p_r + U_r`, the shares sum to E), and
/// the first time it is reached.
pub fn energy_transfer(r: &RunResult, from: usize, to: usize) -> Result<(f64, f64)> {
    check(r, from, to)?;
    let first = &r.output.initial.rings;
    let (e_from, e_to) = (first[from].energy, first[to].energy);
    if e_from <= 0.0 {
        return Err(measure_error(
            r,
            format!("ring {} starts with no energy", from + 1),
        ));
    }
    let mut best = (0.0, f64::NEG_INFINITY);
    for s in &r.output.samples {
        let gain = (s.obs.rings[to].energy - e_to) / e_from;
        if gain > best.1 {
            best = (s.t, gain);
        }
    }
    Ok(best)
}

/// Relative phase of the oscillations of normal mode `mode` (1-based, `Γ = VᵀΘ`,
/// docs/model.md §6) of rings `a` and `b`: at every upward zero crossing of ring `a`'s `Γ_mode`
/// (linear interpolation between samples), `2π (t_b − t_a) / T` wrapped into (−π, π], with
/// `t_b` ring `b`'s nearest upward crossing and `T` ring `a`'s mean period. `(t_a, phase)`
/// pairs; fewer than two crossings of either ring: empty.
pub fn relative_phase(r: &RunResult, a: usize, b: usize, mode: usize) -> Result<Vec<(f64, f64)>> {
    check(r, a, b)?;
    let (ta, tb) = (crossings(r, a, mode)?, crossings(r, b, mode)?);
    if ta.len() < 2 || tb.len() < 2 {
        return Ok(Vec::new());
    }
    let period = (ta[ta.len() - 1] - ta[0]) / (ta.len() - 1) as f64;
    let tau = 2.0 * std::f64::consts::PI;
    Ok(ta
        .iter()
        .map(|&t| {
            let near = tb
                .iter()
                .copied()
                .min_by(|x, y| (x - t).abs().total_cmp(&(y - t).abs()))
                .expect("crossings");
            let mut ph = tau * (near - t) / period;
            ph -= tau * (ph / tau).round();
            if ph <= -std::f64::consts::PI {
                ph += tau;
            }
            (t, ph)
        })
        .collect())
}

/// The relative phases of [`relative_phase`] unwrapped (each step taken into (−π, π]).
pub fn unwrap_phase(phases: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let tau = 2.0 * std::f64::consts::PI;
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(phases.len());
    for &(t, p) in phases {
        let v = match out.last() {
            None => p,
            Some(&(_, prev)) => {
                let step = p - prev;
                prev + step - tau * (step / tau).round()
            }
        };
        out.push((t, v));
    }
    out
}

/// `max − min` of the unwrapped relative phase ([`unwrap_phase`]); `None` without phases.
pub fn phase_range(phases: &[(f64, f64)]) -> Option<f64> {
    let u = unwrap_phase(phases);
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.1), hi.max(p.1))
        });
    (!u.is_empty()).then_some(hi - lo)
}

/// Upward zero crossings of ring `k`'s `Γ_mode`.
fn crossings(r: &RunResult, k: usize, mode: usize) -> Result<Vec<f64>> {
    let ring = &r.spec.scenario.rings[k].ring;
    if mode == 0 || mode > ring.n {
        return Err(measure_error(
            r,
            format!("mode {mode} of a ring of {}", ring.n),
        ));
    }
    let v = ring.modes();
    let o = ring.offset();
    let gamma = |q: &[f64]| -> f64 { (0..ring.n).map(|i| v[(i, mode - 1)] * q[o + i]).sum() };
    let mut out = Vec::new();
    let s = &r.output.samples;
    for w in s.windows(2) {
        let (g0, g1) = (gamma(&w[0].obs.rings[k].q), gamma(&w[1].obs.rings[k].q));
        if g0 < 0.0 && g1 >= 0.0 {
            out.push(w[0].t + (w[1].t - w[0].t) * (-g0) / (g1 - g0));
        }
    }
    Ok(out)
}

fn measure_error(r: &RunResult, reason: String) -> Error {
    Error::input(r.spec.scenario.path.display().to_string(), "rings", reason)
}

/// Both rings exist in the run (a `[[rings]]` scenario) and differ.
fn check(r: &RunResult, a: usize, b: usize) -> Result<()> {
    let n = r.output.initial.rings.len();
    if a >= n || b >= n || a == b {
        let reason = format!("rings {} and {} of a run of {n} rings", a + 1, b + 1);
        return Err(measure_error(r, reason));
    }
    Ok(())
}
