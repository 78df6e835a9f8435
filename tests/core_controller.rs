//! The controllers and the one-cycle helper, on scripted frames and on a tiny kinematic toy
//! arena written here (no simulator crate): camera follow-up logic, the stop test, the
//! hand-designed controller, determinism, and the idiotypic difference rate.

use epuckd::ais::System;
use epuckd::antibody::{Antibody, AntibodyLimits, LimitsKind};
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::controller::{
    AisController, Controller, CycleIo, HandDesignedController, StepRecord, run_cycle,
    run_cycle_io, try_run_cycle,
};
use epuckd::frame::{CameraImage, SensorFrame, SensorRequest, WheelCommand};
use epuckd::seeds::{FORMAT, SeedAntibody, SeedSet, SeedsFile};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn image(blue_cols: std::ops::Range<u16>) -> CameraImage {
    let mut rgb = vec![[90, 90, 90]; 45];
    for y in 0..3u16 {
        for x in blue_cols.clone() {
            rgb[usize::from(y * 15 + x)] = [0, 0, 248];
        }
    }
    CameraImage {
        width: 15,
        height: 3,
        rgb,
    }
}

fn frame(prox: [u16; 8], img: Option<CameraImage>) -> SensorFrame {
    SensorFrame {
        proximity: prox,
        image: img,
        ..Default::default()
    }
}

#[test]
fn cycle_requests_camera_only_without_obstacle() {
    let cfg = Config::default();
    let mut c = AisController::for_system(&cfg, System::Uie, None, 5).unwrap();
    let mut requests = vec![];
    let mut actuated = vec![];
    // 1st cycle: no previous antigen → speculative camera; the frame carries the image
    let s = run_cycle(
        &mut c,
        |r| {
            requests.push(r);
            frame([0; 8], r.camera.then(|| image(6..9)))
        },
        |cmd| actuated.push(cmd),
    );
    assert_eq!(requests, vec![SensorRequest::PROXIMITY_CAMERA]);
    assert_eq!(s.record.antigen, 1);
    // 2nd cycle: obstacle → no camera, no follow-up
    requests.clear();
    let s = run_cycle(
        &mut c,
        |r| {
            requests.push(r);
            frame([0, 0, 0, 0, 0, 1000, 0, 0], None)
        },
        |cmd| actuated.push(cmd),
    );
    assert_eq!(requests, vec![SensorRequest::PROXIMITY_CAMERA]);
    assert_eq!(s.record.antigen, 4);
    assert_eq!(s.record.blue_px, None);
    // 3rd cycle: previous antigen an obstacle → proximity only; the IR is clear → follow-up
    requests.clear();
    let s = run_cycle(
        &mut c,
        |r| {
            requests.push(r);
            frame([0; 8], r.camera.then(|| image(0..0)))
        },
        |cmd| actuated.push(cmd),
    );
    assert_eq!(
        requests,
        vec![SensorRequest::PROXIMITY, SensorRequest::CAMERA]
    );
    assert_eq!(s.record.antigen, 0);
    assert_eq!(s.record.blue_px, Some(0));
    // the obstacle → 0 change was scored +0.10 (Table 4 STL) on the antibody that acted
    assert_eq!(s.record.score, Some(0.10));
    assert_eq!(actuated.len(), 3);
    // fallible variant propagates the first error
    let r: Result<_, &str> = try_run_cycle(&mut c, |_| Err("link down"), |_| Ok(()));
    assert_eq!(r.unwrap_err(), "link down");
}

#[test]
fn stop_test_stops_the_robot() {
    let cfg = Config::default();
    let mut hdc = HandDesignedController::new(&cfg, 1);
    let mut ais = AisController::for_system(&cfg, System::Url, None, 1).unwrap();
    let ctrls: [&mut dyn Controller; 2] = [&mut hdc, &mut ais];
    for c in ctrls {
        let full = frame([0; 8], Some(image(0..15)));
        let a = c.step(&full);
        let b = c.step(&full);
        assert!(!a.record.target_found && !b.record.target_found);
        let s = c.step(&full);
        assert!(s.record.target_found);
        assert_eq!(s.command, WheelCommand::STOP);
    }
}

// ---------------------------------------------------------------- a toy arena (test only)

/// A point-robot e-puck in a 1 m square with two pillars and a blue disc, enough to produce
/// realistic antigen streams without the simulator crate.
struct Toy {
    x: f64,
    y: f64,
    th: f64,
    target: (f64, f64),
    collisions: u32,
    rng: ChaCha8Rng,
}

const R: f64 = 0.037;
const PILLARS: [(f64, f64, f64); 2] = [(0.5, 0.5, 0.06), (0.3, 0.75, 0.04)];
const TARGET_R: f64 = 0.03;
const LUT: [(f64, f64); 9] = [
    (0.0, 4095.0),
    (0.005, 3474.0),
    (0.01, 2211.0),
    (0.02, 676.0),
    (0.03, 306.0),
    (0.04, 164.0),
    (0.05, 90.0),
    (0.06, 56.0),
    (0.07, 34.0),
];
const IR_ANGLES_DEG: [f64; 8] = [-17.0, -49.0, -90.0, -150.0, 150.0, 90.0, 49.0, 17.0];

fn ray_circle(ox: f64, oy: f64, dx: f64, dy: f64, cx: f64, cy: f64, r: f64) -> Option<f64> {
    let (fx, fy) = (ox - cx, oy - cy);
    let b = fx * dx + fy * dy;
    let c = fx * fx + fy * fy - r * r;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t >= 0.0).then_some(t)
}

impl Toy {
    fn new(seed: u64) -> Toy {
        let mut t = Toy {
            x: 0.0,
            y: 0.0,
            th: 0.0,
            target: (0.85, 0.85),
            collisions: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        };
        t.place();
        t
    }

    fn place(&mut self) {
        loop {
            self.x = self.rng.random_range(0.1..0.9);
            self.y = self.rng.random_range(0.1..0.9);
            if self.free(self.x, self.y) && (self.x - 0.85).hypot(self.y - 0.85) > 0.3 {
                break;
            }
        }
        self.th = self
            .rng
            .random_range(-std::f64::consts::PI..std::f64::consts::PI);
    }

    fn free(&self, x: f64, y: f64) -> bool {
        x > R
            && x < 1.0 - R
            && y > R
            && y < 1.0 - R
            && PILLARS
                .iter()
                .all(|&(cx, cy, r)| (x - cx).hypot(y - cy) > r + R)
            && (x - self.target.0).hypot(y - self.target.1) > TARGET_R + R
    }

    /// Distance along a ray from the centre to the nearest thing; `true` when it is the
    /// target.
    fn cast(&self, a: f64) -> (f64, bool) {
        let (dx, dy) = (a.cos(), a.sin());
        let mut best = f64::INFINITY;
        for (d, lim) in [
            (dx, if dx > 0.0 { 1.0 - self.x } else { -self.x }),
            (dy, if dy > 0.0 { 1.0 - self.y } else { -self.y }),
        ] {
            if d != 0.0 {
                best = best.min(lim / d);
            }
        }
        for &(cx, cy, r) in &PILLARS {
            if let Some(t) = ray_circle(self.x, self.y, dx, dy, cx, cy, r) {
                best = best.min(t);
            }
        }
        match ray_circle(
            self.x,
            self.y,
            dx,
            dy,
            self.target.0,
            self.target.1,
            TARGET_R,
        ) {
            Some(t) if t < best => (t, true),
            _ => (best, false),
        }
    }
}

impl CycleIo for Toy {
    fn sense(&mut self, req: SensorRequest) -> SensorFrame {
        let mut f = SensorFrame::default();
        if req.proximity {
            for (i, deg) in IR_ANGLES_DEG.iter().enumerate() {
                let d = (self.cast(self.th + deg.to_radians()).0 - R).max(0.0);
                let v = LUT.windows(2).find(|w| d <= w[1].0).map_or(0.0, |w| {
                    let k = (d - w[0].0) / (w[1].0 - w[0].0);
                    w[0].1 + k * (w[1].1 - w[0].1)
                });
                let noise: f64 = self.rng.random_range(-0.05..0.05);
                f.proximity[i] = (v * (1.0 + noise)).clamp(0.0, 4095.0) as u16;
            }
        }
        if req.camera {
            let mut rgb = vec![[100, 100, 100]; 45];
            for c in 0..15u16 {
                let a = self.th + 0.15 - (f64::from(c) + 0.5) * 0.02;
                if self.cast(a).1 {
                    for y in 0..3u16 {
                        rgb[usize::from(y * 15 + c)] = [10, 20, 200];
                    }
                }
            }
            f.image = Some(CameraImage {
                width: 15,
                height: 3,
                rgb,
            });
        }
        f
    }

    fn actuate(&mut self, cmd: WheelCommand) {
        let k = 2.0 * std::f64::consts::PI * 0.0205 / 1000.0; // m/s per step/s
        let (vl, vr) = (f64::from(cmd.left) * k, f64::from(cmd.right) * k);
        let (v, w) = ((vl + vr) / 2.0, (vr - vl) / 0.053);
        let dt = 0.192;
        self.th += w * dt;
        let (nx, ny) = (
            self.x + v * dt * self.th.cos(),
            self.y + v * dt * self.th.sin(),
        );
        if self.free(nx, ny) {
            self.x = nx;
            self.y = ny;
        } else {
            self.collisions += 1;
        }
    }
}

/// Drive `c` in the toy arena for `steps` cycles; returns the records and the runs finished.
fn drive<C: Controller>(
    c: &mut C,
    mut begin_run: impl FnMut(&mut C),
    seed: u64,
    steps: usize,
) -> (Vec<StepRecord>, u32) {
    let mut toy = Toy::new(seed);
    let mut records = Vec::with_capacity(steps);
    let mut runs = 0;
    for _ in 0..steps {
        let s = run_cycle_io(c, &mut toy);
        let found = s.record.target_found;
        records.push(s.record);
        if found {
            runs += 1;
            toy.place();
            begin_run(c);
        }
    }
    (records, runs)
}

fn random_seeds(seed: u64) -> SeedsFile {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let limits = AntibodyLimits::stl();
    SeedsFile {
        format: FORMAT.into(),
        antigens: AntigenScheme::Eight,
        world: "toy".into(),
        limits: LimitsKind::Stl,
        rng_seed: seed,
        generations: 0,
        knobs: serde_json::json!({}),
        attempts: Vec::new(),
        sets: (0..5)
            .map(|_| SeedSet {
                t: rng.random_range(250.0..600.0),
                c: rng.random_range(0..40),
                antibodies: (0..8u8)
                    .map(|j| {
                        Some(SeedAntibody {
                            antigen: j,
                            antibody: Antibody::random(&limits, &mut rng),
                            e: rng.random_range(-14.0..100.0),
                        })
                    })
                    .collect(),
            })
            .collect(),
    }
}

#[test]
fn ais_controllers_are_deterministic_and_report_difference_rates() {
    let cfg = Config::default();
    let seeds = random_seeds(3);
    let steps = 20_000;
    let mut summary = vec![];
    for system in [System::Sie, System::Srl, System::Uie, System::Url] {
        let run = || {
            let mut c = AisController::for_system(&cfg, system, Some(&seeds), 42).unwrap();
            let (recs, runs) = drive(&mut c, |c| c.begin_run(), 7, steps);
            (
                recs,
                runs,
                c.difference_rate(),
                c.network().counters().to_owned(),
            )
        };
        let (recs, runs, rate, counters) = run();
        let (recs2, ..) = run();
        assert_eq!(recs, recs2, "{system:?} is deterministic");
        assert_eq!(rate.steps, steps as u64);
        assert_eq!(counters.selections, steps as u64);
        let r = rate.rate().unwrap();
        if !system.idiotypic() {
            assert_eq!(r, 0.0, "RL only: β = α always");
        }
        assert_eq!(counters.differences, rate.differences);
        for rec in &recs {
            assert!(rec.paratope.iter().all(|p| (0.0..=1.0).contains(p)));
            let a = rec.antibody.unwrap();
            let lim = if system.seeded() {
                AntibodyLimits::stl()
            } else {
                AntibodyLimits::table2()
            };
            a.validate(&lim).unwrap();
        }
        let mut antigens = [0u32; 8];
        for rec in &recs {
            antigens[usize::from(rec.antigen)] += 1;
        }
        summary.push(format!(
            "{}: difference rate {:.1}% over {} steps, runs finished {}, penalties {}, replacements {}, antigens {:?}",
            system.name(),
            100.0 * r,
            steps,
            runs,
            counters.penalties,
            counters.replacements,
            antigens
        ));
    }
    for s in summary {
        eprintln!("{s}");
    }
}

/// The idiotypic difference rate over several seeds (toy arena, 10 000 steps each).
#[test]
fn idiotypic_difference_rate_over_seeds() {
    let cfg = Config::default();
    let mut any_difference = false;
    for system in [System::Sie, System::Uie] {
        let mut rates = vec![];
        for k in 0..6u64 {
            let seeds = random_seeds(100 + k);
            let mut c = AisController::for_system(&cfg, system, Some(&seeds), k).unwrap();
            let (_, runs) = drive(&mut c, |c| c.begin_run(), 50 + k, 10_000);
            let r = c.difference_rate().rate().unwrap();
            any_difference |= r > 0.0;
            rates.push((r, runs));
        }
        let mean = rates.iter().map(|r| r.0).sum::<f64>() / rates.len() as f64;
        eprintln!(
            "{}: mean idiotypic difference rate {:.1}% (per seed: {})",
            system.name(),
            100.0 * mean,
            rates
                .iter()
                .map(|(r, runs)| format!("{:.1}% / {runs} runs", 100.0 * r))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    assert!(any_difference, "idiotypic selection never disagreed with α");
}

#[test]
fn hand_designed_controller_in_the_toy_arena() {
    let cfg = Config::default();
    let mut h = HandDesignedController::new(&cfg, 9);
    let (recs, runs) = drive(&mut h, |h| h.begin_run(), 7, 20_000);
    let (recs2, _) = drive(
        &mut HandDesignedController::new(&cfg, 9),
        |h| h.begin_run(),
        7,
        20_000,
    );
    assert_eq!(recs, recs2);
    assert!(recs.iter().all(|r| r.alpha.is_none() && r.score.is_none()));
    // it meets obstacles and sees the target at least once in 20 000 steps (≈ 64 min)
    assert!(recs.iter().any(|r| r.antigen >= 2));
    assert!(recs.iter().any(|r| r.antigen == 1));
    eprintln!("hdc: runs finished {runs} in {} steps", recs.len());
}

#[test]
fn nine_antigen_controller_runs() {
    let mut cfg = Config::default();
    cfg.perception.antigens = AntigenScheme::Nine;
    let mut c = AisController::for_system(&cfg, System::Uie, None, 1).unwrap();
    assert_eq!(c.network().antigens(), 9);
    let s = c.step(&frame([0, 0, 300, 0, 0, 300, 0, 0], None));
    assert_eq!(s.record.antigen, 5);
    let s = c.step(&frame([0, 0, 300, 0, 0, 3000, 0, 0], None));
    assert_eq!(s.record.antigen, 8);
    assert_eq!(s.record.paratope.len(), 5);
}

#[test]
fn any_controller_builds_all_five() {
    use epuckd::controller::{AnyController, ControllerKind};
    let cfg = Config::default();
    let seeds = random_seeds(1);
    for name in ["sie", "SRL", "uie", "url", "hdc"] {
        let kind: ControllerKind = name.parse().unwrap();
        let mut c = AnyController::new(&cfg, kind, Some(&seeds), 3).unwrap();
        let (recs, _) = drive(&mut c, |c| c.begin_run(), 1, 200);
        assert_eq!(recs.len(), 200);
        assert_eq!(c.ais().is_some(), kind != ControllerKind::Hdc);
    }
    assert!("xyz".parse::<ControllerKind>().is_err());
    assert!(AnyController::new(&cfg, ControllerKind::Sie, None, 3).is_err());
}
