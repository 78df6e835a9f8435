//! The seeds file: round trip through the disk, malformed files rejected with the problem
//! named, and a loaded file seeding the AIS.

use std::path::Path;

use epuckd::ais::System;
use epuckd::antibody::{Antibody, AntibodyType, Direction, LimitsKind};
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::controller::AisController;
use epuckd::seeds::{FORMAT, SeedAntibody, SeedSet, SeedsError, SeedsFile};

fn sample() -> SeedsFile {
    let types = [
        Antibody {
            u: AntibodyType::WanderBoth,
            s: 305,
            f: Some(50),
            a: Some(90),
            d: None,
            rf: Some(30),
            ra: Some(40),
        },
        Antibody {
            u: AntibodyType::TrackMarkers,
            s: 250,
            f: None,
            a: Some(20),
            d: None,
            rf: None,
            ra: None,
        },
        Antibody {
            u: AntibodyType::StaticTurn,
            s: 90,
            f: None,
            a: Some(100),
            d: Some(Direction::L),
            rf: None,
            ra: None,
        },
        Antibody {
            u: AntibodyType::ReverseTurn,
            s: 350,
            f: None,
            a: Some(120),
            d: Some(Direction::R),
            rf: None,
            ra: None,
        },
    ];
    SeedsFile {
        format: FORMAT.into(),
        antigens: AntigenScheme::Eight,
        world: "world1".into(),
        limits: LimitsKind::Stl,
        rng_seed: 42,
        generations: 17,
        knobs: serde_json::json!({"populations": 5, "size": 10}),
        attempts: Vec::new(),
        sets: (0..5u32)
            .map(|i| SeedSet {
                t: 300.0 + 10.5 * f64::from(i),
                c: 20 + i,
                antibodies: (0..8u8)
                    .map(|j| {
                        (i != 3 || j != 6).then(|| SeedAntibody {
                            antigen: j,
                            antibody: types[(usize::from(j) + i as usize) % 4],
                            e: f64::from(j) * 7.5 - 14.0 + f64::from(i),
                        })
                    })
                    .collect(),
            })
            .collect(),
    }
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn round_trip_through_disk_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("seeds.json");
    let f = sample();
    f.save(&path).unwrap();
    // nothing but the target in the directory (the temp file was renamed)
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 1);
    let back = SeedsFile::load(&path).unwrap();
    assert_eq!(back, f);
    // overwrite in place
    let mut g = f.clone();
    g.generations = 18;
    g.save(&path).unwrap();
    assert_eq!(SeedsFile::load(&path).unwrap().generations, 18);
    // the schema fields appear with the paper's names
    let text = std::fs::read_to_string(&path).unwrap();
    for key in [
        "\"format\"",
        "\"T\"",
        "\"C\"",
        "\"U\"",
        "\"Rf\"",
        "\"E\"",
        "null",
    ] {
        assert!(text.contains(key), "{key}");
    }
}

#[test]
fn truncated_file_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let text = sample().to_json_string();
    let p = write(dir.path(), "trunc.json", &text[..text.len() / 2]);
    let e = SeedsFile::load(&p).unwrap_err();
    let s = e.to_string();
    assert!(matches!(e, SeedsError::Syntax { .. }), "{s}");
    assert!(s.contains("trunc.json") && s.contains("EOF"), "{s}");
    assert!(!s.contains('\n'));
}

#[test]
fn wrong_type_rejected_with_field_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let text = sample()
        .to_json_string()
        .replacen("\"S\": 305", "\"S\": \"fast\"", 1);
    let p = write(dir.path(), "type.json", &text);
    let e = SeedsFile::load(&p).unwrap_err();
    let s = e.to_string();
    assert_eq!(e.field(), Some("sets[0].antibodies[0].S"), "{s}");
    assert!(s.contains("\"fast\"") && s.contains("type.json"), "{s}");
    // wrong type at the top level too
    let text = sample()
        .to_json_string()
        .replace("\"rng_seed\": 42", "\"rng_seed\": -1");
    let e = SeedsFile::from_json_str(&text, "x").unwrap_err();
    assert_eq!(e.field(), Some("rng_seed"), "{e}");
}

#[test]
fn out_of_limit_attribute_rejected() {
    let dir = tempfile::tempdir().unwrap();
    // the static turn of set 0 is at antigen 2: S = 90 is inside the STL limit of 100
    let text = sample()
        .to_json_string()
        .replacen("\"S\": 90", "\"S\": 150", 1);
    let p = write(dir.path(), "limits.json", &text);
    let e = SeedsFile::load(&p).unwrap_err();
    let s = e.to_string();
    assert_eq!(e.field(), Some("sets[0].antibodies[2].S"), "{s}");
    assert!(s.contains("150") && s.contains("50..=100"), "{s}");
}

#[test]
fn other_malformed_files() {
    let good = sample().to_json_string();
    let cases = [
        (good.replace(FORMAT, "whitbrook-abdb/0"), "format"),
        (
            good.replace("\"antigens\": 8", "\"antigens\": 7"),
            "antigens",
        ),
        (
            good.replacen("\"antigen\": 1,", "\"antigen\": 2,", 1),
            "sets[0].antibodies[1].antigen",
        ),
        (
            good.replacen("\"U\": 1,", "\"U\": 9,", 1),
            "sets[0].antibodies[0].U",
        ),
        (
            good.replacen("\"D\": \"L\"", "\"D\": \"up\"", 1),
            "sets[0].antibodies[2].D",
        ),
        (good.replacen("\"T\": 300.0", "\"T\": -3.0", 1), "sets[0].T"),
        (
            good.replacen("\"Rf\": 30", "\"Rf\": 30, \"Xx\": 1", 1),
            "sets[0].antibodies[0].Xx",
        ),
    ];
    for (text, field) in cases {
        let e = SeedsFile::from_json_str(&text, "m.json").unwrap_err();
        assert_eq!(e.field(), Some(field), "{e}");
    }
    let e = SeedsFile::from_json_str("[]", "m.json").unwrap_err();
    assert!(e.to_string().contains("expected an object"), "{e}");
}

#[test]
fn missing_file_names_path() {
    let e = SeedsFile::load(Path::new("/nonexistent/seeds.json")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/seeds.json"));
}

#[test]
fn loaded_file_seeds_the_ais() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("seeds.json");
    sample().save(&path).unwrap();
    let seeds = SeedsFile::load(&path).unwrap();
    let cfg = Config::default();
    for system in [System::Sie, System::Srl] {
        let c = AisController::for_system(&cfg, system, Some(&seeds), 1).unwrap();
        assert_eq!(c.network().sets(), 5);
        assert_eq!(
            *c.network().antibody(0, 0),
            seeds.sets[0].antibodies[0].unwrap().antibody
        );
    }
    assert!(AisController::for_system(&cfg, System::Sie, None, 1).is_err());
}

mod props {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Random bytes never panic the loader.
        #[test]
        fn random_text_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
            let text = String::from_utf8_lossy(&bytes);
            let _ = SeedsFile::from_json_str(&text, "fuzz.json");
        }

        /// Mutating one character of a valid file never panics, and a file that still loads
        /// still validates.
        #[test]
        fn mutated_files_never_panic(pos in 0usize..4000, c in any::<char>()) {
            let good = sample().to_json_string();
            let mut chars: Vec<char> = good.chars().collect();
            let i = pos % chars.len();
            chars[i] = c;
            let text: String = chars.into_iter().collect();
            if let Ok(f) = SeedsFile::from_json_str(&text, "m.json") {
                prop_assert!(f.validate().is_ok());
            }
        }

        /// Random valid files round-trip exactly.
        #[test]
        fn random_files_round_trip(seed in any::<u64>(), t in 0.0f64..5000.0, e in -1e3f64..1e3) {
            use rand::SeedableRng;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let limits = epuckd::antibody::AntibodyLimits::stl();
            let mut f = sample();
            f.rng_seed = seed;
            for (i, s) in f.sets.iter_mut().enumerate() {
                s.t = t + i as f64;
                for (j, a) in s.antibodies.iter_mut().enumerate() {
                    *a = Some(SeedAntibody {
                        antigen: j as u8,
                        antibody: Antibody::random(&limits, &mut rng),
                        e: e / (j as f64 + 1.0),
                    });
                }
            }
            let back = SeedsFile::from_json_str(&f.to_json_string(), "rt.json").unwrap();
            prop_assert_eq!(back, f);
        }
    }
}
