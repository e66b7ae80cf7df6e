//! The evaluation of the measures declared in [`crate::harness::scenario::measures`] on the runs
//! of a scenario (window means, Γ projections, path statistics of [`analysis`]).

use super::super::analysis;
use super::super::rings_measures;
use super::super::run::RunResult;
use super::super::scenario::measures::{Measure, MeasureArgs, Quantity};

type R<T> = std::result::Result<T, String>;

/// The fixed-ring angular-momentum split `(h_Γ, h_rot)` of a run, shared between measures.
pub type Split = std::rc::Rc<(Vec<f64>, Vec<f64>)>;

/// The value of `m` on run `r` (and `other`, the `against` run of the difference measures).
/// `split` gives the fixed-ring angular-momentum split of `r` (computed once per run).
pub fn evaluate(
    m: Measure,
    a: &MeasureArgs,
    r: &RunResult,
    other: Option<&RunResult>,
    split: &dyn Fn(&RunResult) -> R<Split>,
) -> R<f64> {
    use Measure::*;
    let t = || analysis::times(r);
    Ok(match m {
        Displacement | Turning | PathLength => {
            let s = analysis::path_stats(&t(), &analysis::path(r, a.point));
            match m {
                Displacement => s.displacement,
                PathLength => s.length,
                _ => s.turning_deg.map(f64::abs).unwrap_or(f64::NAN),
            }
        }
        XDrift | XFitR2 => {
            let x: Vec<f64> = analysis::path(r, a.point).iter().map(|v| v[0]).collect();
            let (slope, _, r2) = analysis::linear_fit(&t(), &x);
            if m == XDrift {
                (slope * r.spec.t_end).abs()
            } else {
                r2
            }
        }
        PathDifference => analysis::path_difference(
            &analysis::path(r, a.point),
            &analysis::path(other.ok_or("no second run")?, a.point),
        ),
        GammaLast | GammaGrowth | GammaDrift | GammaRange | GammaMaxAbs => gamma(m, a.mode, r)?,
        NetRotation => {
            let th = analysis::mean_theta(r);
            let (last, first) = (window(r, &th, 0.9, 1.0), window(r, &th, 0.0, 0.1));
            (r.spec.scenario.ring.epsilon * (last - first)).abs()
        }
        HGammaMaxAbs | HRotMaxAbs | HRotHalfRange | HRotMeanAbs | HRotSignFraction
        | HRotRunningMean => h_split(m, a, r, &*split(r)?),
        TotalDeviation | TotalScale | BodyExchange | BodyDifference | InitialValue => {
            invariant(m, a, r, other)?
        }
        P0 => {
            let p = &r.output.initial.total;
            p.px.unwrap_or(0.0).hypot(p.py.unwrap_or(0.0))
        }
        DisplacementPerCycle | RotationPerCycle | WorkPerCycle | PositiveWorkPerCycle
        | SwimmingEfficiency | EnergyBalanceError => per_cycle(m, a, r)?,
        CentreDistanceChange | ClosestApproach | ClosestApproachTime | EnergyTransfer
        | EnergyTransferTime | RelativePhaseRange => rings(m, a, r)?,
    })
}

/// The measures of several rings ([`rings_measures`]).
fn rings(m: Measure, a: &MeasureArgs, r: &RunResult) -> R<f64> {
    let [x, y] = a.rings;
    let e = |e: crate::error::Error| e.to_string();
    Ok(match m {
        Measure::CentreDistanceChange => {
            let d = rings_measures::centre_distance(r, x, y).map_err(e)?;
            match (d.first(), d.last()) {
                (Some(a), Some(b)) => b.1 - a.1,
                _ => return Err("no samples".into()),
            }
        }
        Measure::ClosestApproach => rings_measures::closest_approach(r, x, y).map_err(e)?.1,
        Measure::ClosestApproachTime => rings_measures::closest_approach(r, x, y).map_err(e)?.0,
        Measure::EnergyTransfer => rings_measures::energy_transfer(r, x, y).map_err(e)?.1,
        Measure::EnergyTransferTime => rings_measures::energy_transfer(r, x, y).map_err(e)?.0,
        _ => {
            let ph = rings_measures::relative_phase(r, x, y, a.mode).map_err(e)?;
            rings_measures::phase_range(&ph).unwrap_or(f64::NAN)
        }
    })
}

/// The gait measures (`docs/model.md` §8) from the run's gait summary.
fn per_cycle(m: Measure, a: &MeasureArgs, r: &RunResult) -> R<f64> {
    use super::super::scenario::measures::PathPoint;
    let g = r
        .summary
        .gait
        .as_ref()
        .ok_or("a gait measure needs a scenario with a [gait]")?;
    let none = || format!("no whole cycle of the gait (T = {}) in the run", g.period);
    let d = match a.point {
        PathPoint::CentreOfMass => g.displacement_per_cycle,
        PathPoint::RingCentre => g.ring_displacement_per_cycle,
    };
    let dist = d.map(|d| d[0].hypot(d[1]));
    let v = match m {
        Measure::DisplacementPerCycle => dist,
        Measure::RotationPerCycle => g.rotation_per_cycle,
        Measure::WorkPerCycle => g.work_per_cycle,
        Measure::PositiveWorkPerCycle => g.positive_work_per_cycle,
        Measure::SwimmingEfficiency => match (dist, g.positive_work_per_cycle) {
            (Some(x), Some(w)) if w > 0.0 => Some(x / w),
            (Some(_), Some(_)) => Some(f64::NAN),
            _ => None,
        },
        _ => Some(g.energy_balance_error),
    };
    v.ok_or_else(none)
}

/// Mean of `y` over `[a, b] · t_end`.
fn window(r: &RunResult, y: &[f64], a: f64, b: f64) -> f64 {
    let te = r.spec.t_end;
    analysis::window_mean(&analysis::times(r), y, a * te, b * te)
}

fn gamma(m: Measure, mode: usize, r: &RunResult) -> R<f64> {
    let g = analysis::gamma(r)
        .into_iter()
        .nth(mode - 1)
        .ok_or_else(|| format!("the ring has no mode {mode}"))?;
    let (last, mid, first) = (
        window(r, &g, 0.9, 1.0),
        window(r, &g, 0.45, 0.55),
        window(r, &g, 0.0, 0.1),
    );
    Ok(match m {
        Measure::GammaLast => last.abs(),
        Measure::GammaGrowth => last.abs() / mid.abs().max(1e-300),
        Measure::GammaDrift => (last - first).abs(),
        Measure::GammaRange => analysis::range(&g),
        _ => analysis::max_abs(&g),
    })
}

fn h_split(m: Measure, a: &MeasureArgs, r: &RunResult, split: &(Vec<f64>, Vec<f64>)) -> f64 {
    let (hg, hr) = split;
    match m {
        Measure::HGammaMaxAbs => analysis::max_abs(hg),
        Measure::HRotMaxAbs => analysis::max_abs(hr),
        Measure::HRotHalfRange => 0.5 * analysis::range(hr),
        Measure::HRotMeanAbs => (hr.iter().sum::<f64>() / hr.len().max(1) as f64).abs(),
        _ => {
            let rm = analysis::running_mean(&analysis::times(r), hr, a.window.unwrap_or(1.0));
            let avg = rm.iter().map(|p| p.1).sum::<f64>() / rm.len().max(1) as f64;
            if m == Measure::HRotRunningMean {
                return avg;
            }
            rm.iter().filter(|p| p.1 * avg > 0.0).count() as f64 / rm.len().max(1) as f64
        }
    }
}

/// The body-only part of `q` at every sample of `r`.
fn body_series(r: &RunResult, q: Quantity) -> Vec<f64> {
    r.output
        .samples
        .iter()
        .filter_map(|s| q.of(&s.obs.body))
        .collect()
}

fn invariant(m: Measure, a: &MeasureArgs, r: &RunResult, other: Option<&RunResult>) -> R<f64> {
    let q = a.quantity.ok_or("no quantity")?;
    let tot0 = q
        .of(&r.output.initial.total)
        .ok_or_else(|| format!("a fixed ring has no {}", q.symbol()))?;
    let inv = &r.summary.invariants;
    match m {
        Measure::InitialValue => return Ok(tot0),
        Measure::TotalScale if q == Quantity::Energy => return Ok(1.0),
        Measure::TotalScale => return Ok(tot0.abs().max(1.0)),
        Measure::TotalDeviation if q == Quantity::Energy => return Ok(inv.max_rel_drift.energy),
        Measure::TotalDeviation => {
            let d = &inv.max_abs_drift;
            let dev = match q {
                Quantity::H => Some(d.h),
                Quantity::Px => d.px,
                _ => d.py,
            };
            return dev.ok_or_else(|| format!("no deviation of {} recorded", q.symbol()));
        }
        _ => {}
    }
    let body = body_series(r, q);
    let scale = tot0.abs().max(analysis::max_abs(&body)).max(1e-12);
    if m == Measure::BodyExchange {
        return Ok(analysis::range(&body) / scale);
    }
    let bd = body_series(other.ok_or("no second run")?, q);
    let diff = body
        .iter()
        .zip(&bd)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    Ok(diff / scale)
}
