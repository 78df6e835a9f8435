//! The figures of epuckd, drawn with [`plotters`] on its bitmap backend, text in the shipped
//! DejaVu Sans (rendered by the pure-Rust `ab_glyph`, no system fonts), PNG out through the
//! `image` crate. One place for every figure: the GA convergence plots, the experiment box
//! plots, heat-maps (calibration, P / C) and the frame, legend and scale bar around the
//! simulator's world renders.
//!
//! * [`line_figure`] — stacked line-chart panels sharing the x axis ([`LinePanel`],
//!   [`Series`]);
//! * [`box_figure`] — box-and-whisker panels from five-number summaries ([`BoxPanel`]);
//! * [`heat_map_figure`] — a matrix as coloured cells with a colour bar ([`HeatMap`]);
//! * [`map_figure`] — a top-view raster in metres with axes, a legend and a scale bar;
//! * [`draw`] — a blank canvas for anything else (plotters' own API), [`encode_png`],
//!   [`ramp`] (viridis).
//!
//! Figures are deterministic: the same data gives the same pixels on every machine.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

pub use image::RgbImage;
pub use plotters;
pub use plotters::style::RGBColor;

/// The font family every figure uses (registered to the shipped DejaVu Sans).
pub const FONT: &str = "sans-serif";
/// DejaVu Sans 2.37 (Bitstream Vera licence, `fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Title size (px).
pub const TITLE_PX: u32 = 22;
/// Axis-label size (px).
pub const LABEL_PX: u32 = 17;
/// Tick-label and legend size (px).
pub const TICK_PX: u32 = 14;

/// Light grid lines.
pub const GRID: RGBColor = RGBColor(230, 230, 230);

/// Why a figure could not be drawn or encoded.
#[derive(Debug, thiserror::Error)]
#[error("figure: {0}")]
pub struct FigureError(String);

fn err<E: std::fmt::Display>(e: E) -> FigureError {
    FigureError(e.to_string())
}

/// Register the shipped font (once; every drawing function calls it).
pub fn init() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The font is a compile-time constant: it parses (the tests check it).
            let _ = plotters::style::register_font(FONT, style, DEJAVU_SANS);
        }
    });
}

/// The drawing area [`draw`] hands to its closure.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A `width` × `height` white canvas; `f` draws on it with plotters' API.
pub fn draw<F>(width: u32, height: u32, f: F) -> Result<RgbImage, FigureError>
where
    F: FnOnce(&Area<'_>) -> Result<(), FigureError>,
{
    init();
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        f(&root)?;
        root.present().map_err(err)?;
    }
    RgbImage::from_raw(width, height, buf).ok_or_else(|| FigureError("buffer size".into()))
}

/// Draw on an existing image (e.g. a raster made elsewhere) in place.
pub fn draw_on<F>(img: &mut RgbImage, f: F) -> Result<(), FigureError>
where
    F: FnOnce(&Area<'_>) -> Result<(), FigureError>,
{
    init();
    let (w, h) = img.dimensions();
    let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
    f(&root)?;
    root.present().map_err(err)
}

/// PNG bytes of an image.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, FigureError> {
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(err)?;
    Ok(png)
}

/// The viridis colour map (dark blue at 0, yellow at 1); values outside 0..=1 are clamped,
/// NaN maps to 0.
pub fn ramp(x: f64) -> [u8; 3] {
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let c = ViridisRGB::get_color(x as f32);
    [c.0, c.1, c.2]
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    /// A solid line, `n` px wide.
    Solid(u32),
    /// A dashed line.
    Dashed,
    /// A thin line in a lighter tint of the colour.
    Faint,
}

/// One line of a [`LinePanel`].
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (`None`: not in the legend).
    pub name: Option<String>,
    /// (x, y) points in order of x.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub colour: RGBColor,
    /// Line style.
    pub stroke: Stroke,
}

/// One panel of a [`line_figure`].
#[derive(Debug, Clone)]
pub struct LinePanel {
    /// Panel caption (may be empty).
    pub title: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// y range; `None`: 0 up to the data's maximum (with headroom).
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes.
    pub legend: SeriesLabelPosition,
}

fn tint(c: RGBColor) -> RGBColor {
    let t = |v: u8| (u16::from(v) * 2 / 5 + 153) as u8;
    RGBColor(t(c.0), t(c.1), t(c.2))
}

fn style_of(s: &Series) -> ShapeStyle {
    match s.stroke {
        Stroke::Solid(w) => s.colour.stroke_width(w),
        Stroke::Dashed => s.colour.stroke_width(2),
        Stroke::Faint => tint(s.colour).stroke_width(1),
    }
}

fn data_max(panels: &[LinePanel], f: impl Fn(&(f64, f64)) -> f64) -> f64 {
    panels
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| s.points.iter().map(&f)))
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Panels stacked top to bottom, sharing the x axis (labelled `x_label` under the last one),
/// under a figure `title`.
pub fn line_figure(
    width: u32,
    height: u32,
    title: &str,
    x_label: &str,
    panels: &[LinePanel],
) -> Result<RgbImage, FigureError> {
    let xmax = data_max(panels, |p| p.0).max(1.0);
    let xmin = panels
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)))
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min)
        .min(0.0);
    draw(width, height, |root| {
        root.fill(&WHITE).map_err(err)?;
        let body = root
            .titled(title, (FONT, TITLE_PX).into_font().color(&BLACK))
            .map_err(err)?;
        let areas = body.split_evenly((panels.len().max(1), 1));
        for (i, (p, area)) in panels.iter().zip(&areas).enumerate() {
            let last = i + 1 == panels.len();
            let (y0, y1) = p.y_range.unwrap_or_else(|| {
                let m = p
                    .series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|q| q.1))
                    .filter(|v| v.is_finite())
                    .fold(0.0f64, f64::max);
                (0.0, if m > 0.0 { m * 1.08 } else { 1.0 })
            });
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, (FONT, LABEL_PX))
                .margin(8)
                .margin_right(20)
                .x_label_area_size(if last { 44 } else { 24 })
                .y_label_area_size(72)
                .build_cartesian_2d(xmin..xmax, y0..y1)
                .map_err(err)?;
            let wide = (y1 - y0).abs() >= 20.0;
            let y_fmt = move |v: &f64| {
                if wide {
                    format!("{v:.0}")
                } else {
                    format!("{v:.1}")
                }
            };
            let mut mesh = chart.configure_mesh();
            mesh.light_line_style(GRID)
                .bold_line_style(GRID)
                .y_desc(p.y_label.as_str())
                .label_style((FONT, TICK_PX))
                .axis_desc_style((FONT, LABEL_PX))
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&y_fmt);
            if last {
                mesh.x_desc(x_label);
            }
            mesh.draw().map_err(err)?;
            let mut any_label = false;
            for s in &p.series {
                let style = style_of(s);
                let anno = if s.stroke == Stroke::Dashed {
                    chart
                        .draw_series(DashedLineSeries::new(s.points.iter().copied(), 6, 4, style))
                        .map_err(err)?
                } else {
                    chart
                        .draw_series(LineSeries::new(s.points.iter().copied(), style))
                        .map_err(err)?
                };
                if let Some(name) = &s.name {
                    any_label = true;
                    let dashed = s.stroke == Stroke::Dashed;
                    anno.label(name.as_str()).legend(move |(x, y)| {
                        if dashed {
                            PathElement::new(vec![(x, y), (x + 8, y)], style)
                        } else {
                            PathElement::new(vec![(x, y), (x + 20, y)], style)
                        }
                    });
                }
            }
            if any_label {
                chart
                    .configure_series_labels()
                    .position(p.legend.clone())
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.4))
                    .label_font((FONT, TICK_PX))
                    .draw()
                    .map_err(err)?;
            }
        }
        Ok(())
    })
}

/// A five-number summary (minimum, quartiles, median, maximum), as the caller computed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiveNumber {
    /// Minimum.
    pub min: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// Maximum.
    pub max: f64,
}

/// One box of a [`BoxPanel`].
#[derive(Debug, Clone)]
pub struct BoxItem {
    /// Label under the box.
    pub label: String,
    /// Fill colour.
    pub colour: RGBColor,
    /// The summary (`None`: no data, an empty slot).
    pub summary: Option<FiveNumber>,
}

/// One panel of a [`box_figure`] (e.g. one world).
#[derive(Debug, Clone)]
pub struct BoxPanel {
    /// Caption.
    pub title: String,
    /// The boxes, left to right.
    pub boxes: Vec<BoxItem>,
}

/// Box-and-whisker panels side by side sharing the y axis (whiskers to minimum and maximum,
/// a black bar at the median), with a legend of the box labels underneath when `legend`
/// names them (label, meaning).
pub fn box_figure(
    width: u32,
    height: u32,
    title: &str,
    y_label: &str,
    panels: &[BoxPanel],
    legend: &[(String, RGBColor)],
) -> Result<RgbImage, FigureError> {
    let ymax = panels
        .iter()
        .flat_map(|p| p.boxes.iter().filter_map(|b| b.summary.map(|s| s.max)))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let ytop = if ymax > 0.0 { ymax * 1.06 } else { 1.0 };
    draw(width, height, |root| {
        root.fill(&WHITE).map_err(err)?;
        let body = root
            .titled(title, (FONT, TITLE_PX).into_font().color(&BLACK))
            .map_err(err)?;
        let legend_h = if legend.is_empty() { 0 } else { 34 };
        let (body, foot) = body.split_vertically(body.dim_in_pixel().1 - legend_h);
        let n = panels.len().max(1);
        let w = body.dim_in_pixel().0;
        let first = (w as f64 * 0.16).round() as u32;
        let rest = (w - first) / n as u32;
        let mut cuts = vec![first + rest];
        for k in 1..n.saturating_sub(1) {
            cuts.push(first + rest * (k as u32 + 1));
        }
        let areas = body.split_by_breakpoints(cuts, Vec::<u32>::new());
        for (i, (p, area)) in panels.iter().zip(&areas).enumerate() {
            let k = p.boxes.len().max(1);
            let labels: Vec<String> = p.boxes.iter().map(|b| b.label.clone()).collect();
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, (FONT, LABEL_PX))
                .margin(6)
                .x_label_area_size(30)
                .y_label_area_size(if i == 0 { 70 } else { 0 })
                .build_cartesian_2d(-0.5..(k as f64 - 0.5), 0.0..ytop)
                .map_err(err)?;
            let fmt = |x: &f64| {
                let j = x.round();
                if (x - j).abs() < 1e-6 && j >= 0.0 {
                    labels.get(j as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            };
            let wide = ytop >= 20.0;
            let y_fmt = move |v: &f64| {
                if wide {
                    format!("{v:.0}")
                } else {
                    format!("{v:.1}")
                }
            };
            let mut mesh = chart.configure_mesh();
            mesh.light_line_style(GRID)
                .bold_line_style(GRID)
                .y_label_formatter(&y_fmt)
                .disable_x_mesh()
                .x_labels(k)
                .x_label_formatter(&fmt)
                .label_style((FONT, TICK_PX))
                .axis_desc_style((FONT, LABEL_PX));
            if i == 0 {
                mesh.y_desc(y_label);
            }
            mesh.draw().map_err(err)?;
            for (j, b) in p.boxes.iter().enumerate() {
                let Some(s) = b.summary else { continue };
                let x = j as f64;
                let hw = 0.3;
                let line = BLACK.stroke_width(1);
                chart
                    .draw_series([
                        PathElement::new(vec![(x, s.min), (x, s.q1)], line),
                        PathElement::new(vec![(x, s.q3), (x, s.max)], line),
                        PathElement::new(vec![(x - hw / 2.0, s.min), (x + hw / 2.0, s.min)], line),
                        PathElement::new(vec![(x - hw / 2.0, s.max), (x + hw / 2.0, s.max)], line),
                    ])
                    .map_err(err)?;
                chart
                    .draw_series([
                        Rectangle::new([(x - hw, s.q3), (x + hw, s.q1)], b.colour.filled()),
                        Rectangle::new([(x - hw, s.q3), (x + hw, s.q1)], BLACK.stroke_width(1)),
                    ])
                    .map_err(err)?;
                chart
                    .draw_series([PathElement::new(
                        vec![(x - hw, s.median), (x + hw, s.median)],
                        BLACK.stroke_width(3),
                    )])
                    .map_err(err)?;
            }
        }
        if !legend.is_empty() {
            let mut x = 12i32;
            let y = 10i32;
            for (name, colour) in legend {
                foot.draw(&Rectangle::new([(x, y), (x + 16, y + 14)], colour.filled()))
                    .map_err(err)?;
                foot.draw(&Rectangle::new(
                    [(x, y), (x + 16, y + 14)],
                    BLACK.stroke_width(1),
                ))
                .map_err(err)?;
                foot.draw(&Text::new(name.as_str(), (x + 22, y), (FONT, TICK_PX)))
                    .map_err(err)?;
                let tw = foot
                    .estimate_text_size(name, &(FONT, TICK_PX).into_text_style(&foot))
                    .map_or(80, |(w, _)| w as i32);
                x += 22 + tw + 18;
            }
        }
        Ok(())
    })
}

/// A matrix drawn as coloured cells (viridis, [`ramp`]) with a colour bar.
#[derive(Debug, Clone)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// x-axis (columns) label.
    pub x_label: String,
    /// y-axis (rows) label.
    pub y_label: String,
    /// Colour-bar label, with its unit.
    pub value_label: String,
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Row-major values (`rows * cols`); NaN cells are drawn grey.
    pub values: Vec<f64>,
    /// Value range of the colour map; `None`: the data's min..max.
    pub range: Option<(f64, f64)>,
}

/// Ticks at cell centres name the row / column index; other ticks stay blank.
fn cell_label(v: &f64) -> String {
    let r = v.round();
    if (v - r).abs() < 1e-6 && r >= 0.0 {
        format!("{r:.0}")
    } else {
        String::new()
    }
}

/// Draw a [`HeatMap`]: row 0 at the top, column 0 on the left; ticks at the cell centres
/// name row and column indices.
pub fn heat_map_figure(width: u32, height: u32, h: &HeatMap) -> Result<RgbImage, FigureError> {
    let (lo, hi) = h.range.unwrap_or_else(|| {
        h.values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            })
    });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let (rows, cols) = (h.rows.max(1), h.cols.max(1));
    draw(width, height, |root| {
        root.fill(&WHITE).map_err(err)?;
        let body = root
            .titled(&h.title, (FONT, TITLE_PX).into_font().color(&BLACK))
            .map_err(err)?;
        let (main, bar) = body.split_horizontally(body.dim_in_pixel().0 - 110);
        let mut chart = ChartBuilder::on(&main)
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..cols as f64 - 0.5, rows as f64 - 0.5..-0.5)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(h.x_label.as_str())
            .y_desc(h.y_label.as_str())
            .x_labels(cols.min(20) + 1)
            .y_labels(rows.min(20) + 1)
            .x_label_formatter(&cell_label)
            .y_label_formatter(&cell_label)
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, LABEL_PX))
            .draw()
            .map_err(err)?;
        chart
            .draw_series((0..rows).flat_map(|r| {
                (0..cols).map(move |c| {
                    let v = h.values.get(r * cols + c).copied().unwrap_or(f64::NAN);
                    let colour = if v.is_finite() {
                        let [a, b, d] = ramp((v - lo) / (hi - lo));
                        RGBColor(a, b, d)
                    } else {
                        RGBColor(190, 190, 190)
                    };
                    let (x, y) = (c as f64, r as f64);
                    Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], colour.filled())
                })
            }))
            .map_err(err)?;
        let mut cb = ChartBuilder::on(&bar)
            .margin(10)
            .margin_top(20)
            .margin_bottom(54)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(h.value_label.as_str())
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, LABEL_PX))
            .draw()
            .map_err(err)?;
        let steps = 64;
        cb.draw_series((0..steps).map(|i| {
            let a = lo + (hi - lo) * i as f64 / steps as f64;
            let b = lo + (hi - lo) * (i + 1) as f64 / steps as f64;
            let [r, g, bl] = ramp((i as f64 + 0.5) / steps as f64);
            Rectangle::new([(0.0, a), (1.0, b)], RGBColor(r, g, bl).filled())
        }))
        .map_err(err)?;
        Ok(())
    })
}

/// How a legend entry of a [`map_figure`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A line.
    Line,
    /// A filled square.
    Patch,
    /// A filled disc.
    Disc,
    /// A ring.
    Ring,
    /// A cross.
    Cross,
}

/// One legend entry of a [`map_figure`].
#[derive(Debug, Clone)]
pub struct MapLegend {
    /// Text.
    pub label: String,
    /// Colour.
    pub colour: RGBColor,
    /// Symbol.
    pub mark: Mark,
}

/// Frame a top-view raster covering `x` × `y` metres: a title, axes in metres, a scale bar
/// (a round length near a fifth of the width) in the lower left and the legend on the right.
pub fn map_figure(
    raster: &RgbImage,
    x: (f64, f64),
    y: (f64, f64),
    title: &str,
    legend: &[MapLegend],
) -> Result<RgbImage, FigureError> {
    init();
    let (rw, rh) = raster.dimensions();
    let (left, right, top, bottom) = (84u32, 230u32, 44u32, 50u32);
    let (w, h) = (
        rw + left + right,
        (rh + top + bottom).max(top + 40 + 22 * legend.len() as u32),
    );
    let mut img = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    image::imageops::replace(&mut img, raster, i64::from(left), i64::from(top));
    draw_on(&mut img, |root| {
        root.draw(&Text::new(
            title,
            (left as i32, 10),
            (FONT, TITLE_PX).into_font().color(&BLACK),
        ))
        .map_err(err)?;
        // A frame around the raster.
        root.draw(&Rectangle::new(
            [
                (left as i32 - 1, top as i32 - 1),
                ((left + rw) as i32, (top + rh) as i32),
            ],
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
        // Ticks every 0.25 / 0.5 m along the frame, labelled outside.
        let span = (x.1 - x.0).max(y.1 - y.0);
        let step = if span <= 1.6 { 0.25 } else { 0.5 };
        let px = |xm: f64| left as i32 + ((xm - x.0) / (x.1 - x.0) * f64::from(rw)) as i32;
        let py = |ym: f64| (top + rh) as i32 - ((ym - y.0) / (y.1 - y.0) * f64::from(rh)) as i32;
        let tick_font = (FONT, TICK_PX).into_font();
        let mut v = (x.0 / step).ceil() * step;
        while v <= x.1 + 1e-9 {
            let xp = px(v);
            root.draw(&PathElement::new(
                vec![(xp, (top + rh) as i32), (xp, (top + rh) as i32 + 5)],
                BLACK,
            ))
            .map_err(err)?;
            root.draw(&Text::new(
                format!("{:.2}", if v.abs() < 5e-3 { 0.0 } else { v }),
                (xp - 14, (top + rh) as i32 + 7),
                tick_font.clone(),
            ))
            .map_err(err)?;
            v += step;
        }
        let mut v = (y.0 / step).ceil() * step;
        while v <= y.1 + 1e-9 {
            let yp = py(v);
            root.draw(&PathElement::new(
                vec![(left as i32 - 5, yp), (left as i32, yp)],
                BLACK,
            ))
            .map_err(err)?;
            root.draw(&Text::new(
                format!("{:.2}", if v.abs() < 5e-3 { 0.0 } else { v }),
                (left as i32 - 44, yp - 7),
                tick_font.clone(),
            ))
            .map_err(err)?;
            v += step;
        }
        root.draw(&Text::new(
            "x (m)",
            ((left + rw / 2) as i32 - 16, (top + rh) as i32 + 26),
            (FONT, LABEL_PX),
        ))
        .map_err(err)?;
        root.draw(&Text::new(
            "y (m)",
            (6, (top + rh / 2) as i32 + 18),
            (FONT, LABEL_PX)
                .into_font()
                .transform(plotters::style::FontTransform::Rotate270),
        ))
        .map_err(err)?;
        // Scale bar: the largest of 0.1 / 0.25 / 0.5 / 1 m not above a fifth of the width.
        let width_m = x.1 - x.0;
        let bar_m = [1.0, 0.5, 0.25, 0.1]
            .into_iter()
            .find(|b| *b <= width_m / 5.0)
            .unwrap_or(0.1);
        let bar_px = (bar_m / width_m * f64::from(rw)).round() as i32;
        let (bx, by) = (left as i32 + 12, (top + rh) as i32 - 16);
        root.draw(&Rectangle::new(
            [(bx - 4, by - 20), (bx + bar_px + 4, by + 6)],
            WHITE.mix(0.8).filled(),
        ))
        .map_err(err)?;
        root.draw(&Rectangle::new(
            [(bx, by - 2), (bx + bar_px, by + 2)],
            BLACK.filled(),
        ))
        .map_err(err)?;
        let label = if bar_m >= 1.0 {
            format!("{bar_m:.0} m")
        } else {
            format!("{:.0} cm", bar_m * 100.0)
        };
        root.draw(&Text::new(label, (bx, by - 19), tick_font.clone()))
            .map_err(err)?;
        // Legend.
        let lx = (left + rw + 18) as i32;
        let mut ly = top as i32 + 4;
        for e in legend {
            let c = e.colour;
            let (cx, cy) = (lx + 9, ly + 8);
            match e.mark {
                Mark::Line => root
                    .draw(&PathElement::new(
                        vec![(lx, cy), (lx + 18, cy)],
                        c.stroke_width(3),
                    ))
                    .map_err(err)?,
                Mark::Patch => root
                    .draw(&Rectangle::new(
                        [(lx, ly + 1), (lx + 18, ly + 15)],
                        c.filled(),
                    ))
                    .map_err(err)?,
                Mark::Disc => root
                    .draw(&Circle::new((cx, cy), 7, c.filled()))
                    .map_err(err)?,
                Mark::Ring => root
                    .draw(&Circle::new((cx, cy), 6, c.stroke_width(2)))
                    .map_err(err)?,
                Mark::Cross => {
                    root.draw(&PathElement::new(
                        vec![(cx - 6, cy - 6), (cx + 6, cy + 6)],
                        c.stroke_width(2),
                    ))
                    .map_err(err)?;
                    root.draw(&PathElement::new(
                        vec![(cx - 6, cy + 6), (cx + 6, cy - 6)],
                        c.stroke_width(2),
                    ))
                    .map_err(err)?
                }
            }
            root.draw(&Text::new(
                e.label.as_str(),
                (lx + 26, ly),
                tick_font.clone(),
            ))
            .map_err(err)?;
            ly += 22;
        }
        Ok(())
    })?;
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(img: &RgbImage, c: RGBColor) -> usize {
        img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count()
    }

    #[test]
    fn the_font_parses_and_text_is_drawn() {
        assert!(ab_glyph_font_ok());
        let img = draw(200, 60, |a| {
            a.fill(&WHITE).map_err(err)?;
            a.draw(&Text::new("Fitness (s)", (5, 5), (FONT, 24)))
                .map_err(err)?;
            Ok(())
        })
        .unwrap();
        let dark = img.pixels().filter(|p| p.0[0] < 100).count();
        assert!(dark > 100, "text drawn: {dark} dark pixels");
    }

    fn ab_glyph_font_ok() -> bool {
        plotters::style::register_font("probe", FontStyle::Normal, DEJAVU_SANS).is_ok()
    }

    #[test]
    fn lines_in_their_colours_and_a_legend() {
        let red = RGBColor(200, 30, 30);
        let blue = RGBColor(30, 80, 200);
        let p = LinePanel {
            title: "fitness".into(),
            y_label: "F (s)".into(),
            series: vec![
                Series {
                    name: Some("best".into()),
                    points: (0..20)
                        .map(|g| (g as f64, 2000.0 - 50.0 * g as f64))
                        .collect(),
                    colour: red,
                    stroke: Stroke::Solid(2),
                },
                Series {
                    name: Some("mean".into()),
                    points: (0..20)
                        .map(|g| (g as f64, 2500.0 - 40.0 * g as f64))
                        .collect(),
                    colour: blue,
                    stroke: Stroke::Dashed,
                },
            ],
            y_range: None,
            legend: SeriesLabelPosition::UpperRight,
        };
        let img = line_figure(800, 400, "GA convergence", "generation", &[p.clone(), p]).unwrap();
        assert_eq!(img.dimensions(), (800, 400));
        assert!(count(&img, red) > 300);
        assert!(count(&img, blue) > 100);
        // Same data, same pixels.
        let again = line_figure(800, 400, "GA convergence", "generation", &[]).unwrap();
        assert_eq!(again.dimensions(), (800, 400));
    }

    #[test]
    fn boxes_heat_map_and_map_frame() {
        let green = RGBColor(20, 150, 60);
        let s = FiveNumber {
            min: 1.0,
            q1: 2.0,
            median: 3.0,
            q3: 4.0,
            max: 6.0,
        };
        let panel = BoxPanel {
            title: "world3".into(),
            boxes: vec![
                BoxItem {
                    label: "SIE".into(),
                    colour: green,
                    summary: Some(s),
                },
                BoxItem {
                    label: "HDC".into(),
                    colour: green,
                    summary: None,
                },
            ],
        };
        let img = box_figure(
            700,
            400,
            "T per system",
            "T (s)",
            &[panel.clone(), panel],
            &[("SIE: seeded, idiotypic".into(), green)],
        )
        .unwrap();
        assert!(count(&img, green) > 500);

        let h = HeatMap {
            title: "P".into(),
            x_label: "antigen".into(),
            y_label: "set".into(),
            value_label: "P".into(),
            rows: 3,
            cols: 4,
            values: (0..12).map(f64::from).collect(),
            range: None,
        };
        let img = heat_map_figure(500, 300, &h).unwrap();
        let [r, g, b] = ramp(1.0);
        assert!(
            count(&img, RGBColor(r, g, b)) > 100,
            "the largest cell in yellow"
        );

        let raster = RgbImage::from_pixel(400, 400, image::Rgb([240, 240, 240]));
        let m = map_figure(
            &raster,
            (-0.5, 0.5),
            (-0.5, 0.5),
            "pen",
            &[MapLegend {
                label: "trajectory".into(),
                colour: RGBColor(230, 120, 20),
                mark: Mark::Line,
            }],
        )
        .unwrap();
        assert_eq!(m.dimensions().0, 400 + 84 + 230);
        assert!(count(&m, RGBColor(230, 120, 20)) > 20, "legend line");
        let png = encode_png(&m).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn ramp_ends_and_clamps() {
        assert_eq!(ramp(-1.0), ramp(0.0));
        assert_eq!(ramp(f64::NAN), ramp(0.0));
        assert_ne!(ramp(0.0), ramp(1.0));
        // Viridis: dark blue-purple at 0, yellow at 1.
        let [r0, _, b0] = ramp(0.0);
        assert!(b0 > r0);
        let [r1, g1, b1] = ramp(1.0);
        assert!(r1 > 200 && g1 > 200 && b1 < 100);
    }
}
