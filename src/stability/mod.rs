//! Stability of the ring's motion: periodic orbits, Floquet multipliers, Lyapunov exponents,
//! Poincaré sections and long runs. The paper's time windows can hide an instability (fig. 4b's
//! bounded rotation holds for t ≤ 2500 and not beyond); these tools measure it.
//!
//! - [`jacobian`]: `∂f/∂y` of Hamilton's equations (Richardson central differences, checked);
//! - [`variational`]: tangent dynamics `Ẇ = J(y) W` as a vector field, and the integration of
//!   the fields here by the explicit core (DOP853, per-step observers, dense output);
//! - [`symmetry`]: rotations / Euclidean motions and their momenta;
//! - [`shooting`]: (relative) periodic orbits by Gauss–Newton, brake-orbit form at rest;
//! - [`floquet`]: monodromy, multipliers, growth rates and symplectic checks;
//! - [`lyapunov`]: finite-time Lyapunov exponents with QR re-orthonormalisation;
//! - [`poincare`]: section detection as a step observer, CSV output.
//!
//! Numerics only: the `hydroring stability` command (`harness/stability.rs`) and the long-time
//! study (`harness/long_time.rs`: window means of Γ1 over long runs and their exponential growth
//! rate) are in the harness, which builds on this module.

pub mod floquet;
pub mod jacobian;
pub mod lyapunov;
pub mod poincare;
pub mod shooting;
pub mod symmetry;
pub mod variational;

pub use variational::Tolerances;
