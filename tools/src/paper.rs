//! The paper's published results (Whitbrook, Aickelin & Garibaldi, §6.3 and §6.5), kept as
//! data so the report can put our figures beside them. Each constant cites its table.
//!
//! The paper's "Real World" column is compared with our `pen` world (the simulated stand-in
//! for the real 1.26 m pen).

/// One row of Table 6 (LTL mean values) for one world: τ (s), ᴸq, Z_U (%), Z_S (%).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LtlMeans {
    /// Mean convergence time τ in seconds (Webots wall time at ~200×/100× real time).
    pub tau_s: f64,
    /// Mean solution quality ᴸq (half of eq 2 with ρ = 8).
    pub lq: f64,
    /// Mean type diversity Z_U in percent (eq 13).
    pub z_u_pct: f64,
    /// Mean speed diversity Z_S in percent (eq 13).
    pub z_s_pct: f64,
}

const fn lm(tau_s: f64, lq: f64, z_u_pct: f64, z_s_pct: f64) -> LtlMeans {
    LtlMeans {
        tau_s,
        lq,
        z_u_pct,
        z_s_pct,
    }
}

/// Table 6: mean τ, ᴸq, Z_U, Z_S per population scheme, for World 1 and World 2.
/// Scheme labels: `"25"`, `"40"`, `"50"` (one population) and `"5x5"`, `"5x8"`, `"5x10"`
/// (five autonomous populations).
pub const TABLE6: [(&str, LtlMeans, LtlMeans); 6] = [
    (
        "25",
        lm(417.0, 220.0, 40.0, 86.0),
        lm(972.0, 314.0, 37.0, 85.0),
    ),
    (
        "40",
        lm(530.0, 216.0, 53.0, 95.0),
        lm(1292.0, 266.0, 51.0, 89.0),
    ),
    (
        "50",
        lm(811.0, 191.0, 49.0, 90.0),
        lm(1414.0, 250.0, 56.0, 94.0),
    ),
    (
        "5x5",
        lm(508.0, 155.0, 55.0, 100.0),
        lm(1211.0, 258.0, 58.0, 100.0),
    ),
    (
        "5x8",
        lm(590.0, 146.0, 54.0, 100.0),
        lm(1325.0, 225.0, 55.0, 100.0),
    ),
    (
        "5x10",
        lm(628.0, 144.0, 58.0, 100.0),
        lm(1498.0, 208.0, 57.0, 100.0),
    ),
];

/// Table 7: confidence (%) of the differences single vs five populations, in the order
/// τ, ᴸq, Z_U, Z_S for World 1 then World 2.
pub const TABLE7: [(&str, &str, [f64; 4], [f64; 4]); 3] = [
    (
        "25",
        "5x5",
        [77.40, 99.94, 99.90, 99.99],
        [88.47, 84.51, 99.96, 99.63],
    ),
    (
        "40",
        "5x8",
        [72.58, 99.97, 43.07, 99.97],
        [20.91, 94.09, 61.19, 99.28],
    ),
    (
        "50",
        "5x10",
        [97.13, 99.80, 98.36, 99.96],
        [40.78, 97.31, 18.34, 99.87],
    ),
];

/// Mean ˢC, ˢT, ˢq of one system in one world (Table 8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StlMeans {
    /// Mean collisions.
    pub c: f64,
    /// Mean task time (s).
    pub t: f64,
    /// Mean solution quality (eq 14).
    pub q: f64,
}

const fn sm(c: f64, t: f64, q: f64) -> Option<StlMeans> {
    Some(StlMeans { c, t, q })
}

/// Table 8: (system, set, World 3, World 4, Real World). Set `"-"` for seeded systems and
/// HDC, `"R1"`/`"R2"` for the two random behaviour sets; the real world used R1 only.
pub const TABLE8: [(&str, &str, [Option<StlMeans>; 3]); 7] = [
    (
        "SIE",
        "-",
        [sm(1., 562., 284.), sm(2., 659., 336.), sm(5., 283., 161.)],
    ),
    (
        "SRL",
        "-",
        [
            sm(8., 1298., 679.),
            sm(4., 1113., 573.),
            sm(23., 904., 544.),
        ],
    ),
    (
        "UIE",
        "R1",
        [
            sm(26., 1513., 862.),
            sm(26., 1530., 868.),
            sm(96., 1384., 1074.),
        ],
    ),
    (
        "URL",
        "R1",
        [
            sm(45., 2150., 1253.),
            sm(35., 1732., 1006.),
            sm(100., 1678., 1239.),
        ],
    ),
    (
        "UIE",
        "R2",
        [sm(20., 1720., 941.), sm(48., 1578., 981.), None],
    ),
    (
        "URL",
        "R2",
        [sm(35., 2214., 1246.), sm(54., 2137., 1285.), None],
    ),
    (
        "HDC",
        "-",
        [
            sm(2., 1362., 688.),
            sm(2., 1256., 636.),
            sm(44., 1439., 897.),
        ],
    ),
];

/// Confidence levels (or failure rates) of one system pair or system per world column:
/// `[ˢC, ˢT, ˢq]` (Table 9) or `[by ˢC, by ˢT, total]` (Table 10), `None` where not run.
pub type PerWorld<const N: usize> = [Option<[f64; 3]>; N];

/// Table 9: confidence (%) of the pairwise differences, (system A, system B, set, per world
/// [ˢC, ˢT, ˢq]) for World 3, World 4, Real World.
pub const TABLE9: [(&str, &str, &str, PerWorld<3>); 12] = [
    (
        "SIE",
        "SRL",
        "-",
        [
            Some([100., 100., 100.]),
            Some([98., 96., 97.]),
            Some([99., 99., 100.]),
        ],
    ),
    (
        "SIE",
        "HDC",
        "-",
        [
            Some([85., 100., 100.]),
            Some([33., 97., 97.]),
            Some([100., 100., 100.]),
        ],
    ),
    (
        "SIE",
        "UIE",
        "R1",
        [
            Some([100., 100., 100.]),
            Some([100., 100., 100.]),
            Some([100., 100., 100.]),
        ],
    ),
    (
        "SIE",
        "URL",
        "R1",
        [
            Some([100., 100., 100.]),
            Some([100., 100., 100.]),
            Some([100., 100., 100.]),
        ],
    ),
    (
        "SIE",
        "UIE",
        "R2",
        [Some([99., 100., 100.]), Some([100., 100., 100.]), None],
    ),
    (
        "SIE",
        "URL",
        "R2",
        [Some([100., 100., 100.]), Some([100., 100., 100.]), None],
    ),
    (
        "SRL",
        "UIE",
        "R1",
        [
            Some([98., 49., 72.]),
            Some([99., 83., 92.]),
            Some([100., 85., 99.]),
        ],
    ),
    (
        "SRL",
        "URL",
        "R1",
        [
            Some([100., 99., 100.]),
            Some([100., 94., 98.]),
            Some([100., 96., 100.]),
        ],
    ),
    (
        "SRL",
        "UIE",
        "R2",
        [Some([91., 82., 89.]), Some([100., 86., 98.]), None],
    ),
    (
        "SRL",
        "URL",
        "R2",
        [Some([100., 99., 100.]), Some([100., 100., 100.]), None],
    ),
    (
        "UIE",
        "URL",
        "R1",
        [
            Some([87., 90., 93.]),
            Some([59., 44., 52.]),
            Some([68., 53., 57.]),
        ],
    ),
    (
        "UIE",
        "URL",
        "R2",
        [Some([82., 81., 87.]), Some([40., 86., 84.]), None],
    ),
];

/// Table 10: failure rates (%) per world, [by collisions, by time, total], for World 3,
/// World 4, Real World, then the paper's mean over the worlds.
pub const TABLE10: [(&str, &str, PerWorld<4>); 7] = [
    (
        "SIE",
        "-",
        [
            Some([0., 0., 0.]),
            Some([0., 0., 0.]),
            Some([0., 0., 0.]),
            Some([0., 0., 0.]),
        ],
    ),
    (
        "SRL",
        "-",
        [
            Some([0., 3., 3.]),
            Some([0., 7., 7.]),
            Some([10., 5., 10.]),
            Some([3., 5., 7.]),
        ],
    ),
    (
        "UIE",
        "R1",
        [
            Some([23., 17., 30.]),
            Some([20., 13., 23.]),
            Some([95., 10., 95.]),
            Some([46., 13., 49.]),
        ],
    ),
    (
        "URL",
        "R1",
        [
            Some([43., 30., 57.]),
            Some([33., 23., 47.]),
            Some([100., 20., 100.]),
            Some([59., 24., 68.]),
        ],
    ),
    (
        "UIE",
        "R2",
        [
            Some([17., 20., 37.]),
            Some([43., 17., 43.]),
            None,
            Some([30., 18., 40.]),
        ],
    ),
    (
        "URL",
        "R2",
        [
            Some([30., 30., 47.]),
            Some([50., 27., 53.]),
            None,
            Some([40., 28., 50.]),
        ],
    ),
    (
        "HDC",
        "-",
        [
            Some([0., 20., 20.]),
            Some([0., 17., 17.]),
            Some([10., 25., 35.]),
            Some([3., 21., 24.]),
        ],
    ),
];

/// The paper's world columns of Tables 8–10 and the world we run for each.
pub const STL_WORLDS: [(&str, &str); 3] = [
    ("world3", "Simulated World 3"),
    ("world4", "Simulated World 4"),
    ("pen", "Real World (our stand-in: pen)"),
];

/// Index of our world name in [`STL_WORLDS`] (the column of Tables 8–10).
pub fn stl_world_column(world: &str) -> Option<usize> {
    STL_WORLDS.iter().position(|(w, _)| *w == world)
}

/// §6.6 gives no table for nine antigens, only these qualitative findings (kept verbatim in
/// substance so the report can check each against our data).
pub const NINE_ANTIGEN_FINDINGS: [&str; 6] = [
    "No significant difference (8 vs 9 antigens) for the seeded and unseeded idiotypic systems.",
    "SRL performs significantly better with nine antigens for all metrics in World 3.",
    "URL is significantly better for collisions in World 3 with nine antigens, but worse for time and q in the real world.",
    "SIE remains significantly better than the unseeded systems in T and q; collisions show less significance in the simulator.",
    "SIE still outperforms SRL, significant only in World 4 for T and q.",
    "UIE is now mostly significantly better than URL.",
];

/// Look up a Table 8 row.
pub fn table8(system: &str, set: &str) -> Option<&'static [Option<StlMeans>; 3]> {
    TABLE8
        .iter()
        .find(|(s, k, _)| *s == system && *k == set)
        .map(|(_, _, v)| v)
}

/// Look up a Table 9 row (in the paper's order of the pair).
pub fn table9(a: &str, b: &str, set: &str) -> Option<&'static [Option<[f64; 3]>; 3]> {
    TABLE9
        .iter()
        .find(|(x, y, k, _)| *x == a && *y == b && *k == set)
        .map(|(_, _, _, v)| v)
}

/// Look up a Table 10 row.
pub fn table10(system: &str, set: &str) -> Option<&'static [Option<[f64; 3]>; 4]> {
    TABLE10
        .iter()
        .find(|(s, k, _)| *s == system && *k == set)
        .map(|(_, _, v)| v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 8's q is eq 14 of its C and T (ρ = 8), to the paper's rounding.
    #[test]
    fn table8_obeys_eq14() {
        for (s, k, worlds) in TABLE8 {
            for m in worlds.iter().flatten() {
                let q = (m.t + 8.0 * m.c) / 2.0;
                assert!((q - m.q).abs() <= 6.0, "{s} {k}: {q} vs {}", m.q);
            }
        }
    }

    #[test]
    fn lookups() {
        assert_eq!(table8("SIE", "-").unwrap()[0].unwrap().t, 562.0);
        assert_eq!(
            table9("UIE", "URL", "R2").unwrap()[1].unwrap(),
            [40., 86., 84.]
        );
        assert_eq!(table10("HDC", "-").unwrap()[3].unwrap()[2], 24.0);
        assert!(table9("URL", "UIE", "R1").is_none());
        assert_eq!(stl_world_column("pen"), Some(2));
    }
}
