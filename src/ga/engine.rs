//! The generation loop (§4.2–4.3) over one population or several autonomous populations
//! that never interbreed.
//!
//! Per generation: every individual is evaluated (in parallel with rayon; each evaluation's
//! RNG is seeded from (run seed, generation, population, individual)); the robots assessed
//! for convergence — the `knobs.assessed` (5) fittest of a single population, or the single
//! fittest of each population — are summarised and the stopping criteria tested; if the GA
//! goes on, each population breeds its next generation by roulette selection (eq 1) of two
//! distinct parents per child. The loop is driven one generation at a time by
//! [`Ga::step`], so the caller can save a [`Checkpoint`] and show progress in between.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::checkpoint::{CHECKPOINT_FORMAT, Checkpoint};
use super::diversity::{SIGMA_S, SIGMA_U, diversity};
use super::error::GaError;
use super::fitness::{RunOutcome, absolute_fitness, relative_fitness, solution_quality};
use super::knobs::derive_seed;
use super::selection::roulette_pair;
use super::stopping::{self, Assessed, StopReason};

// The run's parameters and per-generation record live in `record` (the checkpoint stores
// them too); re-exported so `ga::engine::GaParams` and `ga::engine::GenerationRecord` still
// name them.
pub use super::record::{GaParams, GenerationRecord};

/// Random-stream tags for [`derive_seed`].
const STREAM_INIT: u64 = 1;
const STREAM_EVAL: u64 = 2;
const STREAM_BREED: u64 = 3;

/// What the GA evolves and how one individual is evaluated. The GA itself only needs
/// fitness; the genome, its evaluation and its breeding are the problem's.
pub trait Problem: Sync {
    /// One robot's genome (in the paper, the behaviour array row `B_i·`).
    type Genome: Clone + Send + Sync + Serialize + DeserializeOwned;

    /// A description of the problem (world, antigens, limits, ...) stored in checkpoints
    /// and compared on resume.
    fn describe(&self) -> serde_json::Value;

    /// An individual of generation 0 (in the paper: every behaviour null).
    fn initial(&self, rng: &mut ChaCha8Rng) -> Self::Genome;

    /// Run one evaluation. Returns the genome as it stands at the end of the run (the LTL's
    /// RL may replace behaviours during the run) and the supervisor's outcome.
    fn evaluate(
        &self,
        genome: &Self::Genome,
        rng: ChaCha8Rng,
    ) -> Result<(Self::Genome, RunOutcome), String>;

    /// Breed one child from two distinct parents (§4.3: replacement, crossover, mutation).
    fn breed(
        &self,
        first: &Self::Genome,
        second: &Self::Genome,
        rng: &mut ChaCha8Rng,
    ) -> Self::Genome;

    /// The type `U` and speed `S` of the genome's antibody per antigen (`None` for a null
    /// entry), for the diversity scores of eq 13.
    fn type_and_speed(&self, genome: &Self::Genome) -> Vec<(Option<u8>, Option<u16>)>;
}

/// One evaluated individual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluated<G> {
    /// The genome at the end of its evaluation run.
    pub genome: G,
    /// The supervisor's report of the (last) run.
    pub outcome: RunOutcome,
    /// `^L T` with the failure penalty applied (the mean over `knobs.runs` runs).
    pub task_time: f64,
    /// `^L C` (the mean over `knobs.runs` runs).
    pub collisions: f64,
    /// Absolute fitness `^L f` (eq 2) of those means.
    pub fitness: f64,
    /// Simulated seconds of all its runs.
    pub sim_s: f64,
}

/// The end of a GA run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaResult<G> {
    /// The run's parameters.
    pub params: GaParams,
    /// Number of generations evaluated.
    pub generations: u32,
    /// The stopping criterion met, or `None` when `max_generations` ended the run.
    pub reason: Option<StopReason>,
    /// One record per generation.
    pub history: Vec<GenerationRecord>,
    /// The robots passed to the AIS: the assessed robots of the final generation — the
    /// fittest first for a single population, or the fittest of each population in
    /// population order.
    pub chosen: Vec<Evaluated<G>>,
}

/// The result of [`Ga::step`].
#[derive(Debug, Clone)]
pub enum StepOutcome<G> {
    /// The GA goes on: the record of the generation just evaluated and the next state.
    Continue(GenerationRecord, Checkpoint<G>),
    /// The GA has stopped.
    Finished(GaResult<G>),
}

/// A GA over a [`Problem`].
#[derive(Debug)]
pub struct Ga<'a, P> {
    problem: &'a P,
    params: GaParams,
}

/// Collect `path = a (this run: b)` for every leaf where two JSON values differ.
fn json_diff(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    match (a.as_object(), b.as_object()) {
        (Some(x), Some(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                let null = serde_json::Value::Null;
                json_diff(
                    &p,
                    x.get(k).unwrap_or(&null),
                    y.get(k).unwrap_or(&null),
                    out,
                );
            }
        }
        _ if a != b => out.push(format!("{path} = {a} (this run: {b})")),
        _ => {}
    }
}

fn rng_for(seed: u64, path: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed, path))
}

/// Indices of `pop` sorted fittest (lowest f) first; ties keep index order.
fn ranking<G>(pop: &[Evaluated<G>]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pop.len()).collect();
    idx.sort_by(|&a, &b| pop[a].fitness.total_cmp(&pop[b].fitness));
    idx
}

impl<'a, P: Problem> Ga<'a, P> {
    /// A GA over `problem` with `params` (validated).
    pub fn new(problem: &'a P, params: GaParams) -> Result<Self, GaError> {
        params.validate()?;
        Ok(Ga { problem, params })
    }

    /// The parameters.
    pub fn params(&self) -> &GaParams {
        &self.params
    }

    /// The state before generation 0: `populations × size` fresh individuals.
    pub fn start(&self) -> Checkpoint<P::Genome> {
        let p = &self.params;
        let populations = (0..p.populations)
            .map(|pop| {
                (0..p.size)
                    .map(|i| {
                        let mut rng = rng_for(p.seed, &[STREAM_INIT, pop as u64, i as u64]);
                        self.problem.initial(&mut rng)
                    })
                    .collect()
            })
            .collect();
        Checkpoint {
            format: CHECKPOINT_FORMAT.to_string(),
            params: p.clone(),
            problem: self.problem.describe(),
            generation: 0,
            populations,
            history: Vec::new(),
        }
    }

    /// Check that a loaded checkpoint belongs to this GA and problem. The error names every
    /// differing setting, `path = checkpoint value (this run: value)`.
    pub fn check_resumable(&self, state: &Checkpoint<P::Genome>) -> Result<(), GaError> {
        let mut have = state.params.clone();
        // The generation cap may change on resume; everything else must match.
        have.max_generations = self.params.max_generations;
        let mut diffs = Vec::new();
        let as_json = |p: &GaParams| serde_json::to_value(p).unwrap_or_default();
        json_diff("", &as_json(&have), &as_json(&self.params), &mut diffs);
        json_diff("", &state.problem, &self.problem.describe(), &mut diffs);
        if diffs.is_empty() {
            Ok(())
        } else {
            Err(GaError::Checkpoint {
                path: "(resume)".into(),
                why: format!("was made with other settings: {}", diffs.join("; ")),
            })
        }
    }

    /// Evaluate every individual of the state's generation, in parallel; the order of the
    /// results (and every random number) is independent of the thread count.
    fn evaluate_all(
        &self,
        state: &Checkpoint<P::Genome>,
    ) -> Result<Vec<Vec<Evaluated<P::Genome>>>, GaError> {
        let p = &self.params;
        let g = state.generation;
        let jobs: Vec<(usize, usize)> = (0..p.populations)
            .flat_map(|pop| (0..p.size).map(move |i| (pop, i)))
            .collect();
        let results: Vec<Result<Evaluated<P::Genome>, GaError>> = jobs
            .par_iter()
            .map(|&(pop, i)| {
                // `runs` evaluation runs, the genome carried from one to the next; run 0's
                // RNG path is the same with or without repeats.
                let mut genome = state.populations[pop][i].clone();
                let (mut t_sum, mut c_sum, mut sim_s) = (0.0, 0.0, 0.0);
                let mut last = None;
                for r in 0..p.knobs.runs {
                    let base = [STREAM_EVAL, u64::from(g), pop as u64, i as u64];
                    let rng = if r == 0 {
                        rng_for(p.seed, &base)
                    } else {
                        rng_for(p.seed, &[base[0], base[1], base[2], base[3], u64::from(r)])
                    };
                    let (next, outcome) =
                        self.problem
                            .evaluate(&genome, rng)
                            .map_err(|why| GaError::Evaluation {
                                generation: g,
                                population: pop,
                                individual: i,
                                why,
                            })?;
                    genome = next;
                    t_sum += outcome.task_time(&p.knobs);
                    c_sum += f64::from(outcome.collisions);
                    sim_s += outcome.time_s;
                    last = Some(outcome);
                }
                let outcome = last.ok_or(GaError::BadParam {
                    field: "runs",
                    value: "0".into(),
                    why: "must be ≥ 1",
                })?;
                let n = f64::from(p.knobs.runs);
                let (task_time, collisions) = (t_sum / n, c_sum / n);
                Ok(Evaluated {
                    genome,
                    outcome,
                    task_time,
                    collisions,
                    fitness: absolute_fitness(task_time, collisions, p.knobs.rho),
                    sim_s,
                })
            })
            .collect();
        let mut out: Vec<Vec<Evaluated<P::Genome>>> = Vec::with_capacity(p.populations);
        let mut it = results.into_iter();
        for _ in 0..p.populations {
            let pop: Result<Vec<_>, GaError> = it.by_ref().take(p.size).collect();
            out.push(pop?);
        }
        Ok(out)
    }

    /// Evaluate the state's generation, test the stopping criteria and either breed the
    /// next generation or finish.
    pub fn step(&self, state: &Checkpoint<P::Genome>) -> Result<StepOutcome<P::Genome>, GaError> {
        let p = &self.params;
        let k = &p.knobs;
        let g = state.generation;
        let evaluated = self.evaluate_all(state)?;
        let ranks: Vec<Vec<usize>> = evaluated.iter().map(|pop| ranking(pop)).collect();

        // The robots assessed for convergence (§4.2).
        let chosen: Vec<&Evaluated<P::Genome>> = if p.populations == 1 {
            ranks[0]
                .iter()
                .take(k.assessed.min(p.size))
                .map(|&i| &evaluated[0][i])
                .collect()
        } else {
            ranks
                .iter()
                .zip(&evaluated)
                .map(|(r, pop)| &pop[r[0]])
                .collect()
        };
        let assessed = stopping::assess(
            &chosen
                .iter()
                .map(|e| (e.task_time, e.collisions))
                .collect::<Vec<_>>(),
            k.rho,
        );
        let all = evaluated.iter().flatten();
        let best = all
            .clone()
            .min_by(|a, b| a.fitness.total_cmp(&b.fitness))
            .map(|e| Assessed {
                t: e.task_time,
                c: e.collisions,
                f: e.fitness,
            })
            .unwrap_or(assessed);
        let n_all = (p.populations * p.size) as f64;
        let mean_f = all.clone().map(|e| e.fitness).sum::<f64>() / n_all;
        let finished = all.clone().filter(|e| e.outcome.finished).count();
        let sim_s = all.map(|e| e.sim_s).sum::<f64>();
        let traits: Vec<Vec<(Option<u8>, Option<u16>)>> = chosen
            .iter()
            .map(|e| self.problem.type_and_speed(&e.genome))
            .collect();
        let types: Vec<Vec<Option<u8>>> = traits
            .iter()
            .map(|t| t.iter().map(|x| x.0).collect())
            .collect();
        let speeds: Vec<Vec<Option<u16>>> = traits
            .iter()
            .map(|t| t.iter().map(|x| x.1).collect())
            .collect();

        let mut history = state.history.clone();
        let mut summaries: Vec<Assessed> = history.iter().map(|r| r.assessed).collect();
        summaries.push(assessed);
        let stop = stopping::check(p.rule, &summaries, k.tolerance);
        let record = GenerationRecord {
            generation: g,
            assessed,
            best,
            mean_f,
            quality: solution_quality(assessed.t, assessed.c),
            z_u: diversity(&types, SIGMA_U),
            z_s: diversity(&speeds, SIGMA_S),
            finished,
            sim_s,
            stop,
        };
        history.push(record.clone());

        let capped = p.max_generations.is_some_and(|m| g + 1 >= m);
        if stop.is_some() || capped {
            return Ok(StepOutcome::Finished(GaResult {
                params: p.clone(),
                generations: g + 1,
                reason: stop,
                history,
                chosen: chosen.into_iter().cloned().collect(),
            }));
        }

        // Breed the next generation, population by population (they never interbreed).
        let mut next = Vec::with_capacity(p.populations);
        for (pop, (evals, rank)) in evaluated.iter().zip(&ranks).enumerate() {
            let f: Vec<f64> = evals.iter().map(|e| e.fitness).collect();
            let mu = relative_fitness(&f)?;
            let mut rng = rng_for(p.seed, &[STREAM_BREED, u64::from(g), pop as u64]);
            let mut children = Vec::with_capacity(p.size);
            if k.elitism {
                children.push(evals[rank[0]].genome.clone());
            }
            while children.len() < p.size {
                let (a, b) = roulette_pair(&mu, &mut rng)?;
                children.push(
                    self.problem
                        .breed(&evals[a].genome, &evals[b].genome, &mut rng),
                );
            }
            next.push(children);
        }
        Ok(StepOutcome::Continue(
            record,
            Checkpoint {
                format: CHECKPOINT_FORMAT.to_string(),
                params: p.clone(),
                problem: state.problem.clone(),
                generation: g + 1,
                populations: next,
                history,
            },
        ))
    }

    /// Run from `state` to the end, calling `observe` after every generation that does not
    /// end the run (e.g. to save the checkpoint).
    pub fn run(
        &self,
        mut state: Checkpoint<P::Genome>,
        mut observe: impl FnMut(&GenerationRecord, &Checkpoint<P::Genome>) -> Result<(), GaError>,
    ) -> Result<GaResult<P::Genome>, GaError> {
        loop {
            match self.step(&state)? {
                StepOutcome::Continue(rec, next) => {
                    observe(&rec, &next)?;
                    state = next;
                }
                StepOutcome::Finished(result) => return Ok(result),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::RngExt;

    use super::*;
    use crate::ga::GaKnobs;
    use crate::ga::stopping::StoppingRule;

    /// A cheap stand-in problem: eight "speeds" that should approach 700; the task time is
    /// the distance from that plus noise from the evaluation RNG.
    #[derive(Debug)]
    struct Toy;

    impl Problem for Toy {
        type Genome = Vec<u16>;
        fn describe(&self) -> serde_json::Value {
            serde_json::json!({"toy": 1})
        }
        fn initial(&self, rng: &mut ChaCha8Rng) -> Vec<u16> {
            (0..8).map(|_| rng.random_range(50..=800)).collect()
        }
        fn evaluate(
            &self,
            genome: &Vec<u16>,
            mut rng: ChaCha8Rng,
        ) -> Result<(Vec<u16>, RunOutcome), String> {
            let d: f64 = genome.iter().map(|&s| (f64::from(s) - 700.0).abs()).sum();
            let t = 150.0 + d / 4.0 + rng.random_range(0.0..20.0);
            Ok((
                genome.clone(),
                RunOutcome {
                    finished: t < 1250.0,
                    time_s: t.min(1250.0),
                    doors_passed: 2,
                    collisions: rng.random_range(0..40),
                },
            ))
        }
        fn breed(&self, a: &Vec<u16>, b: &Vec<u16>, rng: &mut ChaCha8Rng) -> Vec<u16> {
            a.iter()
                .zip(b)
                .map(|(&x, &y)| {
                    let v = if rng.random_bool(0.5) { x } else { y };
                    if rng.random_bool(0.1) {
                        rng.random_range(50..=800)
                    } else {
                        v
                    }
                })
                .collect()
        }
        fn type_and_speed(&self, g: &Vec<u16>) -> Vec<(Option<u8>, Option<u16>)> {
            g.iter().map(|&s| (Some((s % 6) as u8), Some(s))).collect()
        }
    }

    fn params(populations: usize, size: usize) -> GaParams {
        GaParams {
            populations,
            size,
            seed: 42,
            rule: StoppingRule::World1,
            knobs: GaKnobs::default(),
            max_generations: Some(12),
        }
    }

    fn run_with_threads(threads: usize, params: GaParams) -> GaResult<Vec<u16>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let ga = Ga::new(&Toy, params).unwrap();
            ga.run(ga.start(), |_, _| Ok(())).unwrap()
        })
    }

    #[test]
    fn same_result_for_any_thread_count() {
        for (pops, size) in [(1, 12), (5, 4)] {
            let a = run_with_threads(1, params(pops, size));
            let b = run_with_threads(2, params(pops, size));
            assert_eq!(a, b);
            let c = run_with_threads(3, params(pops, size));
            assert_eq!(a, c);
        }
    }

    #[test]
    fn resume_from_serialised_checkpoint_equals_uninterrupted() {
        let p = params(5, 4);
        let ga = Ga::new(&Toy, p.clone()).unwrap();
        let full = ga.run(ga.start(), |_, _| Ok(())).unwrap();
        assert!(full.generations >= 3, "{}", full.generations);
        // Stop after two generations, go through JSON, continue.
        let mut state = ga.start();
        for _ in 0..2 {
            match ga.step(&state).unwrap() {
                StepOutcome::Continue(_, next) => state = next,
                StepOutcome::Finished(_) => panic!("finished too early"),
            }
        }
        let text = serde_json::to_string(&state).unwrap();
        let back: Checkpoint<Vec<u16>> = serde_json::from_str(&text).unwrap();
        assert_eq!(back, state);
        let ga2 = Ga::new(&Toy, p).unwrap();
        ga2.check_resumable(&back).unwrap();
        let resumed = ga2.run(back, |_, _| Ok(())).unwrap();
        assert_eq!(resumed, full);
    }

    #[test]
    fn chosen_robots_and_records() {
        let r = run_with_threads(1, params(1, 12));
        assert_eq!(r.chosen.len(), 5);
        for w in r.chosen.windows(2) {
            assert!(w[0].fitness <= w[1].fitness);
        }
        assert_eq!(r.history.len() as u32, r.generations);
        let last = r.history.last().unwrap();
        assert!(last.best.f <= r.chosen[0].fitness + 1e-9);
        assert!(last.mean_f >= last.best.f);
        let r = run_with_threads(1, params(5, 4));
        assert_eq!(r.chosen.len(), 5, "the fittest of each population");
        // Fitness improves on the toy problem.
        assert!(r.history.last().unwrap().assessed.f < r.history[0].assessed.f);
    }

    #[test]
    fn convergence_is_assessed_on_the_right_robots() {
        // One population: the mean of the five fittest; five populations: the fittest of each.
        for (pops, size) in [(1usize, 9usize), (5, 3)] {
            let ga = Ga::new(&Toy, params(pops, size)).unwrap();
            let s0 = ga.start();
            let evaluated = ga.evaluate_all(&s0).unwrap();
            let rec = match ga.step(&s0).unwrap() {
                StepOutcome::Continue(rec, _) => rec,
                StepOutcome::Finished(r) => r.history[0].clone(),
            };
            let picked: Vec<&Evaluated<Vec<u16>>> = if pops == 1 {
                ranking(&evaluated[0])
                    .into_iter()
                    .take(5)
                    .map(|i| &evaluated[0][i])
                    .collect()
            } else {
                evaluated.iter().map(|p| &p[ranking(p)[0]]).collect()
            };
            assert_eq!(picked.len(), 5);
            let t = picked.iter().map(|e| e.task_time).sum::<f64>() / 5.0;
            let c = picked.iter().map(|e| e.collisions).sum::<f64>() / 5.0;
            assert!(
                (rec.assessed.t - t).abs() < 1e-9,
                "{pops}: {} vs {t}",
                rec.assessed.t
            );
            assert!((rec.assessed.c - c).abs() < 1e-9);
            assert!((rec.assessed.f - (t + c)).abs() < 1e-9);
            let best = evaluated
                .iter()
                .flatten()
                .map(|e| e.fitness)
                .fold(f64::INFINITY, f64::min);
            assert_eq!(rec.best.f, best);
        }
    }

    #[test]
    fn several_runs_per_robot_are_averaged() {
        let mut p = params(2, 3);
        p.knobs.runs = 3;
        let ga = Ga::new(&Toy, p.clone()).unwrap();
        let s0 = ga.start();
        let ev = ga.evaluate_all(&s0).unwrap();
        let e = &ev[1][2];
        let base = [STREAM_EVAL, 0, 1, 2];
        let mut genome = s0.populations[1][2].clone();
        let (mut t, mut c, mut sim) = (0.0, 0.0, 0.0);
        for r in 0..3u64 {
            let rng = if r == 0 {
                rng_for(p.seed, &base)
            } else {
                rng_for(p.seed, &[base[0], base[1], base[2], base[3], r])
            };
            let (g2, o) = Toy.evaluate(&genome, rng).unwrap();
            genome = g2;
            t += o.task_time(&p.knobs);
            c += f64::from(o.collisions);
            sim += o.time_s;
        }
        assert!((e.task_time - t / 3.0).abs() < 1e-9);
        assert!((e.collisions - c / 3.0).abs() < 1e-9);
        assert!((e.fitness - (t + c) / 3.0).abs() < 1e-9);
        assert!((e.sim_s - sim).abs() < 1e-9);
        // Run 0 is the single-run evaluation.
        p.knobs.runs = 1;
        let ga1 = Ga::new(&Toy, p).unwrap();
        let one = ga1.evaluate_all(&ga1.start()).unwrap();
        let (_, o) = Toy
            .evaluate(&s0.populations[1][2], rng_for(42, &base))
            .unwrap();
        assert_eq!(one[1][2].outcome, o);
    }

    #[test]
    fn elitism_keeps_the_best() {
        let mut p = params(1, 8);
        p.knobs.elitism = true;
        let ga = Ga::new(&Toy, p).unwrap();
        let s0 = ga.start();
        let StepOutcome::Continue(_, s1) = ga.step(&s0).unwrap() else {
            panic!("finished")
        };
        let evaluated = ga.evaluate_all(&s0).unwrap();
        let best = &evaluated[0][ranking(&evaluated[0])[0]].genome;
        assert_eq!(&s1.populations[0][0], best);
    }

    #[test]
    fn bad_params_and_mismatched_resume() {
        let mut p = params(1, 1);
        assert!(
            Ga::new(&Toy, p.clone())
                .unwrap_err()
                .to_string()
                .contains("size = 1")
        );
        p.size = 4;
        let ga = Ga::new(&Toy, p.clone()).unwrap();
        let mut st = ga.start();
        st.params.seed = 7;
        let e = ga.check_resumable(&st).unwrap_err().to_string();
        assert!(e.contains("seed = 7 (this run: 42)"), "{e}");
        // A different generation cap is allowed.
        let mut st = ga.start();
        st.params.max_generations = Some(99);
        ga.check_resumable(&st).unwrap();
    }

    #[test]
    fn checkpoint_file_round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cp.json");
        let ga = Ga::new(&Toy, params(2, 3)).unwrap();
        let st = ga.start();
        st.save(&path).unwrap();
        let back = Checkpoint::<Vec<u16>>::load(&path).unwrap();
        assert_eq!(back, st);
        // Wrong shape and format are named.
        let mut bad = st.clone();
        bad.populations[1].pop();
        bad.save(&path).unwrap();
        let e = Checkpoint::<Vec<u16>>::load(&path).unwrap_err().to_string();
        assert!(e.contains("populations[1]"), "{e}");
        let mut bad = st.clone();
        bad.format = "x".into();
        bad.save(&path).unwrap();
        let e = Checkpoint::<Vec<u16>>::load(&path).unwrap_err().to_string();
        assert!(e.contains("field format"), "{e}");
        std::fs::write(&path, "{\"format\": 3").unwrap();
        let e = Checkpoint::<Vec<u16>>::load(&path).unwrap_err().to_string();
        assert!(e.contains("cp.json"), "{e}");
    }
}
