//! epuck-sim: a 2D simulator of the e-puck for the two-timescale learning system.
//!
//! It knows nothing of wire protocols. The virtual robot in `epuckd` drives a simulated
//! e-puck through the [`Body`] trait.

pub mod body;

pub use body::Body;
