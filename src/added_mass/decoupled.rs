//! Decoupled added mass: self blocks `a_i² I₂` only (the ε → 0 limit of the coupling,
//! docs/model.md §3 "Added mass, decoupled"). Independent of the positions.

use super::{fill_self_blocks, zeroed, AddedMass, Pairwise};
use crate::error::Result;
use nalgebra::DMatrix;

/// `M_add = diag(a_i² I₂)`; all derivatives vanish.
#[derive(Debug, Clone, Copy, Default)]
pub struct Decoupled;

impl AddedMass for Decoupled {
    fn name(&self) -> &str {
        "decoupled"
    }

    fn pairwise(&self) -> Option<Pairwise> {
        Some(Pairwise::SelfOnly)
    }

    fn matrix(&self, _centres: &[[f64; 2]], radii: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        fill_self_blocks(radii, m);
        Ok(())
    }

    fn matrix_and_derivatives(
        &self,
        centres: &[[f64; 2]],
        radii: &[f64],
        m: &mut DMatrix<f64>,
        dm: &mut Vec<DMatrix<f64>>,
    ) -> Result<()> {
        fill_self_blocks(radii, m);
        zeroed(dm, 2 * centres.len(), 2 * centres.len());
        Ok(())
    }

    fn kinetic_gradient(
        &self,
        _centres: &[[f64; 2]],
        _radii: &[f64],
        _v: &[f64],
        g: &mut [f64],
    ) -> Result<()> {
        g.fill(0.0);
        Ok(())
    }
}
