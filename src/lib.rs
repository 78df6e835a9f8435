//! epuckd: the two-timescale learning system of Whitbrook, Aickelin & Garibaldi on e-puck
//! robots.
//!
//! * The learning core — [`antigen`], [`antibody`], [`rl`], [`ais`], [`hdc`],
//!   [`controller`], [`seeds`], [`config`], [`paper`], and under them the crate-private
//!   range checks of `validate` — is sans-IO and deterministic: no tokio, no clock, no I/O;
//!   randomness only from a seeded RNG passed in.
//! * [`proto`] holds one `tokio_util::codec` codec per wire format; [`link`] turns serial
//!   ports, TCP sockets and in-memory pipes into byte streams and runs the session with a
//!   robot; [`virtual_robot`] is the robot side of every protocol over a simulated body.
//! * [`ga`] is the long-term learning phase (§4) and [`daemon`] the 192 ms loop (§5).

pub mod atomic;
pub mod frame;

pub mod ais;
pub mod antibody;
pub mod antigen;
pub mod config;
pub mod controller;
pub mod hdc;
pub mod paper;
pub mod rl;
pub mod runs;
pub mod seeds;
pub mod teleop;
pub mod trial;
pub(crate) mod validate;

pub mod record;

pub mod link;
pub mod proto;
pub mod virtual_robot;

pub mod daemon;
pub mod ga;
pub mod observe;
