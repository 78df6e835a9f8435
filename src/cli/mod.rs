//! Command-line front ends. Each module defines `Args` (clap) and `main(Args)`.

pub mod check;
pub mod evolve;
pub mod logging;
pub mod run;
pub mod seeds;
pub mod sim;
pub mod virtual_robot;
