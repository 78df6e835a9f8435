//! Shared helpers of the daemon tests: a seeds file built through the learning core's API.
#![allow(dead_code)]

use std::path::Path;

use epuckd::antibody::{Antibody, AntibodyLimits, AntibodyType, Direction, LimitsKind};
use epuckd::antigen::AntigenScheme;
use epuckd::seeds::{FORMAT, SeedAntibody, SeedSet, SeedsFile};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A plausible seeds file (five sets, Table 1 antigens, §6.4 STL limits): for each antigen a
/// behaviour of a sensible type — wander when nothing is seen, track the target when it is,
/// turn away from obstacles, reverse out of collisions — with attributes drawn within the
/// limits, so the sets differ. Stands in for the GA's output in tests.
pub fn plausible_seeds(rng_seed: u64) -> SeedsFile {
    use AntibodyType::*;
    let limits = AntibodyLimits::stl();
    let mut rng = ChaCha8Rng::seed_from_u64(rng_seed);
    // antigen → (type, direction): 0 unseen, 1 seen, 2-4 near right/rear/left,
    // 5-7 collision right/rear/left (Table 1).
    let plan: [(AntibodyType, Option<Direction>); 8] = [
        (WanderBoth, None),
        (TrackMarkers, None),
        (ForwardTurn, Some(Direction::L)),
        (WanderSingle, Some(Direction::L)),
        (ForwardTurn, Some(Direction::R)),
        (ReverseTurn, Some(Direction::R)),
        (WanderBoth, None),
        (ReverseTurn, Some(Direction::L)),
    ];
    let sets = (0..5u32)
        .map(|i| SeedSet {
            t: 250.0 + 40.0 * f64::from(i),
            c: 5 + 3 * i,
            antibodies: plan
                .iter()
                .enumerate()
                .map(|(j, &(u, d))| {
                    let mut ab = Antibody::random_of_type(u, &limits, &mut rng);
                    if ab.d.is_some() {
                        ab.d = d;
                    }
                    Some(SeedAntibody {
                        antigen: j as u8,
                        antibody: ab,
                        e: 20.0 + 5.0 * f64::from(i) + j as f64,
                    })
                })
                .collect(),
        })
        .collect();
    SeedsFile {
        format: FORMAT.into(),
        antigens: AntigenScheme::Eight,
        world: "world1".into(),
        limits: LimitsKind::Stl,
        rng_seed,
        generations: 0,
        knobs: serde_json::json!({ "source": "tests/daemon_support plausible_seeds" }),
        sets,
    }
}

/// Write [`plausible_seeds`] to `path`.
pub fn write_seeds(path: &Path, rng_seed: u64) {
    plausible_seeds(rng_seed).save(path).expect("write seeds");
}
