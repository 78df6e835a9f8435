//! The GA's errors (long-term learning, paper §4): one type for every part of `ga`.

/// Errors of the GA.
#[derive(Debug, thiserror::Error)]
pub enum GaError {
    /// An absolute fitness that eq 1 cannot use.
    #[error("absolute fitness of individual {index} is {value}; it must be finite and > 0")]
    BadFitness {
        /// Index of the individual in its population.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Eq 1 over nothing.
    #[error("population is empty")]
    EmptyPopulation,
    /// Roulette selection of two distinct parents needs two candidates.
    #[error(
        "need at least 2 individuals with positive relative fitness to pick two distinct parents, have {0}"
    )]
    PopulationTooSmall(usize),
    /// A parameter out of range.
    #[error("invalid GA parameter {field} = {value}: {why}")]
    BadParam {
        /// Parameter name.
        field: &'static str,
        /// Its value, printed.
        value: String,
        /// What is allowed.
        why: &'static str,
    },
    /// A checkpoint could not be read, written or used.
    #[error("checkpoint {path}: {why}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What went wrong.
        why: String,
    },
    /// No attempt met the target (§6.4).
    #[error(
        "no GA run met the target in {attempts} attempt(s): {summary}; raise --attempts or check the knobs"
    )]
    TargetNotMet {
        /// Runs made.
        attempts: usize,
        /// One line per attempt.
        summary: String,
    },
    /// An evaluation run failed.
    #[error(
        "evaluation of generation {generation}, population {population}, individual {individual}: {why}"
    )]
    Evaluation {
        /// Generation number.
        generation: u32,
        /// Population index.
        population: usize,
        /// Individual index.
        individual: usize,
        /// What went wrong.
        why: String,
    },
}
