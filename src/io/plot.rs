//! PNG charts (`granite plot`, `granite validate`): panels of x–y series drawn with `plotters` — the
//! run's values as dots, closed forms as lines — and the history, profile and fracture charts of a
//! run directory.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Most points a line series draws (a history of a million rows is decimated to this).
pub const MAX_LINE_POINTS: usize = 20_000;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    /// A line through the points in order (closed forms).
    Line,
    /// A dot at each point (granite's values).
    Dots,
}

/// One named series of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// `(x, y)` points; non-finite ones (and beyond ±1e300) are skipped.
    pub points: Vec<(f64, f64)>,
    /// Line or dots.
    pub style: Style,
}

impl Series {
    /// A line series; beyond [`MAX_LINE_POINTS`] points, each run of consecutive points is kept as its
    /// lowest and highest (in order), so that peaks survive the decimation.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        let points = if points.len() <= MAX_LINE_POINTS {
            points
        } else {
            let run = points.len().div_ceil(MAX_LINE_POINTS / 2);
            let mut thin = Vec::with_capacity(MAX_LINE_POINTS + 1);
            for chunk in points.chunks(run) {
                let finite = || chunk.iter().enumerate().filter(|(_, p)| drawable(p.0) && drawable(p.1));
                let lo = finite().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i);
                let hi = finite().max_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i);
                if let (Some(lo), Some(hi)) = (lo, hi) {
                    thin.push(chunk[lo.min(hi)]);
                    if lo != hi {
                        thin.push(chunk[lo.max(hi)]);
                    }
                }
            }
            thin
        };
        Self { name: name.into(), points, style: Style::Line }
    }
    /// A dot series, thinned to at most `max` evenly spaced points (every point when fewer).
    pub fn dots(name: impl Into<String>, points: Vec<(f64, f64)>, max: usize) -> Self {
        let stride = points.len().div_ceil(max.max(1)).max(1);
        let mut thin: Vec<(f64, f64)> = points.iter().step_by(stride).copied().collect();
        if let (Some(&last), Some(&kept)) = (points.last(), thin.last()) {
            if kept != last {
                thin.push(last);
            }
        }
        Self { name: name.into(), points: thin, style: Style::Dots }
    }
}

/// One chart: title, axis labels, series.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// x axis label (with unit).
    pub x: String,
    /// y axis label (with unit).
    pub y: String,
    /// A logarithmic y axis (ratios): only positive values are drawn.
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
}

/// A figure: panels in a grid of at most two columns, written as one PNG.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File name (without directory), `*.png`.
    pub file: String,
    /// The panels.
    pub panels: Vec<Panel>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// Whether a value can be drawn: finite and within ±1e300 (the chart's tick arithmetic on values near
/// `f64::MAX` overflows and never ends); others are left out like NaN.
fn drawable(v: f64) -> bool {
    v.is_finite() && v.abs() <= 1e300
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|&v| drawable(v)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    // Halves first: the span of values near ±f64::MAX overflows.
    let half = hi / 2.0 - lo / 2.0;
    if half <= 0.5e-12 * lo.abs().max(hi.abs()) {
        let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return ((lo - pad).max(-f64::MAX), (hi + pad).min(f64::MAX));
    }
    let pad = 0.1 * half;
    ((lo - pad).max(-f64::MAX), (hi + pad).min(f64::MAX))
}

/// A tick label with as many decimals as the axis span needs (scientific beyond 1e5 or below 1e-3).
fn label(v: f64, span: f64) -> String {
    let span = span.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&span) {
        format!("{v:.2e}")
    } else {
        let decimals = (2.0 - span.log10().floor()).clamp(0.0, 5.0) as usize;
        format!("{v:.decimals$}")
    }
}

/// Writes `fig` as `dir/fig.file`.
pub fn write(dir: &Path, fig: &Figure) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let path = dir.join(&fig.file);
    let fail = |e: String| {
        let hint = if e.contains("font") || e.contains("Font") {
            " (no font found: install a TrueType font, e.g. Debian's fonts-dejavu-core)"
        } else {
            ""
        };
        Error::Runtime(format!("{}: {e}{hint}", path.display()))
    };
    let cols = fig.panels.len().clamp(1, 2);
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let root = BitMapBackend::new(&path, (640 * cols as u32, 440 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let areas = root.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
        let mut builder = ChartBuilder::on(area);
        builder.caption(&panel.title, ("sans-serif", 20)).margin(12).x_label_area_size(45).y_label_area_size(80);
        if panel.log_y {
            // Decades that hold every positive value (a ratio column: 1 down to 1e-9).
            let positive = |v: f64| drawable(v) && v > 0.0;
            let ys = panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|&v| positive(v));
            let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
            let (y0, y1) = if lo.is_finite() {
                (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0)))
            } else {
                (1e-12, 1.0)
            };
            let chart = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale()).map_err(|e| fail(e.to_string()))?;
            draw_panel(chart, panel, x1 - x0, &|v| format!("{v:.0e}"), &|p| drawable(p.0) && positive(p.1))
                .map_err(fail)?;
        } else {
            let (y0, y1) = range(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
            let chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| fail(e.to_string()))?;
            let ys = y1 - y0;
            draw_panel(chart, panel, x1 - x0, &|v| label(*v, ys), &|p| drawable(p.0) && drawable(p.1)).map_err(fail)?;
        }
    }
    root.present().map_err(|e| fail(e.to_string()))
}

/// Draws `panel`'s mesh, series and legend on `chart` (linear or logarithmic in y), the points `keep`
/// accepts only.
fn draw_panel<'a, Y>(
    mut chart: ChartContext<'a, BitMapBackend<'a>, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>,
    panel: &Panel,
    xs: f64,
    y_label: &dyn Fn(&f64) -> String,
    keep: &dyn Fn(&(f64, f64)) -> bool,
) -> std::result::Result<(), String>
where
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(&panel.x)
        .y_desc(&panel.y)
        .x_label_formatter(&|v| label(*v, xs))
        .y_label_formatter(y_label)
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, s) in panel.series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(keep).collect();
        match s.style {
            Style::Line => chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(&s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))),
            Style::Dots => chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 2, color.filled())))
                .map_err(|e| e.to_string())?
                .label(&s.name)
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled())),
        };
    }
    if panel.series.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Reads a CSV file of numbers with a header row (non-numeric fields read as NaN). A row with another
/// number of fields than the header (a history cut mid-line, a ragged row) is skipped, and how many were
/// is said on stderr in one line.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let text = crate::io::read_regular_text(path)?;
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap_or("").split(',').map(str::to_string).collect();
    let mut skipped = 0usize;
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .filter_map(|l| {
            let row: Vec<f64> = l.split(',').map(|v| v.trim().parse().unwrap_or(f64::NAN)).collect();
            if row.len() == head.len() {
                Some(row)
            } else {
                skipped += 1;
                None
            }
        })
        .collect();
    if skipped > 0 {
        eprintln!(
            "granite: note: {}: {skipped} row(s) skipped (not {} fields: cut or ragged)",
            path.display(),
            head.len()
        );
    }
    Ok((head, rows))
}

/// Units of the columns granite writes, for axis labels.
fn unit(column: &str) -> &'static str {
    match column {
        "time" | "t_flow" | "thermal_time" => "s",
        "s" | "r" | "width" => "m",
        "pressure" | "sigma_r" | "sigma_theta" | "sigma_z" => "Pa",
        "temperature" | "T" => "K",
        _ => "",
    }
}

fn axis(column: &str) -> String {
    match unit(column) {
        "" => column.to_string(),
        u => format!("{column} ({u})"),
    }
}

/// Field `k` of a row, NaN when the row has no such field.
fn cell(row: &[f64], k: usize) -> f64 {
    row.get(k).copied().unwrap_or(f64::NAN)
}

/// What the run's scenario says about its history columns: each column's axis label with its unit, which
/// ones are ratios (drawn on a logarithmic axis), and the x axis of the history figures — the thermal
/// time (a column of `quantity = "thermal_time"`) in a run with thermal stages, else the mechanical time.
struct Columns<'s> {
    scenario: Option<&'s crate::scenario::Scenario>,
}

impl Columns<'_> {
    fn quantity(&self, column: &str) -> Option<crate::scenario::Quantity> {
        self.scenario?.history.iter().find(|h| h.name == column).map(|h| h.quantity)
    }
    fn label(&self, column: &str) -> String {
        match self.quantity(column).map(|q| q.unit()) {
            Some("") => column.to_string(),
            Some(u) => format!("{column} ({u})"),
            None => axis(column),
        }
    }
    fn log(&self, column: &str) -> bool {
        matches!(
            self.quantity(column),
            Some(crate::scenario::Quantity::UnbalancedRatio | crate::scenario::Quantity::UnbalancedForce)
        )
    }
    /// The default x column of the history figures and its label; a note when a thermal run has no
    /// thermal-time column to use.
    fn x_axis(&self) -> (String, String, Option<String>) {
        let Some(sc) = self.scenario else { return ("time".into(), axis("time"), None) };
        if !sc.stages.iter().any(|s| s.kind.rules().conducts) {
            return ("time".into(), axis("time"), None);
        }
        match sc.history.iter().find(|h| h.quantity == crate::scenario::Quantity::ThermalTime) {
            Some(h) => (h.name.clone(), format!("thermal time, {} (s)", h.name), None),
            None => (
                "time".into(),
                "mechanical time (s)".into(),
                Some(
                    "the run has thermal stages but no history column of quantity = \"thermal_time\": the figures \
                     are drawn against the mechanical time (add one for the thermal clock)"
                        .into(),
                ),
            ),
        }
    }
}

/// The figures of a run directory: one per history column against time (`history-<column>.png`;
/// the thermal time in a run with thermal stages that records it, ratios on a logarithmic axis, each
/// axis with its unit from the run's `scenario` when given), `profile.png` and `fracture.png` when those
/// files exist.
pub fn run_figures(dir: &Path, scenario: Option<&crate::scenario::Scenario>) -> Result<Vec<Figure>> {
    let mut figs = Vec::new();
    let (head, rows) = read_csv(&dir.join("history.csv"))?;
    let cols = Columns { scenario };
    let (x_name, x_label, note) = cols.x_axis();
    if let Some(n) = note {
        eprintln!("granite plot: note: {n}");
    }
    let time = head.iter().position(|h| *h == x_name).unwrap_or(1);
    for (k, name) in head.iter().enumerate() {
        if ["step", "time", "stage"].contains(&name.as_str()) || k == time {
            continue;
        }
        let pts = rows.iter().map(|r| (cell(r, time), cell(r, k))).collect();
        figs.push(Figure {
            file: format!("history-{name}.png"),
            panels: vec![Panel {
                title: name.clone(),
                log_y: cols.log(name),
                x: x_label.clone(),
                y: cols.label(name),
                series: vec![Series::line(name.clone(), pts)],
            }],
        });
    }
    for (file, x) in [("profile.csv", "r"), ("fracture.csv", "s")] {
        let path = dir.join(file);
        if !path.exists() {
            continue;
        }
        let (head, rows) = read_csv(&path)?;
        let panels = head
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, name)| Panel {
                log_y: false,
                title: name.clone(),
                x: axis(x),
                y: axis(name),
                series: vec![Series::dots(name.clone(), rows.iter().map(|r| (cell(r, 0), cell(r, k))).collect(), 5000)],
            })
            .collect();
        figs.push(Figure { file: file.replace(".csv", ".png"), panels });
    }
    Ok(figs)
}

/// One history column against another (`granite plot DIR --x COL --y COL`: stress against strain, a
/// reaction against a displacement), as `xy-<y>-vs-<x>.png`; `step` and `time` are columns too. An unknown
/// column is an input error that lists the columns there are.
pub fn xy_figure(dir: &Path, scenario: Option<&crate::scenario::Scenario>, x: &str, y: &str) -> Result<Figure> {
    let path = dir.join("history.csv");
    let (head, rows) = read_csv(&path)?;
    let find = |c: &str, flag: &str| {
        head.iter().position(|h| h == c && h != "stage").ok_or_else(|| Error::Input {
            location: format!("--{flag} {c}"),
            message: format!(
                "{} has no column '{c}' (its columns: {})",
                path.display(),
                head.iter().filter(|h| *h != "stage").cloned().collect::<Vec<_>>().join(", ")
            ),
        })
    };
    let (kx, ky) = (find(x, "x")?, find(y, "y")?);
    let cols = Columns { scenario };
    let pts = rows.iter().map(|r| (cell(r, kx), cell(r, ky))).collect();
    let clean = |c: &str| {
        c.chars().map(|ch| if ch.is_ascii_alphanumeric() || ch == '_' { ch } else { '-' }).collect::<String>()
    };
    Ok(Figure {
        file: format!("xy-{}-vs-{}.png", clean(y), clean(x)),
        panels: vec![Panel {
            title: format!("{y} against {x}"),
            log_y: cols.log(y),
            x: cols.label(x),
            y: cols.label(y),
            series: vec![Series::line(y.to_string(), pts)],
        }],
    })
}
