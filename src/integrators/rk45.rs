//! Adaptive explicit Runge–Kutta 5(4): diffsol's Tsit45 (Tsitouras, "Runge–Kutta pairs of order
//! 5(4) satisfying only the first column simplifying assumption", Comput. Math. Appl. 62, 2011),
//! on Hamilton's equations `y = (q, p)` (docs/model.md §4). Error control with `rtol`/`atol`; dense
//! output from diffsol's interpolant. Not structure preserving: energy and h drift in proportion
//! to the tolerance.

mod stages;

use super::{drive, Integrator, RunConfig, RunOutput, Stepper};
use crate::dynamics::Mechanical;
use crate::error::{Error, Result};
use diffsol::{
    NalgebraMat, OdeBuilder, OdeEquations, OdeSolverMethod, OdeSolverState, OdeSolverStopReason,
    RkState, Tableau, VectorCommon,
};
use stages::StageMat;
use std::cell::RefCell;

/// Tsit45 with a relative and an absolute tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk45 {
    /// Relative tolerance (default 1e-10).
    pub rtol: f64,
    /// Absolute tolerance on every component of (q, p) (default 1e-12).
    pub atol: f64,
}

impl Default for Rk45 {
    fn default() -> Self {
        Rk45 {
            rtol: 1e-10,
            atol: 1e-12,
        }
    }
}

struct Tsit<'a, Eqn, S> {
    solver: S,
    _eqn: std::marker::PhantomData<Eqn>,
    error: &'a RefCell<Option<Error>>,
    rejected0: usize,
}

impl<'a, Eqn, S> Stepper for Tsit<'a, Eqn, S>
where
    Eqn: OdeEquations<T = f64, V = diffsol::NalgebraVec<f64>> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    fn step(&mut self, _sys: &dyn Mechanical) -> Result<()> {
        let t = self.solver.state().t;
        let r = self.solver.step();
        if let Some(e) = self.error.borrow_mut().take() {
            return Err(e.at_time(t));
        }
        match r {
            Ok(OdeSolverStopReason::InternalTimestep | OdeSolverStopReason::TstopReached) => Ok(()),
            Ok(OdeSolverStopReason::RootFound(..)) => Ok(()),
            Err(e) => Err(Error::Integrator {
                t,
                method: "rk45".into(),
                reason: e.to_string(),
            }),
        }
    }

    fn time(&self) -> f64 {
        self.solver.state().t
    }

    fn state(&self) -> &[f64] {
        self.solver.state().y.inner().as_slice()
    }

    fn interpolate(&self, _sys: &dyn Mechanical, t: f64, out: &mut [f64]) -> Result<()> {
        let v = self.solver.interpolate(t).map_err(|e| Error::Integrator {
            t,
            method: "rk45".into(),
            reason: format!("dense output: {e}"),
        })?;
        out.copy_from_slice(v.inner().as_slice());
        Ok(())
    }

    /// Tsit45 is first-same-as-last: diffsol keeps `f(t, y)` of the accepted state in `dy`.
    fn derivative(&self) -> Option<&[f64]> {
        Some(self.solver.state().dy.inner().as_slice())
    }

    fn rejected(&self) -> usize {
        self.solver.get_statistics().number_of_error_test_failures - self.rejected0
    }

    fn variable_steps(&self) -> bool {
        true
    }
}

impl Integrator for Rk45 {
    fn integrate(&self, sys: &dyn Mechanical, y0: &[f64], cfg: &RunConfig) -> Result<RunOutput> {
        let error = RefCell::new(None);
        let fail = |reason: String| Error::Integrator {
            t: 0.0,
            method: "rk45".into(),
            reason,
        };
        let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
            .rtol(self.rtol)
            .atol([self.atol])
            .rhs(|y: &[f64], _p: &[f64], t: f64, dy: &mut [f64]| {
                if let Err(e) = sys.rhs(t, y, dy) {
                    // Keep the first error; zeros keep diffsol away from NaNs until we stop.
                    error.borrow_mut().get_or_insert(e);
                    dy.fill(0.0);
                }
            })
            .init(
                |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(y0),
                y0.len(),
            )
            .build()
            .map_err(|e| fail(e.to_string()))?;
        problem.ode_options.max_number_timesteps = usize::MAX;
        // `problem.tsit45()` with our stage matrix (see `stages`)
        let tableau = Tableau::<f64>::tsit45();
        let state = RkState::<_, StageMat>::new(&problem, tableau.order())
            .map_err(|e| fail(e.to_string()))?;
        let mut solver = problem
            .explicit_rk_solver::<StageMat>(state, tableau)
            .map_err(|e| fail(e.to_string()))?;
        if let Some(e) = error.borrow_mut().take() {
            return Err(e.at_time(0.0));
        }
        solver
            .set_stop_time(cfg.t_end)
            .map_err(|e| fail(e.to_string()))?;
        let rejected0 = solver.get_statistics().number_of_error_test_failures;
        let mut stepper = Tsit {
            solver,
            error: &error,
            rejected0,
            _eqn: std::marker::PhantomData,
        };
        drive(sys, &mut stepper, cfg)
    }
}
