//! `calibrate.csv`: the rows of the `experiments calibrate` grids (one per cell, world and seeds
//! file), the two grids' names and axes, and the names of their heat maps — what the
//! calibration runner writes and the report reads back.

use std::path::Path;
use std::str::FromStr;

use anyhow::{Context, bail};
use epuckd::config::Config;

use super::write_atomic;

/// The CSV file name.
pub const CSV: &str = "calibrate.csv";

/// The two grids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum GridKind {
    /// Rows b, columns k3 (eq 7).
    BK3,
    /// Rows k1, columns k2 (eqs 9, 10).
    K1K2,
}

impl GridKind {
    /// Name in the CSV and file names (`b_k3`, `k1_k2`).
    pub const fn name(self) -> &'static str {
        match self {
            GridKind::BK3 => "b_k3",
            GridKind::K1K2 => "k1_k2",
        }
    }

    /// Row and column variable names.
    pub const fn axes(self) -> (&'static str, &'static str) {
        match self {
            GridKind::BK3 => ("b", "k3"),
            GridKind::K1K2 => ("k1", "k2"),
        }
    }

    /// `cfg` with this grid's two constants set.
    pub fn apply(self, cfg: &Config, row: f64, col: f64) -> Config {
        let mut c = cfg.clone();
        match self {
            GridKind::BK3 => {
                c.ais.b = row;
                c.ais.k3 = col;
            }
            GridKind::K1K2 => {
                c.ais.k1 = row;
                c.ais.k2 = col;
            }
        }
        c
    }
}

impl FromStr for GridKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "b_k3" | "b-k3" | "bk3" => Ok(GridKind::BK3),
            "k1_k2" | "k1-k2" | "k1k2" => Ok(GridKind::K1K2),
            _ => Err(format!("unknown grid {s:?}: expected b_k3 or k1_k2")),
        }
    }
}

/// One cell and world of a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct CellRow {
    /// Grid.
    pub grid: GridKind,
    /// Row value.
    pub row: f64,
    /// Column value.
    pub col: f64,
    /// World, or `all`.
    pub world: String,
    /// Seeds file (1-based), or `all` (pooled over the files).
    pub file: String,
    /// Trials.
    pub n: usize,
    /// Σ differences / Σ steps.
    pub pooled_rate: f64,
    /// Mean of the per-run rates.
    pub run_rate: f64,
    /// Mean ˢT (capped).
    pub t_s: f64,
    /// Mean ˢC (capped).
    pub collisions: f64,
    /// Mean ˢq (eq 14, capped).
    pub q: f64,
    /// Failures (either cap).
    pub failures: usize,
}

/// The CSV header.
pub const HEADER: &str =
    "grid,row,col,world,file,n,pooled_rate,run_rate,mean_T,mean_C,mean_q,failures";

impl CellRow {
    fn to_csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            self.grid.name(),
            self.row,
            self.col,
            self.world,
            self.file,
            self.n,
            self.pooled_rate,
            self.run_rate,
            self.t_s,
            self.collisions,
            self.q,
            self.failures
        )
    }

    fn from_csv(line: &str) -> Result<CellRow, String> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 12 {
            return Err(format!("{} fields, expected 12", f.len()));
        }
        let num = |i: usize| -> Result<f64, String> {
            f[i].parse::<f64>()
                .map_err(|_| format!("field {}: cannot parse {:?}", i + 1, f[i]))
        };
        let int = |i: usize| -> Result<usize, String> {
            f[i].parse::<usize>()
                .map_err(|_| format!("field {}: cannot parse {:?}", i + 1, f[i]))
        };
        Ok(CellRow {
            grid: f[0].parse()?,
            row: num(1)?,
            col: num(2)?,
            world: f[3].to_string(),
            file: f[4].to_string(),
            n: int(5)?,
            pooled_rate: num(6)?,
            run_rate: num(7)?,
            t_s: num(8)?,
            collisions: num(9)?,
            q: num(10)?,
            failures: int(11)?,
        })
    }
}

/// Read `calibrate.csv` (missing: `None`); errors name the file and line.
pub fn read(dir: &Path) -> anyhow::Result<Option<Vec<CellRow>>> {
    let path = dir.join(CSV);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        bail!(
            "{}:1: unexpected header; expected {HEADER:?}",
            path.display()
        );
    }
    let mut out = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.is_empty() {
            continue;
        }
        out.push(
            CellRow::from_csv(l)
                .map_err(|e| anyhow::anyhow!("{}:{}: {e}", path.display(), i + 2))?,
        );
    }
    Ok(Some(out))
}

/// The (b, k3) and (k1, k2) of `cfg`, to mark on the maps.
pub fn chosen_of(cfg: &Config) -> [(GridKind, f64, f64); 2] {
    [
        (GridKind::BK3, cfg.ais.b, cfg.ais.k3),
        (GridKind::K1K2, cfg.ais.k1, cfg.ais.k2),
    ]
}

/// Write `calibrate.csv` into `out`.
pub fn write_csv(rows: &[CellRow], out: &Path) -> anyhow::Result<()> {
    let mut s = String::from(HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.to_csv());
        s.push('\n');
    }
    write_atomic(&out.join(CSV), s.as_bytes())
}

/// File name of a heat map.
pub fn png_name(kind: GridKind, metric: &str) -> String {
    format!("calibrate_{}_{metric}.png", kind.name())
}

/// The grids that have rows in `rows`, in order.
pub fn grids_in(rows: &[CellRow]) -> Vec<GridKind> {
    let mut kinds: Vec<GridKind> = rows.iter().map(|r| r.grid).collect();
    kinds.sort();
    kinds.dedup();
    kinds
}

/// A rate as a percentage with one decimal (`19.5 %`), as the calibration's tables and heat
/// maps print it.
pub fn rate_pct(v: f64) -> String {
    format!("{:.1} %", 100.0 * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_and_errors() {
        let r = CellRow {
            grid: GridKind::BK3,
            row: 100.0,
            col: 0.03,
            world: "world3".into(),
            file: "all".into(),
            n: 10,
            pooled_rate: 0.2,
            run_rate: 0.19,
            t_s: 512.5,
            collisions: 0.5,
            q: 258.25,
            failures: 0,
        };
        assert_eq!(CellRow::from_csv(&r.to_csv()).unwrap(), r);
        assert!(CellRow::from_csv("b_k3,1,2").is_err());
        let e = CellRow::from_csv("b_k3,x,0,all,all,1,0,0,0,0,0,0").unwrap_err();
        assert!(e.contains("field 2"), "{e}");
    }

    #[test]
    fn grid_applies_its_constants() {
        let c = Config::default();
        let b = GridKind::BK3.apply(&c, 50.0, 0.1);
        assert_eq!((b.ais.b, b.ais.k3), (50.0, 0.1));
        let k = GridKind::K1K2.apply(&c, 0.5, 1.5);
        assert_eq!((k.ais.k1, k.ais.k2, k.ais.b), (0.5, 1.5, c.ais.b));
    }
}
