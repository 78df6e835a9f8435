//! A small fixed data set for the report's tests.

use std::collections::BTreeMap;

use crate::plan::{Experiment, STL_WORLDS, SetId, SystemId, stl_rows};
use crate::record::dataset::{Dataset, Meta};
use crate::record::{StlRow, TrialEnd};

fn row(
    e: Experiment,
    system: SystemId,
    set: SetId,
    world: &'static str,
    trial: u32,
    t_s: f64,
    collisions: u32,
) -> StlRow {
    StlRow {
        experiment: e,
        system,
        set,
        world,
        trial,
        seed: u64::from(trial),
        layout_seed: 0,
        set_digest: "-".into(),
        end: if t_s >= 4000.0 {
            TrialEnd::TimeCap
        } else {
            TrialEnd::Found
        },
        t_s,
        collisions,
        contacts: collisions,
        cycles: (t_s / 0.192) as u64,
        difference_rate: 0.2,
        file: 0,
    }
}

/// A small fixed data set: 4 trials per cell, SIE clearly best, SRL second, unseeded
/// worst, nine antigens no different.
pub(crate) fn fixed() -> Dataset {
    let mut stl = Vec::new();
    for e in [Experiment::Stl, Experiment::Nine] {
        for (sys, set) in stl_rows(e) {
            let (t, c) = match sys {
                SystemId::Sie => (500.0, 1),
                SystemId::Srl => (1200.0, 6),
                SystemId::Hdc => (1300.0, 2),
                _ => (2000.0, 40),
            };
            for w in STL_WORLDS {
                for i in 0..4u32 {
                    let jitter = f64::from(i) * 10.0;
                    let tt = if sys == SystemId::Url && i == 3 {
                        4000.5
                    } else {
                        t + jitter
                    };
                    let cc = if sys == SystemId::Uie && i == 3 {
                        150
                    } else {
                        c + i
                    };
                    stl.push(row(e, sys, set, w, i, tt, cc));
                }
            }
        }
    }
    Dataset {
        meta: Meta {
            base_seed: 1,
            experiments: vec!["stl".into(), "nine".into()],
            trials: 4,
            repeats: 0,
            seeds: BTreeMap::new(),
            options: vec![],
            seed_files: 1,
            deviations: vec![],
            ais: None,
        },
        stl,
        acting: vec![],
        calibration: vec![],
        ltl: vec![],
        history: vec![],
        seeds_files: BTreeMap::new(),
    }
}
