//! The shipped `config/epuckd.toml` documents exactly the defaults, and bad files are
//! rejected with one line naming the file and the key.

use std::path::Path;

use epuckd::config::Config;

#[test]
fn shipped_config_equals_defaults() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/epuckd.toml");
    let cfg = Config::load(&path).unwrap();
    assert_eq!(cfg, Config::default());
}

#[test]
fn shipped_config_sets_every_default_key() {
    // every key of the core's default configuration appears in the shipped file, so it
    // documents all knobs
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("config/epuckd.toml"))
            .unwrap();
    let shipped: toml::Table = toml::from_str(&text).unwrap();
    let defaults: toml::Table = toml::from_str(&Config::default().to_toml_string()).unwrap();
    fn walk(d: &toml::Table, s: &toml::Table, path: &str) {
        for (k, v) in d {
            let p = format!("{path}{k}");
            let sv = s
                .get(k)
                .unwrap_or_else(|| panic!("config/epuckd.toml lacks {p}"));
            if let (Some(dt), Some(st)) = (v.as_table(), sv.as_table()) {
                walk(dt, st, &format!("{p}."));
            }
        }
    }
    // the core's sections; other areas' sections (e.g. [daemon], [ga]) are documented in
    // the same file by their owners
    for section in ["perception", "antibody", "rl", "ais", "hdc"] {
        let d = defaults[section].as_table().unwrap();
        let s = shipped
            .get(section)
            .and_then(|v| v.as_table())
            .unwrap_or_else(|| panic!("config/epuckd.toml lacks [{section}]"));
        walk(d, s, &format!("{section}."));
    }
}

#[test]
fn bad_files_name_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, "[rl.obstacle]\norientation_stepp = 0.1\n").unwrap();
    let e = Config::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("orientation_stepp"),
        "{e}"
    );
    assert!(e.contains(":2:1: rl.obstacle.orientation_stepp: "), "{e}");
    std::fs::write(&p, "[antibody]\nlimits = \"tiny\"\n").unwrap();
    let e = Config::load(&p).unwrap_err().to_string();
    assert!(e.contains("tiny"), "{e}");
    std::fs::write(&p, "[perception]\nantigens = 10\n").unwrap();
    let e = Config::load(&p).unwrap_err().to_string();
    assert!(e.contains("8 or 9"), "{e}");
    std::fs::write(&p, "[ais]\nk1 = nan\n").unwrap();
    let e = Config::load(&p).unwrap_err().to_string();
    assert!(e.contains("ais.k1"), "{e}");
    let e = Config::load(&dir.path().join("missing.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.toml"), "{e}");
}

#[test]
fn the_sim_section_selects_the_physics_backend() {
    let c = Config::from_toml_str("[sim]\nphysics = \"rapier\"\n", "x.toml")
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.sim.physics, epuck_sim::Physics::Rapier);
    assert_eq!(Config::default().sim.physics, epuck_sim::Physics::Kinematic);
    let e = Config::from_toml_str("[sim]\nphysics = \"bullet\"\n", "x.toml")
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("x.toml") && e.contains("bullet"), "{e}");
}

mod props {
    use epuckd::config::Config;
    use proptest::prelude::*;

    proptest! {
        /// Random text never panics the config loader.
        #[test]
        fn random_toml_never_panics(text in "\\PC{0,200}") {
            let _ = Config::from_toml_str(&text, "fuzz.toml");
        }

        /// Random bytes around valid sections never panic either.
        #[test]
        fn near_valid_toml_never_panics(key in "[a-z_]{1,12}", val in "\\PC{0,12}") {
            let text = format!("[ais]\n{key} = {val}\n[rl.obstacle]\nmin = -0.4\n");
            let _ = Config::from_toml_str(&text, "fuzz.toml");
        }
    }
}

/// Knobs out of their allowed interval are refused, and the error gives the interval
/// (`ais.k1 = -5` was accepted before).
#[test]
fn out_of_range_knobs_are_refused_with_their_interval() {
    for (text, needles) in [
        ("[ais]\nk1 = -5.0\n", vec!["ais.k1 = -5", "[0, ∞)"]),
        ("[ais]\nk3 = 1.5\n", vec!["ais.k3 = 1.5", "[0, 1]"]),
        ("[ais]\np_max = 2.0\n", vec!["ais.p_max = 2", "[0, 1]"]),
        (
            "[ais]\nconcentration_scale = 0.0\n",
            vec!["concentration_scale", "(0, ∞)"],
        ),
        (
            "[daemon]\ntransport = \"sim\"\nperiod_ms = 5\n",
            vec!["period_ms", "10..=10000"],
        ),
    ] {
        let e = Config::from_toml_str(text, "t.toml")
            .map(|c| c.daemon.validate().map_err(|e| e.to_string()))
            .map_err(|e| e.to_string());
        let msg = match e {
            Err(m) | Ok(Err(m)) => m,
            Ok(Ok(())) => panic!("{text:?} accepted"),
        };
        for n in needles {
            assert!(msg.contains(n), "{n:?} not in {msg:?}");
        }
    }
}

/// `config/paper-literal.toml` loads and restores the paper's literal constants where the
/// defaults deviate (§6.4: b = 100, k3 = 0; §5.2 no self-interaction; §3 wander-only HDC).
#[test]
fn paper_literal_config_has_the_papers_constants() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper-literal.toml");
    let c = Config::load(&path).unwrap();
    assert_eq!(
        (c.ais.b, c.ais.k3, c.ais.k1, c.ais.k2),
        (100.0, 0.0, 0.85, 1.10)
    );
    assert!(!c.ais.self_interaction);
    assert!(!c.hdc.track_target);
    // It differs from the defaults in exactly the knobs the defaults deviate in
    // (`epuckd::paper`): the seeding, the penalty counter and the LTL obstacle scale.
    let mut d = Config::default();
    d.ais.seeding = epuckd::seeds::SeedingConfig::paper();
    d.ais.penalty_resets_counter = false;
    d.rl.ltl.obstacle_scale = 10.0;
    assert_eq!(c, d);
}

/// `config/unclamped-seeds.toml` (docs/stl.md) loads and differs from the defaults in exactly
/// its four knobs: φ of eq 4 from the file, k3, k1, k2.
#[test]
fn unclamped_seeds_config_differs_in_its_four_knobs() {
    use epuckd::seeds::Eq4Scaling;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/unclamped-seeds.toml");
    let c = Config::load(&path).unwrap();
    assert_eq!(c.ais.seeding.scaling, Eq4Scaling::FileMax);
    assert_eq!((c.ais.k3, c.ais.k1, c.ais.k2), (0.3, 1.5, 2.0));
    let mut d = Config::default();
    assert_ne!(d.ais.seeding.scaling, Eq4Scaling::FileMax);
    d.ais.seeding.scaling = Eq4Scaling::FileMax;
    (d.ais.k3, d.ais.k1, d.ais.k2) = (0.3, 1.5, 2.0);
    assert_eq!(c, d);
}

/// Every key is optional, in `[rl.ltl]` and `[rl.stl]` too: a key left out keeps its Table 4
/// column's value (the two tables share a type but not their defaults).
#[test]
fn partial_rl_tables_keep_their_columns() {
    use epuckd::rl::TransitionScores;
    let c = Config::from_toml_str(
        "[rl.ltl]\nobstacle_scale = 10.0\n[rl.stl]\nseen_to_unseen = -0.2\n",
        "partial.toml",
    )
    .unwrap();
    let mut ltl = TransitionScores::ltl();
    ltl.obstacle_scale = 10.0;
    assert_eq!(c.rl.ltl, ltl);
    let mut stl = TransitionScores::stl();
    stl.seen_to_unseen = -0.2;
    assert_eq!(c.rl.stl, stl);
    let e = Config::from_toml_str("[rl.stl]\nunseen_to_unsen = 0.1\n", "typo.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("typo.toml") && e.contains("unseen_to_unsen"),
        "{e}"
    );
}
