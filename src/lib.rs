//! hydroring: verification harness for Tiron, Kanso & Newton (J. Fluid Mech. 2011),
//! "Hydrodynamically coupled oscillators". Conventions: `docs/model.md` (scaled variables, mass
//! matrix, invariants); file formats and CLI: `docs/interface.md`.
//!
//! - [`error`], [`console`], [`expr`] (the arithmetic expressions of input files): the bottom;
//! - [`dynamics`]: what an integrator needs of a system ([`dynamics::VectorField`],
//!   [`dynamics::Mechanical`]), the bottom layer;
//! - [`model`]: the ring, its mass matrix, Hamiltonian right-hand side and invariants;
//! - [`added_mass`]: added-mass models behind the [`added_mass::AddedMass`] trait;
//! - [`integrators`]: time integrators behind [`integrators::Integrator`], one shared driver loop;
//! - [`stability`]: periodic orbits, Floquet multipliers, Lyapunov exponents, Poincaré sections;
//! - [`harness`]: scenario and method files, runs, claims, plots, the report, the gate and the
//!   commands.
//!
//! `examples/custom_ring.rs` builds a ring in Rust and integrates it with an observer.

#![warn(missing_docs)]

pub mod added_mass;
pub mod console;
pub mod dynamics;
pub mod error;
pub mod expr;
pub mod harness;
pub mod integrators;
pub mod model;
pub mod stability;

pub use error::{Error, Result};
