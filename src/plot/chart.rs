//! One small description of a figure — panels of lines or bars, shaded bands, labelled axes —
//! and its drawing with plotters onto any backend. The plot kinds build a [`Figure`]; this file
//! is the only one that talks to plotters.

use plotters::coord::Shift;
use plotters::element::{EmptyElement, PathElement, Rectangle, Text};
use plotters::prelude::*;
use plotters::series::{DashedLineSeries, LineSeries};
use plotters::style::{RGBColor, ShapeStyle};

/// A colour, 8 bits per channel.
pub type Rgb = (u8, u8, u8);

/// A palette that stays apart in print and for the common colour-vision deficiencies.
pub const BLUE: Rgb = (31, 119, 180);
/// Orange, of the same palette.
pub const ORANGE: Rgb = (230, 120, 10);
/// Green, of the same palette.
pub const GREEN: Rgb = (44, 160, 44);
/// Red, of the same palette.
pub const RED: Rgb = (214, 39, 40);
/// Purple, of the same palette.
pub const PURPLE: Rgb = (148, 103, 189);
/// Grey, of the same palette: references and shaded windows.
pub const GREY: Rgb = (110, 110, 110);

/// The embedded font's family name: SVG text names it too, so that a browser with DejaVu Sans shows the
/// text with the metrics it was laid out with.
pub const FONT: &str = "DejaVu Sans";

/// A polyline. Non-finite points break it (a gap, not a line to infinity).
#[derive(Debug, Clone)]
pub struct Line {
    /// The legend entry.
    pub name: String,
    /// The line's colour.
    pub color: Rgb,
    /// (x, y) in the axes' units, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed, its legend sample too.
    pub dashed: bool,
}

impl Line {
    /// A solid line.
    pub fn new(name: impl Into<String>, color: Rgb, points: Vec<(f64, f64)>) -> Self {
        Line {
            name: name.into(),
            color,
            points,
            dashed: false,
        }
    }

    /// The same line, dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// A shaded interval along one axis, with its legend entry.
#[derive(Debug, Clone)]
pub struct Band {
    /// Where the band starts, in the axis' units.
    pub from: f64,
    /// Where the band ends, in the axis' units.
    pub to: f64,
    /// The legend entry.
    pub label: String,
    /// The fill colour, drawn translucent.
    pub color: Rgb,
}

/// Grouped bars: one group of bars per category, one bar per series. A `None` value is drawn
/// as the word "null" on the zero line, so that a missing figure is not mistaken for zero.
#[derive(Debug, Clone)]
pub struct Bars {
    /// The groups' labels along x.
    pub categories: Vec<String>,
    /// Each series' legend entry, colour and value per category.
    pub series: Vec<(String, Rgb, Vec<Option<f64>>)>,
}

/// Strips of points over categories: for each category, each series' values as dots side by
/// side (a strip per series), with a short bar at their mean: the spread of repeats at a glance.
#[derive(Debug, Clone)]
pub struct Strips {
    /// The categories' labels along x.
    pub categories: Vec<String>,
    /// Each series' legend entry, colour and values per category.
    pub series: Vec<(String, Rgb, Vec<Vec<f64>>)>,
}

/// What a panel draws.
#[derive(Debug, Clone)]
pub enum Content {
    /// Lines over a continuous x axis.
    Lines(Vec<Line>),
    /// Grouped bars over categories.
    Bars(Bars),
    /// Strips of points over categories.
    Strips(Strips),
}

/// One chart of a figure: a title, labelled axes, shaded bands, lines or bars, and a legend.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The title above the chart.
    pub title: String,
    /// The x axis' label, unit included (`time since brake onset (s)`).
    pub x_label: String,
    /// The y axis' label, unit included (`speed (km/h)`).
    pub y_label: String,
    /// The axis ranges; the data's extent when `None`.
    pub x_range: Option<(f64, f64)>,
    /// The y range; the data's extent, padded, when `None`.
    pub y_range: Option<(f64, f64)>,
    /// Shaded intervals of x (e.g. the 40→20 km/h window) and of y (e.g. the 10–20 % slip band).
    pub x_bands: Vec<Band>,
    /// Shaded intervals of y.
    pub y_bands: Vec<Band>,
    /// The lines or bars drawn.
    pub content: Content,
    /// Where the legend goes: a corner the data leaves free.
    pub legend: Legend,
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legend {
    /// The upper right corner.
    #[default]
    UpperRight,
    /// Halfway down the left side.
    MiddleLeft,
}

impl Panel {
    /// A panel of lines without bands, its ranges the data's extent, its legend at the upper right.
    pub fn lines(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        lines: Vec<Line>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_range: None,
            y_range: None,
            x_bands: Vec::new(),
            y_bands: Vec::new(),
            content: Content::Lines(lines),
            legend: Legend::default(),
        }
    }
}

/// Give every panel of `panels` the same x range, the union of theirs, so that panels side by
/// side can be read against each other.
pub fn share_x(panels: &mut [Panel]) {
    let xs = panels.iter().flat_map(|p| match &p.content {
        Content::Lines(lines) => lines
            .iter()
            .flat_map(|l| l.points.iter().map(|q| q.0))
            .collect::<Vec<_>>(),
        Content::Bars(_) | Content::Strips(_) => Vec::new(),
    });
    let range = extent(xs, 0.0);
    for p in panels {
        p.x_range = Some(range);
    }
}

/// A tick label: as few decimals as the value needs (20, 2.5, 0.25), without the float noise
/// of the tick arithmetic.
fn tick(value: &f64) -> String {
    let text = format!("{value:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}

/// Panels on a grid, `columns` wide, under one title.
#[derive(Debug, Clone)]
pub struct Figure {
    /// The title above all panels.
    pub title: String,
    /// Panels per row (0 is taken as 1).
    pub columns: usize,
    /// Pixels of one panel.
    pub panel_size: (u32, u32),
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

const TITLE_HEIGHT: u32 = 40;

impl Figure {
    /// Width and height in pixels: the grid of panels and the title above it.
    pub fn size(&self) -> (u32, u32) {
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        (
            self.panel_size.0 * columns as u32,
            self.panel_size.1 * rows as u32 + TITLE_HEIGHT,
        )
    }
}

type DrawResult<E> = Result<(), DrawingAreaErrorKind<E>>;

/// Draw `figure` onto `root`, an area of [`Figure::size`]: the title, then each panel in its cell
/// of the grid.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
) -> DrawResult<DB::ErrorType> {
    root.fill(&WHITE)?;
    let (title_area, body) = root.split_vertically(TITLE_HEIGHT);
    title_area.draw(&Text::new(
        figure.title.clone(),
        (12, 10),
        (FONT, 20).into_font().color(&BLACK),
    ))?;
    let columns = figure.columns.max(1);
    let rows = figure.panels.len().div_ceil(columns).max(1);
    for (panel, area) in figure.panels.iter().zip(body.split_evenly((rows, columns))) {
        match &panel.content {
            Content::Lines(lines) => draw_lines(&area, panel, lines)?,
            Content::Bars(bars) => draw_bars(&area, panel, bars)?,
            Content::Strips(strips) => draw_strips(&area, panel, strips)?,
        }
    }
    Ok(())
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// The extent of the finite values, widened by `pad` of its span on both sides (and to a unit
/// span when all values are equal).
fn extent(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 0.5, hi + 0.5);
    }
    let span = hi - lo;
    (lo - pad * span, hi + pad * span)
}

/// Runs of finite points: a line is drawn as one series per run.
fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            runs.last_mut().expect("one run at least").push((x, y));
        } else if !runs.last().expect("one run at least").is_empty() {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

type Coords =
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>;

fn style_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Coords>,
    panel: &Panel,
    categories: Option<&[String]>,
) -> DrawResult<DB::ErrorType> {
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(242, 242, 242))
        .bold_line_style(RGBColor(215, 215, 215))
        .max_light_lines(2)
        .y_label_formatter(&tick);
    let formatter;
    if let Some(names) = categories {
        formatter = move |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        mesh.disable_x_mesh()
            .x_labels(names.len() + 1)
            .x_label_formatter(&formatter);
        mesh.draw()
    } else {
        mesh.x_label_formatter(&tick).draw()
    }
}

fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Coords>,
    at: Legend,
) -> DrawResult<DB::ErrorType> {
    let position = match at {
        Legend::UpperRight => SeriesLabelPosition::UpperRight,
        Legend::MiddleLeft => SeriesLabelPosition::MiddleLeft,
    };
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font((FONT, 12))
        .draw()
}

fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    lines: &[Line],
) -> DrawResult<DB::ErrorType> {
    let (x0, x1) = panel
        .x_range
        .unwrap_or_else(|| extent(lines.iter().flat_map(|l| l.points.iter().map(|p| p.0)), 0.0));
    let (y0, y1) = panel.y_range.unwrap_or_else(|| {
        extent(
            lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)),
            0.05,
        )
    });
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title.as_str(), (FONT, 15))
        .margin(10)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    style_mesh(&mut chart, panel, None)?;
    // x bands span the plot's height, y bands its width.
    let x_bands = panel.x_bands.iter().map(|b| {
        (
            b,
            0.13,
            [(b.from.clamp(x0, x1), y0), (b.to.clamp(x0, x1), y1)],
        )
    });
    let y_bands = panel.y_bands.iter().map(|b| {
        (
            b,
            0.18,
            [(x0, b.from.clamp(y0, y1)), (x1, b.to.clamp(y0, y1))],
        )
    });
    for (band, alpha, corners) in x_bands.chain(y_bands) {
        let fill = rgb(band.color).mix(alpha).filled();
        chart
            .draw_series(std::iter::once(Rectangle::new(corners, fill)))?
            .label(band.label.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], fill));
    }
    for line in lines {
        let style = ShapeStyle::from(&rgb(line.color)).stroke_width(2);
        for (k, run) in finite_runs(&line.points).into_iter().enumerate() {
            let annotation = if line.dashed {
                chart.draw_series(DashedLineSeries::new(run, 7, 5, style))?
            } else {
                chart.draw_series(LineSeries::new(run, style))?
            };
            if k == 0 {
                // A dashed line's legend sample is dashed too.
                let gap = if line.dashed { 5 } else { 0 };
                annotation.label(line.name.as_str()).legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (7, 0)], style)
                        + PathElement::new(vec![(7 + gap, 0), (18, 0)], style)
                });
            }
        }
    }
    legend(&mut chart, panel.legend)
}

/// A chart over categories (at x = 0, 1, ...), its y range the panel's or that of `values`, padded.
fn category_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    panel: &Panel,
    categories: &[String],
    values: impl Iterator<Item = f64>,
) -> Result<ChartContext<'a, DB, Coords>, DrawingAreaErrorKind<DB::ErrorType>> {
    let n = categories.len().max(1) as f64;
    let (y0, y1) = panel.y_range.unwrap_or_else(|| extent(values, 0.12));
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title.as_str(), (FONT, 15))
        .margin(10)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(-0.5..(n - 0.5), y0..y1)?;
    style_mesh(&mut chart, panel, Some(categories))?;
    Ok(chart)
}

fn draw_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    bars: &Bars,
) -> DrawResult<DB::ErrorType> {
    let n = bars.categories.len().max(1) as f64;
    let values = bars
        .series
        .iter()
        .flat_map(|s| s.2.iter().flatten().copied())
        .chain([0.0]);
    let mut chart = category_chart(area, panel, &bars.categories, values)?;
    let group_width = 0.8;
    let width = group_width / bars.series.len().max(1) as f64;
    for (k, (name, color, values)) in bars.series.iter().enumerate() {
        let fill = rgb(*color).filled();
        let left = |i: usize| i as f64 - group_width / 2.0 + k as f64 * width;
        let rects: Vec<_> = values
            .iter()
            .enumerate()
            .filter_map(|(i, v)| {
                v.map(|v| Rectangle::new([(left(i), 0.0), (left(i) + width * 0.92, v)], fill))
            })
            .collect();
        chart
            .draw_series(rects)?
            .label(name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], fill));
        let nulls: Vec<_> = values
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_none())
            .map(|(i, _)| {
                Text::new(
                    "null",
                    (left(i), 0.0),
                    (FONT, 11).into_font().color(&rgb(GREY)),
                )
            })
            .collect();
        chart.draw_series(nulls)?;
    }
    chart.draw_series(LineSeries::new([(-0.5, 0.0), (n - 0.5, 0.0)], &BLACK))?;
    legend(&mut chart, panel.legend)
}

fn draw_strips<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    strips: &Strips,
) -> DrawResult<DB::ErrorType> {
    let values = strips
        .series
        .iter()
        .flat_map(|s| s.2.iter().flatten().copied());
    let mut chart = category_chart(area, panel, &strips.categories, values)?;
    let group_width = 0.7;
    let width = group_width / strips.series.len().max(1) as f64;
    for (k, (name, color, per_category)) in strips.series.iter().enumerate() {
        let style = rgb(*color).filled();
        let centre = |i: usize| i as f64 - group_width / 2.0 + (k as f64 + 0.5) * width;
        // The dots of a strip spread a little across it, in their order, so that equal values stay apart.
        let dots: Vec<_> = per_category
            .iter()
            .enumerate()
            .flat_map(|(i, values)| {
                let count = values.len().max(1) as f64;
                values
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .map(move |(j, &v)| {
                        let spread = if count > 1.0 {
                            (j as f64 / (count - 1.0) - 0.5) * 0.5 * width
                        } else {
                            0.0
                        };
                        Circle::new((centre(i) + spread, v), 4, style)
                    })
            })
            .collect();
        chart
            .draw_series(dots)?
            .label(name.as_str())
            .legend(move |(x, y)| Circle::new((x + 9, y), 4, style));
        for (i, values) in per_category.iter().enumerate() {
            let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
            if finite.is_empty() {
                continue;
            }
            let mean = finite.iter().sum::<f64>() / finite.len() as f64;
            let bar = ShapeStyle::from(&rgb(*color)).stroke_width(2);
            chart.draw_series(LineSeries::new(
                [
                    (centre(i) - 0.4 * width, mean),
                    (centre(i) + 0.4 * width, mean),
                ],
                bar,
            ))?;
        }
    }
    legend(&mut chart, panel.legend)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_points_split_a_line() {
        let runs = finite_runs(&[
            (0.0, 1.0),
            (1.0, f64::NAN),
            (2.0, 2.0),
            (3.0, 3.0),
            (4.0, f64::INFINITY),
        ]);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }

    #[test]
    fn tick_labels_carry_only_the_decimals_they_need() {
        assert_eq!(tick(&20.0), "20");
        assert_eq!(tick(&2.5), "2.5");
        assert_eq!(tick(&0.30000000000000004), "0.3");
        assert_eq!(tick(&-0.0), "0");
        assert_eq!(tick(&-1500.0), "-1500");
    }

    #[test]
    fn extent_pads_and_survives_constant_or_empty_data() {
        assert_eq!(extent([0.0, 10.0].into_iter(), 0.1), (-1.0, 11.0));
        assert_eq!(extent([3.0, 3.0].into_iter(), 0.1), (2.5, 3.5));
        assert_eq!(extent([f64::NAN].into_iter(), 0.1), (0.0, 1.0));
    }
}
