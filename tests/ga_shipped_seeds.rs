//! The shipped `config/seeds.json` (made by `epuckd evolve --limits stl`, see
//! README.md, "The shipped seeds") loads and seeds the AIS.

use std::path::Path;

use epuckd::ais::System;
use epuckd::antibody::LimitsKind;
use epuckd::config::Config;
use epuckd::controller::AisController;
use epuckd::seeds::SeedsFile;

#[test]
fn shipped_seeds_load_and_seed_the_ais() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/seeds.json");
    let seeds = SeedsFile::load(&path).unwrap();
    assert_eq!(seeds.world, "world1");
    assert_eq!(seeds.limits, LimitsKind::Stl);
    assert_eq!(seeds.rng_seed, 1);
    assert_eq!(seeds.sets.len(), 5);
    assert_eq!(seeds.knobs["populations"], 5);
    assert_eq!(seeds.knobs["size"], 10);
    let mut cfg = Config::default();
    cfg.antibody.limits = seeds.limits;
    for system in [System::Sie, System::Srl] {
        AisController::for_system(&cfg, system, Some(&seeds), 3).unwrap();
    }
}
