//! Long-term learning (paper §4): the genetic algorithm that evolves antibody sets in the
//! simulator and hands the fittest to the idiotypic AIS as seeds.
//!
//! * [`fitness`] — task time with the door penalties, eqs 1 and 2, solution quality;
//! * [`selection`] — roulette wheel, two distinct parents per child (§4.3);
//! * [`stopping`] — Table 3 and the §6.4 criterion;
//! * [`diversity`] — `Z_U`, `Z_S` (eq 13, Table 5);
//! * [`operators`] — complete replacement, crossover by type and mutation (§4.3);
//! * [`evaluation`] — evaluation runs in world1 / world2 through the sim's supervisor, and
//!   [`evaluation::LtlProblem`], the LTL as a GA problem;
//! * [`ltl`] — the LTL evaluation controller with the behaviour array row `B_i·` (§4.2);
//! * [`through_link`] — the same evaluation over the wire protocol and the virtual robot;
//! * [`plot`] — the convergence PNG;
//! * [`seeding`] — the seeds file of a finished run, and the §6.4 re-runs until the target
//!   is met;
//! * [`engine`] — the generation loop over one or five autonomous populations, with
//!   evaluations in parallel (rayon) and every random stream derived from
//!   (run seed, generation, population, individual), so results do not depend on the thread
//!   count, and a resumable [`checkpoint`] after every generation.
//! * [`error`] — the GA's error type, and [`knobs`] — its knobs ([`GaKnobs`]) and the seed
//!   derivation every random stream comes from (both below every other part);
//! * [`record`] — a run's parameters and per-generation record, the data the engine
//!   produces and the checkpoint stores (below both, so the checkpoint does not import the
//!   engine);
//! * [`run`] — what one evaluation run is given (`[eval]`) and what it reports, shared by
//!   the direct and the through-link path (below both, so `through_link` does not import
//!   `evaluation`).
//!
//! Where the paper is silent the defaults of docs/algorithm.md §5 are used, each a field of
//! [`GaKnobs`].

pub mod checkpoint;
pub mod diversity;
pub mod engine;
pub mod error;
pub mod evaluation;
pub mod fitness;
pub mod knobs;
pub mod ltl;
pub mod operators;
pub mod plot;
pub mod record;
pub mod run;
pub mod seeding;
pub mod selection;
pub mod stopping;
pub mod through_link;

pub use checkpoint::Checkpoint;
pub use engine::{Evaluated, Ga, GaResult, Problem, StepOutcome};
pub use error::GaError;
pub use fitness::RunOutcome;
pub use knobs::{FailureTime, GaKnobs, StoredE, derive_seed};
pub use record::{GaParams, GenerationRecord};
pub use stopping::{Assessed, StopReason, StoppingRule, Tolerance};
