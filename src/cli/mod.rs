//! Command-line front ends. Each module defines `Args` (clap) and `main(Args)`.

pub mod evolve;
pub mod run;
pub mod seeds;
pub mod sim;
pub mod virtual_robot;
