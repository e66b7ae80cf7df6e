//! The panels of the section "Several rings in one fluid" ([`super::rings`]), per scenario with
//! the comparison method: the rings' energy shares `E_r/E(0)` against time and, where a ring is
//! free, the distance between the centres of rings 1 and 2 against time and the ring centres'
//! paths in the plane, one line per model (and the decoupled run). Files `rings/NAME/{distance,energy,paths}.svg`.

use super::rings::RingsResults;
use crate::error::Result;
use crate::harness::execute::{Outcome, Results};
use crate::harness::plots::chart::{decimate, palette, Chart, Series, MAX_POINTS};
use crate::harness::plots::PlotSink;
use crate::harness::run::RunResult;
use crate::harness::scenario::Scenario;
use crate::model::{LockedMomentum, RingKind, Variant};

/// `(label, run)` of the comparison method: every model's coupled run, then the decoupled one.
fn runs<'a>(
    g: &RingsResults,
    lookup: &Results<'a>,
    sc: &Scenario,
    method: &str,
) -> Vec<(String, &'a RunResult)> {
    let mut out = Vec::new();
    let ok = |o: Option<&'a Outcome>| o.and_then(|o| o.result.as_ref().ok().map(|r| &**r));
    for (model, _) in &g.methods {
        let o = lookup.get(
            &sc.name,
            method,
            model,
            Variant::Coupled,
            LockedMomentum::Total,
        );
        if let Some(r) = ok(o) {
            out.push((model.clone(), r));
        }
    }
    if sc.variants.contains(&Variant::Decoupled) {
        let model = g.methods.first().map_or("", |(m, _)| m.as_str());
        let o = lookup.get(
            &sc.name,
            method,
            model,
            Variant::Decoupled,
            LockedMomentum::Total,
        );
        if let Some(r) = ok(o) {
            out.push(("decoupled".into(), r));
        }
    }
    out
}

/// One line per run and ring (`rings` of them), `f(run, ring, sample) = (x, y)`; time series
/// (`decimated`) keep at most [`MAX_POINTS`] points.
fn lines(
    runs: &[(String, &RunResult)],
    rings: usize,
    decimated: bool,
    f: impl Fn(&RunResult, usize, usize) -> (f64, f64),
) -> Vec<Series> {
    let mut out = Vec::new();
    for (k, (label, r)) in runs.iter().enumerate() {
        for ring in 0..rings {
            let pts: Vec<(f64, f64)> = (0..r.output.samples.len()).map(|i| f(r, ring, i)).collect();
            let label = match rings {
                1 => label.clone(),
                _ => format!("{label}, ring {}", ring + 1),
            };
            let color = palette(k * rings.max(1) + ring);
            let pts = match decimated {
                true => decimate(&pts, MAX_POINTS),
                false => pts,
            };
            out.push(Series::line(label, pts, color));
        }
    }
    out
}

/// The panels of every scenario of the study (comparison method); `(scenario, files)`.
pub fn draw(
    g: &RingsResults,
    sink: &mut PlotSink,
    method: &str,
) -> Result<Vec<(String, Vec<String>)>> {
    let lookup = Results::new(&g.outcomes);
    let mut out = Vec::new();
    for sc in &g.scenarios {
        let runs = runs(g, &lookup, sc, method);
        if runs.is_empty() {
            continue;
        }
        let title = |what: &str| format!("{what}, {method}  [{}]", sc.name);
        let mut files = Vec::new();
        let free = sc.rings.iter().any(|s| s.ring.kind == RingKind::Free);
        let mut ch = Chart::new(
            title("distance between the centres of rings 1 and 2"),
            "t (units 1/ω_n)",
            "d (units a)",
        );
        ch.series = lines(&runs, 1, true, |r, _, i| {
            let s = &r.output.samples[i];
            let (a, b) = (s.obs.rings[0].ring_centre, s.obs.rings[1].ring_centre);
            (s.t, (a[0] - b[0]).hypot(a[1] - b[1]))
        });
        if free {
            files.push(sink.write(&format!("{}/distance.svg", sc.name), &ch)?);
        }
        let n = sc.rings.len();
        let mut ch = Chart::new(
            title("energy shares E_r / E(0)"),
            "t (units 1/ω_n)",
            "E_r / E(0)",
        );
        ch.series = lines(&runs, n, true, |r, k, i| {
            let s = &r.output.samples[i];
            let e0 = r.output.initial.total.energy.abs().max(1e-300);
            (s.t, s.obs.rings[k].energy / e0)
        });
        files.push(sink.write(&format!("{}/energy.svg", sc.name), &ch)?);
        if free {
            let mut ch = Chart::new(
                title("ring centres in the plane"),
                "x (units a)",
                "y (units a)",
            );
            ch.equal_aspect = true;
            ch.series = lines(&runs, n, false, |r, k, i| {
                let c = r.output.samples[i].obs.rings[k].ring_centre;
                (c[0], c[1])
            });
            files.push(sink.write(&format!("{}/paths.svg", sc.name), &ch)?);
        }
        out.push((sc.name.clone(), files));
    }
    Ok(out)
}
