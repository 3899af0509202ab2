//! Drawing with plotters: the trace panels and the distribution figure, SVG or PNG.

use super::{Marker, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::Once;

/// The output format, from the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics.
    Svg,
    /// A PNG bitmap.
    Png,
}

impl Format {
    /// The format of `path` by its extension (any case).
    pub fn of(path: &Path) -> Result<Format, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            _ => Err(PlotError::Format {
                file: path.to_path_buf(),
            }),
        }
    }
}

/// The font family the figures use; registered once with the embedded DejaVu Sans.
const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font always parses; if it did not, text would be left out, not panic.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// One panel of a trace plot: a title and named series sampled at the trace's times.
#[derive(Clone, Debug)]
pub struct TracePanel<'a> {
    /// The title.
    pub title: &'a str,
    /// Named series, each as long as the time column (NaN where there is no value).
    pub series: Vec<(&'a str, &'a [f64])>,
}

/// A weighted sample to draw in the distribution figure.
#[derive(Clone, Copy, Debug)]
pub struct Distribution<'a> {
    /// Its legend label.
    pub label: &'a str,
    /// The sample.
    pub sample: &'a tasl::metrics::WeightedSample,
}

/// Pixels per panel row and the figure width.
const PANEL_HEIGHT: u32 = 210;
const WIDTH: u32 = 1100;
/// Points kept per series: a min and a max per horizontal pixel (more would not show).
const BUCKETS: usize = 1000;

/// Draws `panels` against `time`, one above the other, with `markers` as vertical lines, to
/// `out` (SVG or PNG by its extension).
pub fn render_trace(
    out: &Path,
    title: &str,
    time: &[f64],
    panels: &[TracePanel],
    markers: &[Marker],
) -> Result<(), PlotError> {
    let format = Format::of(out)?;
    register_font();
    let size = (WIDTH, 40 + PANEL_HEIGHT * panels.len().max(1) as u32);
    match format {
        Format::Svg => draw_trace(
            SVGBackend::new(out, size).into_drawing_area(),
            title,
            time,
            panels,
            markers,
        )
        .map_err(draw_error(out)),
        Format::Png => draw_trace(
            BitMapBackend::new(out, size).into_drawing_area(),
            title,
            time,
            panels,
            markers,
        )
        .map_err(draw_error(out)),
    }
}

/// Draws the weighted ECDFs (left) and histograms (right, `bins` bins) of `samples` to `out`.
pub fn render_distributions(
    out: &Path,
    title: &str,
    x_label: &str,
    samples: &[Distribution],
    bins: usize,
) -> Result<(), PlotError> {
    let format = Format::of(out)?;
    register_font();
    let size = (WIDTH, 460);
    match format {
        Format::Svg => draw_distributions(
            SVGBackend::new(out, size).into_drawing_area(),
            title,
            x_label,
            samples,
            bins,
        )
        .map_err(draw_error(out)),
        Format::Png => draw_distributions(
            BitMapBackend::new(out, size).into_drawing_area(),
            title,
            x_label,
            samples,
            bins,
        )
        .map_err(draw_error(out)),
    }
}

/// The series colours: matplotlib's `tab10`, readable on white and told apart in print.
const TAB10: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

fn series_color(i: usize) -> RGBAColor {
    let (r, g, b) = TAB10[i % TAB10.len()];
    RGBColor(r, g, b).to_rgba()
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |r, v| match r {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// `(lo, hi)` widened by 5 % each side, and to a nonzero span.
fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let span = hi - lo;
    if span > 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        (lo - 0.05 * span, hi + 0.05 * span)
    } else {
        let d = (0.1 * lo.abs()).max(1e-3);
        (lo - d, hi + d)
    }
}

/// A horizontal bucket being filled: its index, and its min and max points.
type Bucket = (i64, (f64, f64), (f64, f64));

/// The finite runs of `(time, value)`, each thinned to at most a min and a max per bucket
/// (in time order), so that spikes survive.
fn segments(time: &[f64], values: &[f64], t_range: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let width = (t_range.1 - t_range.0).max(1e-300) / BUCKETS as f64;
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut bucket: Option<Bucket> = None;
    let flush = |bucket: &mut Option<Bucket>, current: &mut Vec<(f64, f64)>| {
        if let Some((_, lo, hi)) = bucket.take() {
            let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
            current.push(a);
            if b != a {
                current.push(b);
            }
        }
    };
    for (&t, &v) in time.iter().zip(values) {
        if !(t.is_finite() && v.is_finite()) {
            flush(&mut bucket, &mut current);
            if !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
            continue;
        }
        let k = ((t - t_range.0) / width).floor() as i64;
        match &mut bucket {
            Some((b, lo, hi)) if *b == k => {
                if v < lo.1 {
                    *lo = (t, v);
                }
                if v > hi.1 {
                    *hi = (t, v);
                }
            }
            _ => {
                flush(&mut bucket, &mut current);
                bucket = Some((k, (t, v), (t, v)));
            }
        }
    }
    flush(&mut bucket, &mut current);
    if !current.is_empty() {
        out.push(current);
    }
    out
}

fn draw_trace<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    time: &[f64],
    panels: &[TracePanel],
    markers: &[Marker],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let area = root.titled(title, (FONT, 18))?;
    let t_range = padded(finite_range(time.iter().copied()).unwrap_or((0.0, 1.0)));
    let rows = area.split_evenly((panels.len().max(1), 1));
    for (k, (area, panel)) in rows.iter().zip(panels).enumerate() {
        let last = k + 1 == panels.len();
        let y = finite_range(panel.series.iter().flat_map(|(_, v)| v.iter().copied()));
        let (lo, hi) = padded(y.unwrap_or((0.0, 1.0)));
        let mut chart = ChartBuilder::on(area)
            .margin(6)
            .caption(panel.title, (FONT, 14))
            .x_label_area_size(if last { 34 } else { 18 })
            .y_label_area_size(70)
            .build_cartesian_2d(t_range.0..t_range.1, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc(if last { "time (s)" } else { "" })
            .label_style((FONT, 11))
            .light_line_style(RGBColor(245, 245, 245))
            .draw()?;
        for (j, m) in markers.iter().enumerate() {
            let color = if m.phase {
                RGBColor(0, 130, 60)
            } else {
                RGBColor(200, 30, 30)
            };
            chart.draw_series(DashedLineSeries::new(
                vec![(m.time, lo), (m.time, hi)],
                4,
                3,
                color.stroke_width(1),
            ))?;
            if k == 0 {
                chart.draw_series(std::iter::once(Text::new(
                    m.label.clone(),
                    // Staggered, so that labels of simultaneous markers do not overlap.
                    (m.time, hi - (j % 4) as f64 * 0.12 * (hi - lo)),
                    // Labels right of the middle end at their line, so they stay inside.
                    (FONT, 11).into_font().color(&color).pos(Pos::new(
                        if m.time > 0.5 * (t_range.0 + t_range.1) {
                            HPos::Right
                        } else {
                            HPos::Left
                        },
                        VPos::Top,
                    )),
                )))?;
            }
        }
        for (i, (name, values)) in panel.series.iter().enumerate() {
            let color = series_color(i);
            let mut first = true;
            for seg in segments(time, values, t_range) {
                let anno = chart.draw_series(LineSeries::new(seg, color.stroke_width(1)))?;
                if first {
                    anno.label(*name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                    });
                    first = false;
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 11))
            .background_style(WHITE.mix(0.8))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;
    }
    root.present()
}

fn draw_distributions<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    samples: &[Distribution],
    bins: usize,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let area = root.titled(title, (FONT, 18))?;
    let (left, right) = area.split_horizontally(WIDTH / 2);
    let x = padded(
        finite_range(
            samples
                .iter()
                .flat_map(|s| s.sample.values().iter().copied()),
        )
        .unwrap_or((0.0, 1.0)),
    );
    let mut ecdf_chart = ChartBuilder::on(&left)
        .margin(10)
        .caption("weighted ECDF", (FONT, 14))
        .x_label_area_size(36)
        .y_label_area_size(50)
        .build_cartesian_2d(x.0..x.1, 0.0..1.02)?;
    ecdf_chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("cumulative weight")
        .label_style((FONT, 11))
        .light_line_style(RGBColor(245, 245, 245))
        .draw()?;
    for (i, d) in samples.iter().enumerate() {
        let color = series_color(i);
        let mut points = vec![(x.0, 0.0)];
        let mut level = 0.0;
        for (v, f) in tasl::metrics::ecdf(d.sample) {
            points.push((v, level));
            points.push((v, f));
            level = f;
        }
        points.push((x.1, level));
        ecdf_chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))?
            .label(d.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
    }
    ecdf_chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FONT, 11))
        .background_style(WHITE.mix(0.8))
        .border_style(RGBColor(180, 180, 180))
        .draw()?;

    let refs: Vec<&tasl::metrics::WeightedSample> = samples.iter().map(|d| d.sample).collect();
    let hist = tasl::metrics::histogram(&refs, bins);
    let top = hist
        .mass
        .iter()
        .flatten()
        .copied()
        .fold(0.0, f64::max)
        .max(1e-9);
    let (h0, h1) = (hist.edges[0], *hist.edges.last().expect("bins + 1 edges"));
    let mut hist_chart = ChartBuilder::on(&right)
        .margin(10)
        .caption("weighted histogram", (FONT, 14))
        .x_label_area_size(36)
        .y_label_area_size(50)
        .build_cartesian_2d(h0..h1, 0.0..top * 1.08)?;
    hist_chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("weight per bin")
        .label_style((FONT, 11))
        .light_line_style(RGBColor(245, 245, 245))
        .draw()?;
    for (i, (d, mass)) in samples.iter().zip(&hist.mass).enumerate() {
        let color = series_color(i);
        let bars = mass.iter().enumerate().map(|(k, m)| {
            Rectangle::new(
                [(hist.edges[k], 0.0), (hist.edges[k + 1], *m)],
                color.mix(0.35).filled(),
            )
        });
        hist_chart
            .draw_series(bars)?
            .label(d.label)
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.mix(0.35).filled())
            });
    }
    hist_chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 11))
        .background_style(WHITE.mix(0.8))
        .border_style(RGBColor(180, 180, 180))
        .draw()?;
    root.present()
}

/// Maps a drawing error to a [`PlotError`] naming the output.
fn draw_error<E: std::error::Error + Send + Sync>(
    file: &Path,
) -> impl Fn(DrawingAreaErrorKind<E>) -> PlotError + '_ {
    move |e| PlotError::Draw {
        file: file.to_path_buf(),
        message: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_break_at_gaps_and_keep_spikes() {
        let t: Vec<f64> = (0..10_000).map(|k| k as f64 * 1e-3).collect();
        let mut v = vec![0.0; t.len()];
        v[5000] = 7.0;
        v[8000] = f64::NAN;
        let segs = segments(&t, &v, (0.0, 10.0));
        assert_eq!(segs.len(), 2);
        assert!(segs.iter().map(Vec::len).sum::<usize>() <= 2 * BUCKETS + 2);
        assert!(segs[0].iter().any(|p| p.1 == 7.0));
    }

    #[test]
    fn formats_by_extension() {
        assert_eq!(Format::of(Path::new("a.SVG")).unwrap(), Format::Svg);
        assert_eq!(Format::of(Path::new("a.png")).unwrap(), Format::Png);
        assert!(Format::of(Path::new("a.pdf")).is_err());
        assert!(Format::of(Path::new("a")).is_err());
    }
}
