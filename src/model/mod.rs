//! The physical model (docs/model.md): ring kinematics and springs ([`ring`]), the mechanical system
//! with its mass matrix, Hamiltonian right-hand side and invariants ([`system`]), the three
//! variants the paper compares ([`variant`]), several rings in one fluid ([`rings`]), and the
//! ring driven by a prescribed gait ([`gait`], [`gait_system`], [`connection`]).

pub mod connection;
pub mod gait;
pub mod gait_system;
mod locked_energy;
pub mod ring;
pub mod rings;
mod rings_observe;
mod small;
mod small_rings;
pub mod system;
pub mod variant;

pub use crate::dynamics::{Invariants, Observation, RingObservation};
pub use gait::Gait;
pub use gait_system::GaitSystem;
pub use ring::{Ring, RingKind};
pub use rings::Rings;
pub use system::System;
pub use variant::{InitialCondition, LockedMomentum, Variant};
