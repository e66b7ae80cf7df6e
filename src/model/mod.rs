//! The physical model (docs/model.md): ring kinematics and springs ([`ring`]), the mechanical system
//! with its mass matrix, Hamiltonian right-hand side and invariants ([`system`]), and the three
//! variants the paper compares ([`variant`]), and the ring driven by a prescribed gait ([`gait`],
//! [`gait_system`], [`connection`]).

pub mod connection;
pub mod gait;
pub mod gait_system;
pub mod ring;
mod small;
pub mod system;
pub mod variant;

pub use crate::dynamics::{Invariants, Observation};
pub use gait::Gait;
pub use gait_system::GaitSystem;
pub use ring::{Ring, RingKind};
pub use system::System;
pub use variant::{InitialCondition, LockedMomentum, Variant};
