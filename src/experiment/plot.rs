//! `plot.svg` and `plot.png`: one mean curve per agent over runs, smoothed,
//! with a ±1 standard deviation band, the optimum as a dashed line, and each
//! agent's published level (the experiment file's `published`) as a dotted
//! line in its colour.
//!
//! Smoothing: each run's returns are averaged over consecutive bins of
//! `episodes / 150` episodes (at least 1), then mean and standard deviation
//! are taken over runs per bin. (The published plots used an exponential
//! moving average and shaded the standard error; the paper's text says
//! standard deviation, which is what this draws.) Text in the PNG is drawn
//! with DejaVu Sans embedded in the binary, so no font package is needed.
//!
//! The drawing is the `plots` feature (on by default): without it,
//! [`write`] draws nothing, and a results directory holds its records alone.

use super::results::{mean_std, IoError, Loaded};
#[cfg(feature = "plots")]
use super::schema::{published_levels, Published};
#[cfg(feature = "plots")]
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Why the plots could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The drawing library failed (its message, as it gives it).
    #[error("drawing the plot: {0}")]
    Draw(String),
    /// `plot.svg` could not be written.
    #[error(transparent)]
    Write(#[from] IoError),
    /// The finished `plot.png` could not be renamed into place.
    #[error("{}: could not rename the finished file into place: {source}", .path.display())]
    Rename {
        /// `plot.png`.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

const BINS: usize = 150;

/// Tableau 10: distinct, and legible on white.
#[cfg(feature = "plots")]
const COLOURS: [RGBColor; 10] = [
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

/// A smoothed curve: bin centres, means and standard deviations.
pub struct Curve {
    /// Agent.
    pub name: String,
    /// Episode at the centre of each bin.
    pub x: Vec<f64>,
    /// Mean over runs of the bin's mean return.
    pub mean: Vec<f64>,
    /// Standard deviation over runs.
    pub std: Vec<f64>,
}

/// The smoothed curves of every agent.
pub fn curves(loaded: &Loaded) -> Vec<Curve> {
    loaded
        .manifest
        .agents
        .iter()
        .zip(&loaded.runs)
        .map(|(name, runs)| {
            let n = runs.iter().map(|r| r.returns.len()).min().unwrap_or(0);
            let width = n.div_ceil(BINS).max(1);
            let mut curve = Curve { name: name.clone(), x: vec![], mean: vec![], std: vec![] };
            let mut start = 0;
            while start < n {
                let end = (start + width).min(n);
                let per_run: Vec<f64> = runs
                    .iter()
                    .map(|r| r.returns[start..end].iter().map(|&v| v as f64).sum::<f64>() / (end - start) as f64)
                    .collect();
                let (m, s) = mean_std(&per_run);
                curve.x.push((start + end - 1) as f64 / 2.0);
                curve.mean.push(m);
                curve.std.push(s);
                start = end;
            }
            curve
        })
        .collect()
}

#[cfg(feature = "plots")]
pub(crate) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is a valid TTF shipped by the `dejavu` crate.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

#[cfg(feature = "plots")]
fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    loaded: &Loaded,
    published: &[(String, Published)],
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Draw(format!("{x:?}"));
    root.fill(&WHITE).map_err(e)?;
    let curves = curves(loaded);
    let m = &loaded.manifest;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for c in &curves {
        for (mu, s) in c.mean.iter().zip(&c.std) {
            if mu.is_finite() {
                lo = lo.min(mu - s);
                hi = hi.max(mu + s);
            }
        }
    }
    // Published levels of the agents drawn, in their colours.
    // A published peak is drawn as sparser dots, at its level.
    let levels: Vec<(usize, String, f64, usize)> = published
        .iter()
        .filter_map(|(name, p)| {
            let i = curves.iter().position(|c| &c.name == name)?;
            let level = (i, format!("{name} published {}", p.level), p.level, 120);
            Some(
                std::iter::once(level).chain(p.peak.map(|peak| (i, format!("{name} published peak {peak}"), peak, 40))),
            )
        })
        .flatten()
        .collect();
    for &o in m.optimum.map(|o| o as f64).iter().chain(levels.iter().map(|(_, _, l, _)| l)) {
        lo = lo.min(o);
        hi = hi.max(o);
    }
    if !lo.is_finite() {
        lo = 0.0;
        hi = 1.0;
    }
    let pad = ((hi - lo) * 0.05).max(0.1);
    let x_max = m.agent_episodes.iter().copied().chain([m.episodes]).max().unwrap_or(1).max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            match loaded.partial() {
                None => format!("{} — mean of {} runs, band ±1 std", m.experiment, m.runs),
                Some(p) => format!("{} — partial: {p}, band ±1 std", m.experiment),
            },
            ("sans-serif", 22),
        )
        .margin(14)
        .margin_right(44)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..x_max, (lo - pad)..(hi + pad))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_desc("return per episode")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    for (i, c) in curves.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()].to_rgba();
        let band: Vec<(f64, f64)> =
            c.x.iter()
                .zip(c.mean.iter().zip(&c.std))
                .map(|(&x, (&mu, &s))| (x, mu + s))
                .chain(c.x.iter().zip(c.mean.iter().zip(&c.std)).rev().map(|(&x, (&mu, &s))| (x, mu - s)))
                .collect();
        chart.draw_series(std::iter::once(Polygon::new(band, colour.mix(0.15)))).map_err(e)?;
        chart
            .draw_series(LineSeries::new(c.x.iter().copied().zip(c.mean.iter().copied()), colour.stroke_width(2)))
            .map_err(e)?
            .label(c.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    if let Some(o) = m.optimum {
        let o = o as f64;
        let dashes = (0..60).map(|i| {
            let a = x_max * i as f64 / 60.0;
            PathElement::new(vec![(a, o), (a + x_max / 120.0, o)], BLACK.stroke_width(1))
        });
        chart.draw_series(dashes).map_err(e)?;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, o), (0.0, o)], BLACK)))
            .map_err(e)?
            .label(format!("optimum {o:.1}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
    }
    for (i, label, level, n) in levels {
        let colour = COLOURS[i % COLOURS.len()].to_rgba();
        let dots = (0..n).map(move |k| {
            let a = x_max * k as f64 / n as f64;
            PathElement::new(vec![(a, level), (a + x_max / 480.0, level)], colour.stroke_width(2))
        });
        chart.draw_series(dots).map_err(e)?.label(label).legend(move |(x, y)| {
            // Dotted, as on the chart: three short dashes.
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (4, 0)], colour.stroke_width(2))
                + PathElement::new(vec![(8, 0), (12, 0)], colour.stroke_width(2))
                + PathElement::new(vec![(16, 0), (20, 0)], colour.stroke_width(2))
        });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// [`write`] with its error as text: the form `runner.rs` still maps
/// (`RunError::Results` holds a `String`); other callers use [`write`].
pub fn write_plots(loaded: &Loaded, out: &Path) -> Result<(), String> {
    write(loaded, out).map_err(|e| e.to_string())
}

/// Writes `plot.svg` and `plot.png` into `out`; without the `plots`
/// feature, nothing.
#[cfg(not(feature = "plots"))]
pub fn write(loaded: &Loaded, out: &Path) -> Result<(), PlotError> {
    let _ = (loaded, out);
    Ok(())
}

/// Writes `plot.svg` and `plot.png` into `out`; without the `plots`
/// feature, nothing.
#[cfg(feature = "plots")]
pub fn write(loaded: &Loaded, out: &Path) -> Result<(), PlotError> {
    register_font();
    // The levels come from the experiment as run, read leniently: a
    // directory of any environment kind, or without the file, still plots.
    let published =
        std::fs::read_to_string(out.join("experiment.toml")).map(|t| published_levels(&t)).unwrap_or_default();
    let size = (960, 600);
    let mut svg = String::new();
    draw(SVGBackend::with_string(&mut svg, size).into_drawing_area(), loaded, &published)?;
    super::results::write_atomic(&out.join("plot.svg"), svg.as_bytes())?;
    // The bitmap backend writes the file itself: draw to a temporary name,
    // then rename, as for every other result.
    let png = out.join("plot.png");
    let tmp = out.join(format!("plot.png.{}.tmp.png", std::process::id()));
    draw(BitMapBackend::new(&tmp, size).into_drawing_area(), loaded, &published)?;
    std::fs::rename(&tmp, &png).map_err(|source| PlotError::Rename { path: png, source })?;
    Ok(())
}
