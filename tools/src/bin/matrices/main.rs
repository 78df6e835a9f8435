//! `matrices IN.mcap OUT.png [--cycle N]`: the P and C matrices of one recorded cycle (the
//! last one by default) as heat-maps, drawn by the shared plotting crate. It shows what the
//! live view's `/ais/p_image` and `/ais/c_image` panels show, with axes and colour bars.

use std::path::PathBuf;

use anyhow::{Context, anyhow, bail};
use epuck_plot::HeatMap;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let (Some(input), Some(out)) = (args.next(), args.next()) else {
        bail!("usage: matrices IN.mcap OUT.png [--cycle N]");
    };
    let cycle: Option<u64> = match (args.next().as_deref(), args.next()) {
        (Some("--cycle"), Some(n)) => Some(n.parse().context("--cycle")?),
        (None, _) => None,
        _ => bail!("usage: matrices IN.mcap OUT.png [--cycle N]"),
    };
    let bytes = std::fs::read(&input).with_context(|| input.clone())?;
    let mut chosen: Option<serde_json::Value> = None;
    for m in mcap::MessageStream::new(&bytes).map_err(|e| anyhow!("{input}: {e}"))? {
        let m = m.map_err(|e| anyhow!("{input}: {e}"))?;
        if m.channel.topic != "/ais/matrices" {
            continue;
        }
        let v: serde_json::Value =
            serde_json::from_slice(&m.data).with_context(|| format!("{input}: /ais/matrices"))?;
        if cycle.is_none_or(|c| v["cycle"].as_u64() == Some(c)) {
            chosen = Some(v);
        }
    }
    let v = chosen.ok_or_else(|| anyhow!("{input}: no /ais/matrices message for that cycle"))?;
    let dims = |k: &str| {
        v[k].as_u64()
            .map(|x| x as usize)
            .ok_or_else(|| anyhow!("{input}: {k}"))
    };
    let (sets, antigens) = (dims("sets")?, dims("antigens")?);
    let flat = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .into_iter()
            .flatten()
            .flat_map(|r| {
                r.as_array()
                    .into_iter()
                    .flatten()
                    .map(|x| x.as_f64().unwrap_or(f64::NAN))
            })
            .collect()
    };
    let map = |name: &str, values: Vec<f64>, what: &str| HeatMap {
        title: format!("{name}, run {} cycle {}", v["run"], v["cycle"]),
        x_label: "antigen m (Table 1)".into(),
        y_label: "antibody set i".into(),
        value_label: what.into(),
        rows: sets,
        cols: antigens,
        values,
        range: None,
    };
    let p = epuck_plot::heat_map_figure(520, 340, &map("paratope P", flat("p"), "P (eq 4, 6)"))?;
    let c = epuck_plot::heat_map_figure(520, 340, &map("concentration C", flat("c"), "C (eq 8)"))?;
    let mut img = epuck_plot::RgbImage::from_pixel(1040, 340, image::Rgb([255, 255, 255]));
    image::imageops::replace(&mut img, &p, 0, 0);
    image::imageops::replace(&mut img, &c, 520, 0);
    let png = epuck_plot::encode_png(&img)?;
    let out = PathBuf::from(out);
    epuckd::atomic::write(&out, &png).with_context(|| out.display().to_string())?;
    println!("out={}", out.display());
    Ok(())
}
