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
    ConstantOp, NalgebraContext, NalgebraMat, NalgebraVec, NonLinearOp, OdeBuilder, OdeEquations,
    OdeEquationsRef, OdeSolverMethod, OdeSolverState, OdeSolverStopReason, Op, ParameterisedOp,
    RkState, Tableau, UnitCallable, VectorCommon,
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

/// Hamilton's equations as diffsol's [`OdeEquations`], by hand rather than through
/// `OdeBuilder::rhs`: the closure form calls the RHS through a per-lane loop over batched
/// vectors and counts every call in a `RefCell` (~45 instructions per evaluation on fig. 5);
/// this calls [`Mechanical::rhs`] on the state's slice directly. One copyable value serves as the
/// equations, their right-hand side and their initial state.
#[derive(Clone, Copy)]
struct Hamilton<'s> {
    sys: &'s dyn Mechanical,
    y0: &'s [f64],
    /// The first error of the RHS, for the stepper to report (diffsol's RHS cannot fail).
    error: &'s RefCell<Option<Error>>,
    ctx: NalgebraContext,
}

impl Op for Hamilton<'_> {
    type T = f64;
    type V = NalgebraVec<f64>;
    type M = NalgebraMat<f64>;
    type C = NalgebraContext;
    fn nstates(&self) -> usize {
        self.y0.len()
    }
    fn nout(&self) -> usize {
        self.y0.len()
    }
    fn nparams(&self) -> usize {
        0
    }
    fn context(&self) -> &NalgebraContext {
        &self.ctx
    }
}

impl NonLinearOp for Hamilton<'_> {
    // inlined into diffsol's stage loop: left to itself LLVM calls it, and outlines the stage
    // too (+14 instructions per evaluation instead of -41 on fig. 5)
    #[inline(always)]
    fn call_inplace(&self, y: &NalgebraVec<f64>, t: f64, dy: &mut NalgebraVec<f64>) {
        let dy = dy.batch_as_mut_slice(0);
        if let Err(e) = self.sys.rhs(t, y.batch_as_slice(0), dy) {
            // Keep the first error; zeros keep diffsol away from NaNs until we stop.
            self.error.borrow_mut().get_or_insert(e);
            dy.fill(0.0);
        }
    }
}

impl ConstantOp for Hamilton<'_> {
    fn call_inplace(&self, _t: f64, y: &mut NalgebraVec<f64>) {
        y.batch_as_mut_slice(0).copy_from_slice(self.y0);
    }
}

impl<'a, 's> OdeEquationsRef<'a> for Hamilton<'s> {
    type Mass = ParameterisedOp<'a, UnitCallable<NalgebraMat<f64>>>;
    type Rhs = Hamilton<'s>;
    type Root = ParameterisedOp<'a, UnitCallable<NalgebraMat<f64>>>;
    type Init = Hamilton<'s>;
    type Out = ParameterisedOp<'a, UnitCallable<NalgebraMat<f64>>>;
    type Reset = ParameterisedOp<'a, UnitCallable<NalgebraMat<f64>>>;
}

impl<'s> OdeEquations for Hamilton<'s> {
    fn rhs(&self) -> Hamilton<'s> {
        *self
    }
    fn mass(&self) -> Option<<Self as OdeEquationsRef<'_>>::Mass> {
        None
    }
    fn init(&self) -> Hamilton<'s> {
        *self
    }
    fn set_params(&mut self, _p: &NalgebraVec<f64>) {}
    fn get_params(&self, _p: &mut NalgebraVec<f64>) {}
}

impl Integrator for Rk45 {
    fn integrate(&self, sys: &dyn Mechanical, y0: &[f64], cfg: &RunConfig) -> Result<RunOutput> {
        let error = RefCell::new(None);
        let fail = |reason: String| Error::Integrator {
            t: 0.0,
            method: "rk45".into(),
            reason,
        };
        let eqn = Hamilton {
            sys,
            y0,
            error: &error,
            ctx: NalgebraContext::default(),
        };
        let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
            .rtol(self.rtol)
            .atol([self.atol])
            .build_from_eqn(eqn)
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
