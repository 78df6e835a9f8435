//! Breeding one child antibody from two parents' antibodies for the same antigen (§4.3):
//! complete replacement with probability ε, otherwise crossover by type, then mutation.
//!
//! * **Replacement** (probability ε): a new random antibody within the limits.
//! * **Crossover**, parents of different types `U` (a null entry counts as a type of its
//!   own): the child copies all attribute values of one parent, picked at random.
//! * **Crossover**, same type: one of three methods with equal probability
//!   (docs/algorithm.md §5.2 \[PROPOSED\]):
//!   1. *average* — the mean of the two parents' values, rounded to the nearest integer
//!      (halves up); `D` is never averaged but taken from a random parent;
//!   2. *random pick* — every active attribute from a parent picked at random;
//!   3. *set patterns* — half the active attributes from each parent by a mask drawn
//!      uniformly from a fixed list ([`PATTERNS_2`] … [`PATTERNS_5`]).
//! * **Mutation** (after crossover, never after replacement): each active attribute except
//!   `D`, with probability ε, is multiplied by `1 ± r`, `r ~ U[0.20, 0.50]` with a random
//!   sign, rounded and clamped to the limits (docs/algorithm.md §5.3). Type 3's `A` stays 100.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::antibody::{Antibody, AntibodyLimits, AntibodyType};

use super::knobs::GaKnobs;

/// One gene of an antibody: the attributes in Table 2's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gene {
    /// Speed.
    S,
    /// Frequency of (left) turn.
    F,
    /// Angle of (left) turn.
    A,
    /// Direction.
    D,
    /// Frequency of right turn.
    Rf,
    /// Angle of right turn.
    Ra,
}

/// The genes a type carries (docs/algorithm.md §5.2): type 0 `S F A D`, type 1 `S F A Rf Ra`,
/// types 2 and 4 `S A D`, type 3 `S D` (its `A` is fixed at 100), type 5 `S A`.
pub fn active_genes(u: AntibodyType) -> &'static [Gene] {
    use Gene::*;
    match u {
        AntibodyType::WanderSingle => &[S, F, A, D],
        AntibodyType::WanderBoth => &[S, F, A, Rf, Ra],
        AntibodyType::ForwardTurn | AntibodyType::ReverseTurn => &[S, A, D],
        AntibodyType::StaticTurn => &[S, D],
        AntibodyType::TrackMarkers => &[S, A],
    }
}

/// Set patterns for two active genes (`1` = first parent, `2` = second).
pub const PATTERNS_2: [&str; 2] = ["12", "21"];
/// Set patterns for three active genes.
pub const PATTERNS_3: [&str; 4] = ["112", "221", "121", "212"];
/// Set patterns for four active genes.
pub const PATTERNS_4: [&str; 6] = ["1122", "2211", "1212", "2121", "1221", "2112"];
/// Set patterns for five active genes.
pub const PATTERNS_5: [&str; 4] = ["11122", "22211", "12121", "21212"];

/// The pattern list for `k` active genes.
pub fn patterns(k: usize) -> &'static [&'static str] {
    match k {
        2 => &PATTERNS_2,
        3 => &PATTERNS_3,
        4 => &PATTERNS_4,
        _ => &PATTERNS_5,
    }
}

fn get(a: &Antibody, g: Gene) -> Option<u16> {
    match g {
        Gene::S => Some(a.s),
        Gene::F => a.f,
        Gene::A => a.a,
        Gene::Rf => a.rf,
        Gene::Ra => a.ra,
        Gene::D => None,
    }
}

fn set(a: &mut Antibody, g: Gene, v: u16) {
    match g {
        Gene::S => a.s = v,
        Gene::F => a.f = Some(v),
        Gene::A => a.a = Some(v),
        Gene::Rf => a.rf = Some(v),
        Gene::Ra => a.ra = Some(v),
        Gene::D => {}
    }
}

/// Take gene `g` of `from` into `child`.
fn take(child: &mut Antibody, from: &Antibody, g: Gene) {
    if g == Gene::D {
        child.d = from.d;
    } else if let Some(v) = get(from, g) {
        set(child, g, v);
    }
}

/// Which same-type crossover was used (for tests and statistics).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crossover {
    /// Averages.
    Average,
    /// Each attribute from a random parent.
    RandomPick,
    /// Half from each parent by a set pattern.
    Pattern,
}

/// Same-type crossover by the given method.
pub fn crossover_same_type(
    a: &Antibody,
    b: &Antibody,
    method: Crossover,
    rng: &mut ChaCha8Rng,
) -> Antibody {
    let mut child = *a;
    let genes = active_genes(a.u);
    match method {
        Crossover::Average => {
            for &g in genes {
                if g == Gene::D {
                    child.d = if rng.random::<bool>() { a.d } else { b.d };
                } else if let (Some(x), Some(y)) = (get(a, g), get(b, g)) {
                    set(
                        &mut child,
                        g,
                        ((u32::from(x) + u32::from(y)).div_ceil(2)) as u16,
                    );
                }
            }
        }
        Crossover::RandomPick => {
            for &g in genes {
                let from = if rng.random::<bool>() { a } else { b };
                take(&mut child, from, g);
            }
        }
        Crossover::Pattern => {
            let list = patterns(genes.len());
            let mask = list[rng.random_range(0..list.len())];
            for (&g, m) in genes.iter().zip(mask.bytes()) {
                take(&mut child, if m == b'1' { a } else { b }, g);
            }
        }
    }
    child
}

/// Mutate every active attribute except `D` with probability `knobs.mutation_rate`: times
/// `1 ± r`, `r ~ U[mutation_min, mutation_max]`, rounded and clamped to `limits`.
pub fn mutate(ab: &mut Antibody, limits: &AntibodyLimits, knobs: &GaKnobs, rng: &mut ChaCha8Rng) {
    let l = *limits.of(ab.u);
    for &g in active_genes(ab.u) {
        let range = match g {
            Gene::S => Some(l.s),
            Gene::F => l.f,
            Gene::A => l.a,
            Gene::Rf => l.rf,
            Gene::Ra => l.ra,
            Gene::D => None,
        };
        let (Some(range), Some(x)) = (range, get(ab, g)) else {
            continue;
        };
        if !rng.random_bool(knobs.mutation_rate) {
            continue;
        }
        let r = if knobs.mutation_max > knobs.mutation_min {
            rng.random_range(knobs.mutation_min..knobs.mutation_max)
        } else {
            knobs.mutation_min
        };
        let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let v = (f64::from(x) * (1.0 + sign * r)).round() as i64;
        set(ab, g, range.clamp(v));
    }
}

/// Breed the child's antibody for one antigen from the parents' (null = never met),
/// §4.3: replacement with probability ε, else crossover by type and mutation.
pub fn breed_antibody(
    a: Option<&Antibody>,
    b: Option<&Antibody>,
    limits: &AntibodyLimits,
    knobs: &GaKnobs,
    rng: &mut ChaCha8Rng,
) -> Option<Antibody> {
    if rng.random_bool(knobs.mutation_rate) {
        return Some(Antibody::random(limits, rng));
    }
    let mut child = match (a, b) {
        (Some(x), Some(y)) if x.u == y.u => {
            let method = match rng.random_range(0..3u8) {
                0 => Crossover::Average,
                1 => Crossover::RandomPick,
                _ => Crossover::Pattern,
            };
            crossover_same_type(x, y, method, rng)
        }
        _ => {
            // Different types (null counts as a type): copy one parent entirely.
            let pick = if rng.random::<bool>() { a } else { b };
            *pick?
        }
    };
    mutate(&mut child, limits, knobs, rng);
    Some(child)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::antibody::Direction;

    fn rng(seed: u64) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(seed)
    }

    #[test]
    fn patterns_take_half_from_each() {
        for k in 2..=5 {
            for p in patterns(k) {
                assert_eq!(p.len(), k);
                let ones = p.bytes().filter(|&c| c == b'1').count();
                assert!(ones == k / 2 || ones == k.div_ceil(2), "{p}");
            }
        }
    }

    #[test]
    fn crossover_and_mutation_keep_types_and_limits() {
        let knobs = GaKnobs {
            mutation_rate: 0.5, // mutate a lot to exercise the clamps
            ..GaKnobs::default()
        };
        for limits in [AntibodyLimits::table2(), AntibodyLimits::stl()] {
            let mut r = rng(11);
            for _ in 0..20_000 {
                let a = Antibody::random(&limits, &mut r);
                // Half the time a parent of the same type, to exercise all three methods.
                let b = if r.random::<bool>() {
                    Antibody::random_of_type(a.u, &limits, &mut r)
                } else {
                    Antibody::random(&limits, &mut r)
                };
                // The whole operator (replacement, crossover, mutation) stays in limits.
                let c = breed_antibody(Some(&a), Some(&b), &limits, &knobs, &mut r).unwrap();
                c.validate(&limits).unwrap();
                if a.u == b.u {
                    for method in [
                        Crossover::Average,
                        Crossover::RandomPick,
                        Crossover::Pattern,
                    ] {
                        let c = crossover_same_type(&a, &b, method, &mut r);
                        c.validate(&limits).unwrap();
                        assert_eq!(c.u, a.u);
                        assert!(c.d == a.d || c.d == b.d);
                    }
                }
                let mut m = a;
                mutate(&mut m, &limits, &knobs, &mut r);
                m.validate(&limits).unwrap();
                assert_eq!(m.u, a.u);
                assert_eq!(m.d, a.d);
                if m.u == AntibodyType::StaticTurn {
                    assert_eq!(m.a, Some(100));
                }
            }
        }
    }

    #[test]
    fn different_types_copy_one_parent() {
        let l = AntibodyLimits::table2();
        let knobs = GaKnobs {
            mutation_rate: 0.0,
            ..GaKnobs::default()
        };
        let mut r = rng(3);
        let a = Antibody::random_of_type(AntibodyType::WanderBoth, &l, &mut r);
        let b = Antibody::random_of_type(AntibodyType::ReverseTurn, &l, &mut r);
        let (mut na, mut nb) = (0, 0);
        for _ in 0..2000 {
            let c = breed_antibody(Some(&a), Some(&b), &l, &knobs, &mut r).unwrap();
            if c == a {
                na += 1;
            } else {
                assert_eq!(c, b);
                nb += 1;
            }
        }
        assert!((900..1100).contains(&na) && na + nb == 2000, "{na} {nb}");
        // Null counts as a type: the child is null or a copy of the other parent.
        let c = breed_antibody(Some(&a), None, &l, &knobs, &mut r);
        assert!(c.is_none() || c == Some(a));
        assert_eq!(breed_antibody(None, None, &l, &knobs, &mut r), None);
    }

    #[test]
    fn same_type_methods() {
        let mut r = rng(5);
        let a = Antibody {
            u: AntibodyType::WanderSingle,
            s: 100,
            f: Some(10),
            a: Some(20),
            d: Some(Direction::L),
            rf: None,
            ra: None,
        };
        let b = Antibody {
            s: 201,
            f: Some(90),
            a: Some(110),
            d: Some(Direction::R),
            ..a
        };
        let c = crossover_same_type(&a, &b, Crossover::Average, &mut r);
        assert_eq!((c.s, c.f, c.a), (151, Some(50), Some(65)));
        assert!(c.d == a.d || c.d == b.d);
        for _ in 0..100 {
            let c = crossover_same_type(&a, &b, Crossover::RandomPick, &mut r);
            assert!(c.s == a.s || c.s == b.s);
            assert!(c.f == a.f || c.f == b.f);
            let c = crossover_same_type(&a, &b, Crossover::Pattern, &mut r);
            let from_a = [c.s == a.s, c.f == a.f, c.a == a.a, c.d == a.d]
                .iter()
                .filter(|x| **x)
                .count();
            assert_eq!(from_a, 2, "{c}");
        }
    }

    #[test]
    fn mutation_steps_are_20_to_50_percent() {
        let l = AntibodyLimits::table2();
        let knobs = GaKnobs {
            mutation_rate: 1.0,
            ..GaKnobs::default()
        };
        let mut r = rng(9);
        let base = Antibody {
            u: AntibodyType::TrackMarkers,
            s: 400,
            f: None,
            a: Some(20),
            d: None,
            rf: None,
            ra: None,
        };
        let (mut up, mut down) = (0, 0);
        for _ in 0..1000 {
            let mut m = base;
            mutate(&mut m, &l, &knobs, &mut r);
            let ratio = f64::from(m.s) / 400.0;
            assert!(
                (0.5..=0.8).contains(&ratio) || (1.2..=1.5).contains(&ratio),
                "{ratio}"
            );
            if ratio > 1.0 {
                up += 1
            } else {
                down += 1
            }
            assert!(m.a.unwrap() <= 30);
        }
        assert!(up > 400 && down > 400);
    }
}
