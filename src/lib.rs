//! hydroring: verification harness for Tiron, Kanso & Newton (J. Fluid Mech. 2011),
//! "Hydrodynamically coupled oscillators". Conventions: `MODEL.md` (scaled variables, mass
//! matrix, invariants); file formats and CLI: `INTERFACE.md`.
//!
//! - [`model`]: the ring, its mass matrix, Hamiltonian right-hand side and invariants;
//! - [`added_mass`]: added-mass models behind the [`added_mass::AddedMass`] trait;
//! - [`integrators`]: time integrators behind [`integrators::Integrator`], one shared driver loop;
//! - [`harness`]: scenario and method files, runs, output.

pub mod added_mass;
pub mod error;
pub mod harness;
pub mod integrators;
pub mod model;
pub mod stability;

pub use error::{Error, Result};
