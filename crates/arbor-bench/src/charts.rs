//! Charts of a bench run, as SVG and PNG (plotters), so results read at a glance.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Text needs a font; plotters' pure-Rust renderer takes one registered by hand. DejaVu Sans
/// ships with Debian (fonts-dejavu-core); without it charts are skipped, and the report says.
pub fn register_font() -> Result<()> {
    const CANDIDATES: &[&str] = &[
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
    ];
    let path = CANDIDATES
        .iter()
        .find(|p| Path::new(p).exists())
        .ok_or_else(|| anyhow!("no DejaVuSans.ttf found (install fonts-dejavu-core)"))?;
    let bytes: &'static [u8] = Box::leak(std::fs::read(path)?.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| anyhow!("cannot read the font {path}"))
}

/// One bar per series in each group; `None` leaves a gap.
pub struct Bars<'a> {
    pub title: &'a str,
    pub y_label: &'a str,
    pub groups: &'a [String],
    pub series: &'a [(String, Vec<Option<f64>>)],
    pub log: bool,
}

const SIZE: (u32, u32) = (1280, 720);

fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// A chart that draws on any plotters backend.
trait Chart {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Write `stem.svg` and `stem.png`.
fn svg_and_png(stem: &Path, chart: &impl Chart) -> Result<()> {
    let svg = stem.with_extension("svg");
    chart.draw(SVGBackend::new(&svg, SIZE).into_drawing_area())?;
    let png = stem.with_extension("png");
    chart.draw(BitMapBackend::new(&png, SIZE).into_drawing_area())
}

impl Chart for Bars<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw_bars(root, self)
    }
}

impl Chart for Scatter<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw_scatter(root, self)
    }
}

/// Write the bar chart as `stem.svg` and `stem.png`.
pub fn bars(stem: &Path, b: &Bars) -> Result<()> {
    svg_and_png(stem, b)
}

fn draw_bars<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, b: &Bars) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
    let values = b
        .series
        .iter()
        .flat_map(|(_, v)| v.iter().flatten().copied());
    let (lo, hi) = values.fold((f64::INFINITY, 0f64), |(l, h), v| (l.min(v), h.max(v)));
    let hi = if hi > 0.0 { hi } else { 1.0 };
    let n = b.groups.len().max(1) as f64;
    let k = b.series.len().max(1) as f64;
    let width = 0.8 / k;
    let x_label = |x: &f64| {
        let i = x.floor() as usize;
        if (x - i as f64 - 0.5).abs() < 1e-6 {
            b.groups.get(i).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    macro_rules! draw {
        ($chart:expr, $base:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(b.groups.len() * 2 + 1)
                .x_label_formatter(&x_label)
                .y_desc(b.y_label)
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
            for (s, (name, vals)) in b.series.iter().enumerate() {
                let color = palette(s);
                let rects = vals.iter().enumerate().filter_map(|(g, v)| {
                    v.map(|v| {
                        let x0 = g as f64 + 0.1 + s as f64 * width;
                        Rectangle::new([(x0, $base), (x0 + width * 0.95, v)], color.filled())
                    })
                });
                chart
                    .draw_series(rects)
                    .map_err(|e| anyhow!("{e:?}"))?
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled())
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
        }};
    }
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(b.title, ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(80);
    if b.log {
        let lo = if lo.is_finite() && lo > 0.0 {
            lo / 2.0
        } else {
            0.1
        };
        let chart = builder
            .build_cartesian_2d(0f64..n, (lo..hi * 2.0).log_scale())
            .map_err(|e| anyhow!("{e:?}"))?;
        draw!(chart, lo);
    } else {
        let chart = builder
            .build_cartesian_2d(0f64..n, 0f64..hi * 1.15)
            .map_err(|e| anyhow!("{e:?}"))?;
        draw!(chart, 0.0);
    }
    root.present().map_err(|e| anyhow!("{e:?}"))?;
    Ok(())
}

/// Points `(x, y)` per named series, x on a log scale.
pub struct Scatter<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: &'a [(String, Vec<(f64, f64)>)],
}

/// Write the scatter plot as `stem.svg` and `stem.png`.
pub fn scatter(stem: &Path, s: &Scatter) -> Result<()> {
    svg_and_png(stem, s)
}

fn draw_scatter<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, s: &Scatter) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
    let pts = s.series.iter().flat_map(|(_, p)| p.iter().copied());
    let (x0, x1, y0, y1) = pts.fold(
        (f64::INFINITY, 0f64, f64::INFINITY, 0f64),
        |(a, b, c, d), (x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    let (x0, x1) = if x0.is_finite() && x0 > 0.0 {
        (x0 / 2.0, x1 * 2.0)
    } else {
        (0.1, 10.0)
    };
    let (y0, y1) = if y0.is_finite() {
        (y0 * 0.95, y1 * 1.05)
    } else {
        (0.0, 1.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(s.title, ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
        .map_err(|e| anyhow!("{e:?}"))?;
    chart
        .configure_mesh()
        .x_desc(s.x_label)
        .y_desc(s.y_label)
        .draw()
        .map_err(|e| anyhow!("{e:?}"))?;
    for (i, (name, points)) in s.series.iter().enumerate() {
        let color = palette(i);
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 7, color.filled())))
            .map_err(|e| anyhow!("{e:?}"))?
            .label(name.as_str())
            .legend(move |(x, y)| Circle::new((x + 6, y), 6, color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| anyhow!("{e:?}"))?;
    root.present().map_err(|e| anyhow!("{e:?}"))?;
    Ok(())
}

/// One panel of [`line_panels`]: a line per named series of `(x, y)` points.
pub struct LinePanel<'a> {
    pub y_label: &'a str,
    pub series: &'a [(String, Vec<(f64, f64)>)],
    /// A log scale for y (for times that span orders of magnitude).
    pub log: bool,
}

struct Panels<'a> {
    title: &'a str,
    panels: &'a [LinePanel<'a>],
    x_label: &'a str,
    marks: &'a [f64],
}

impl Chart for Panels<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
        let root = root
            .titled(self.title, ("sans-serif", 24))
            .map_err(|e| anyhow!("{e:?}"))?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for (area, p) in areas.into_iter().zip(self.panels) {
            draw_lines(area, p, self.x_label, self.marks)?;
        }
        Ok(())
    }
}

/// Panels of line charts stacked over one x axis (frames, say), with dashed vertical lines at
/// `marks`, as `stem.svg` and `stem.png`.
pub fn line_panels(
    stem: &Path,
    title: &str,
    panels: &[LinePanel],
    x_label: &str,
    marks: &[f64],
) -> Result<()> {
    svg_and_png(
        stem,
        &Panels {
            title,
            panels,
            x_label,
            marks,
        },
    )
}

fn draw_lines<DB: DrawingBackend>(
    area: DrawingArea<DB, Shift>,
    p: &LinePanel,
    x_label: &str,
    marks: &[f64],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let pts = p.series.iter().flat_map(|(_, s)| s.iter().copied());
    let (x0, x1, y0, y1) = pts.fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), (x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    let (x0, x1) = if x0.is_finite() {
        (x0, x1.max(x0 + 1.0))
    } else {
        (0.0, 1.0)
    };
    macro_rules! draw {
        ($chart:expr, $y0:expr, $y1:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(p.y_label)
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
            for &m in marks {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(m, $y0), (m, $y1)],
                        6,
                        4,
                        BLACK.mix(0.5).stroke_width(1),
                    ))
                    .map_err(|e| anyhow!("{e:?}"))?;
            }
            for (i, (name, points)) in p.series.iter().enumerate() {
                let color = palette(i);
                chart
                    .draw_series(LineSeries::new(
                        points.iter().copied(),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| anyhow!("{e:?}"))?
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(|e| anyhow!("{e:?}"))?;
        }};
    }
    let mut builder = ChartBuilder::on(&area);
    builder
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80);
    if p.log {
        let (lo, hi) = if y0.is_finite() && y0 > 0.0 {
            (y0 / 1.5, y1 * 1.5)
        } else {
            (0.1, 10.0)
        };
        let chart = builder
            .build_cartesian_2d(x0..x1, (lo..hi).log_scale())
            .map_err(|e| anyhow!("{e:?}"))?;
        draw!(chart, lo, hi);
    } else {
        let (lo, hi) = if y0.is_finite() {
            let pad = (y1 - y0).max(y1.abs() * 0.01) * 0.08;
            (y0 - pad, y1 + pad)
        } else {
            (0.0, 1.0)
        };
        let chart = builder
            .build_cartesian_2d(x0..x1, lo..hi)
            .map_err(|e| anyhow!("{e:?}"))?;
        draw!(chart, lo, hi);
    }
    area.present().map_err(|e| anyhow!("{e:?}"))?;
    Ok(())
}
