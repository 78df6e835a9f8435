//! `experiments trace`: the per-step record of one STL trial of the reproduction, as CSV, so a
//! slow trial can be explained without writing code.
//!
//! A trial is named as in `stl.csv` (experiment, system, set, world, trial index, base seed)
//! and rebuilt exactly as the sweep builds it ([`controller_for`]: the same controller seed,
//! layout seed, random set R1/R2 and seeds file), then run through
//! [`epuckd::trial::trace_stl_trial`] — the loop the results come from. The sweep (`run`)
//! builds its trials' controllers and random sets here too.
//!
//! Columns: `t_s, x, y, heading` (pose at the reading), `antigen, alpha, beta, difference,
//! scored_set, scored_antigen, score, penalised, replaced, vmax, blue_px, found`, then
//! `P0..P{v-1}` and `C0..C{v-1}` of the antigen's column after the step.

use std::fmt::Write as _;

use anyhow::Context;
use epuck_sim::{Sim, World};
use epuckd::ais::{IdiotypicNetwork, System};
use epuckd::antibody::Antibody;
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::controller::{AisController, Controller, HandDesignedController};
use epuckd::seeds::SeedsFile;
use epuckd::trial::{TracePoint, TrialResult, TrialSettings, trace_stl_trial};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::plan::{Experiment, SetId, SystemId, TrialSpec, ais_system, random_set_seed};

/// The controller of one STL trial, as the sweep builds it: the HDC (HDC-T: with
/// `hdc.track_target = true`), a seeded network from
/// `seeds`, or the random set `random` (R1/R2) — each with the trial's controller `seed`.
pub fn controller_for(
    cfg: &Config,
    system: SystemId,
    set: SetId,
    seeds: Option<&SeedsFile>,
    random: Option<&IdiotypicNetwork>,
    seed: u64,
) -> anyhow::Result<Box<dyn Controller + Send>> {
    Ok(match (ais_system(system), set) {
        (None, _) if system == SystemId::HdcTrack => {
            let mut c = cfg.clone();
            c.hdc.track_target = true;
            Box::new(HandDesignedController::new(&c, seed))
        }
        (None, _) => Box::new(HandDesignedController::new(cfg, seed)),
        (Some(sys), SetId::None) => {
            let seeds = seeds.with_context(|| format!("{} needs a seeds file", system.label()))?;
            Box::new(
                AisController::for_system(cfg, sys, Some(seeds), seed).map_err(|e| {
                    anyhow::anyhow!("{}: cannot build the network: {e}", system.label())
                })?,
            )
        }
        (Some(_), _) => {
            let net = random
                .with_context(|| format!("{} {}: no random set", system.label(), set.label()))?;
            Box::new(AisController::new(cfg, net.clone(), seed))
        }
    })
}

/// The random behaviour set `set` (R1, R2) of an unseeded system (§6.4). For nine antigens
/// (§6.6: "only R1 is used") it is the eight-antigen set extended: antigens 0–4 keep their
/// antibodies and P, the new antigen 5 ("near left and right") gets a random antibody and P,
/// and the collision antigens move from 5–7 to 6–8 — so the 8-vs-9 comparison changes the
/// antigen space, not the random draw.
pub fn random_set(
    c: &Config,
    base_seed: u64,
    e: Experiment,
    system: System,
    set: SetId,
) -> anyhow::Result<IdiotypicNetwork> {
    let limits = c.antibody.limits;
    let mut rng = ChaCha8Rng::seed_from_u64(random_set_seed(base_seed, Experiment::Stl, set));
    let eight = IdiotypicNetwork::unseeded(
        c.ais.clone(),
        system,
        AntigenScheme::Eight,
        limits,
        &mut rng,
    )?;
    if e != Experiment::Nine {
        return Ok(eight);
    }
    let mut rng9 = ChaCha8Rng::seed_from_u64(random_set_seed(base_seed, Experiment::Nine, set));
    let v = eight.sets();
    let p8 = eight.paratope();
    let mut antibodies = Vec::with_capacity(v);
    let mut p = nalgebra::DMatrix::zeros(v, 9);
    for i in 0..v {
        let row = &eight.antibodies()[i];
        let mut r = Vec::with_capacity(9);
        for j in 0..9 {
            match j {
                0..=4 => {
                    r.push(row[j]);
                    p[(i, j)] = p8[(i, j)];
                }
                5 => {
                    r.push(Antibody::random(&limits.limits(), &mut rng9));
                    p[(i, j)] = rng9.random_range(c.ais.random_p_min..=c.ais.random_p_max);
                }
                _ => {
                    r.push(row[j - 1]);
                    p[(i, j)] = p8[(i, j - 1)];
                }
            }
        }
        antibodies.push(r);
    }
    Ok(IdiotypicNetwork::from_parts(
        c.ais.clone(),
        system,
        AntigenScheme::Nine,
        limits,
        antibodies,
        p,
        &mut rng9,
    )?)
}

/// Which trial to trace.
#[derive(Debug, Clone)]
pub struct TraceParams {
    /// `stl` or `nine`.
    pub experiment: Experiment,
    /// System.
    pub system: SystemId,
    /// Set (`-`, R1, R2).
    pub set: SetId,
    /// World.
    pub world: &'static str,
    /// Trial index (0-based, as in `stl.csv`).
    pub trial: u32,
    /// Base seed of the sweep.
    pub base_seed: u64,
    /// Seeds file of SIE/SRL (0-based; `stl.csv`'s `file` column minus 1).
    pub file: u8,
}

/// Rebuild and run one trial; returns its result and every step.
pub fn trace(
    p: &TraceParams,
    config: &Config,
    seeds: Option<&SeedsFile>,
    settings: &TrialSettings,
) -> anyhow::Result<(TrialResult, Vec<TracePoint>)> {
    let spec = TrialSpec::Stl {
        experiment: p.experiment,
        system: p.system,
        set: p.set,
        world: p.world,
        trial: p.trial,
        file: p.file,
    };
    let mut cfg = config.clone();
    if p.experiment == Experiment::Nine {
        cfg.perception.antigens = AntigenScheme::Nine;
    }
    let random = match (ais_system(p.system), p.set) {
        (Some(sys), SetId::R1 | SetId::R2) => {
            Some(random_set(&cfg, p.base_seed, p.experiment, sys, p.set)?)
        }
        _ => None,
    };
    let mut ctl = controller_for(
        &cfg,
        p.system,
        p.set,
        seeds,
        random.as_ref(),
        spec.seed(p.base_seed),
    )?;
    let world = World::builtin(p.world).with_context(|| format!("world {}", p.world))?;
    let mut sim = Sim::new(&world, spec.layout_seed(p.base_seed));
    Ok(trace_stl_trial(&mut ctl, &mut sim, settings))
}

fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or_else(String::new, |x| x.to_string())
}

/// The trace as CSV text (`sets` = number of P and C columns).
pub fn to_csv(points: &[TracePoint], sets: usize) -> String {
    let mut s = String::from(
        "t_s,x,y,heading,antigen,alpha,beta,difference,scored_set,scored_antigen,score,penalised,replaced,vmax,blue_px,found",
    );
    for i in 0..sets {
        let _ = write!(s, ",P{i}");
    }
    for i in 0..sets {
        let _ = write!(s, ",C{i}");
    }
    s.push('\n');
    for p in points {
        let r = &p.record;
        let _ = write!(
            s,
            "{:.3},{:.4},{:.4},{:.4},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.t_s,
            p.pose.x,
            p.pose.y,
            p.pose.heading,
            r.antigen,
            opt(r.alpha),
            opt(r.beta),
            u8::from(r.idiotypic_difference),
            opt(r.scored.map(|a| a.set)),
            opt(r.scored.map(|a| a.antigen)),
            opt(r.score.map(|x| format!("{x:.4}"))),
            u8::from(r.penalised),
            r.replaced,
            r.vmax,
            opt(r.blue_px),
            u8::from(r.target_found),
        );
        for i in 0..sets {
            let _ = write!(s, ",{}", opt(r.paratope.get(i).map(|x| format!("{x:.4}"))));
        }
        for i in 0..sets {
            let _ = write!(
                s,
                ",{}",
                opt(r.concentrations.get(i).map(|x| format!("{x:.4}")))
            );
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn trace_of_an_hdc_trial_matches_its_result() {
        let p = TraceParams {
            experiment: Experiment::Stl,
            system: SystemId::Hdc,
            set: SetId::None,
            world: "pen",
            trial: 0,
            base_seed: 1,
            file: 0,
        };
        let mut settings = TrialSettings::default();
        settings.limits.max_time = Duration::from_secs(60);
        let (r, pts) = trace(&p, &Config::default(), None, &settings).unwrap();
        assert_eq!(pts.len() as u64, r.cycles);
        assert!(pts.windows(2).all(|w| w[1].t_s > w[0].t_s));
        let csv = to_csv(&pts, 5);
        assert_eq!(csv.lines().count(), pts.len() + 1);
        assert!(csv.starts_with("t_s,x,y,heading,antigen,alpha,beta"));
        assert!(csv.lines().next().unwrap().ends_with(",C4"));
    }

    #[test]
    fn seeded_systems_need_seeds() {
        let p = TraceParams {
            experiment: Experiment::Stl,
            system: SystemId::Sie,
            set: SetId::None,
            world: "pen",
            trial: 0,
            base_seed: 1,
            file: 0,
        };
        let e = trace(&p, &Config::default(), None, &TrialSettings::default())
            .err()
            .unwrap();
        assert!(e.to_string().contains("seeds"), "{e}");
    }

    #[test]
    fn nine_antigen_random_set_extends_the_eight_antigen_one() {
        let c = Config::default();
        let e8 = random_set(&c, 3, Experiment::Stl, System::Uie, SetId::R1).unwrap();
        let e9 = random_set(&c, 3, Experiment::Nine, System::Uie, SetId::R1).unwrap();
        let url = random_set(&c, 3, Experiment::Stl, System::Url, SetId::R1).unwrap();
        let r2 = random_set(&c, 3, Experiment::Stl, System::Uie, SetId::R2).unwrap();
        assert_eq!(e8.antibodies(), url.antibodies(), "UIE and URL share R1");
        assert_ne!(e8.antibodies(), r2.antibodies());
        assert_eq!((e8.antigens(), e9.antigens()), (8, 9));
        for i in 0..e8.sets() {
            for j in 0..8 {
                let j9 = if j < 5 { j } else { j + 1 };
                assert_eq!(e8.antibody(i, j), e9.antibody(i, j9));
                assert_eq!(e8.paratope()[(i, j)], e9.paratope()[(i, j9)]);
            }
        }
    }
}
