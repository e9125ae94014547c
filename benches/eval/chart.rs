//! The evaluation's charts (plotters), each drawn once per backend — SVG for the report, PNG
//! for viewers without SVG: error against time on log–log axes with one series per method, the
//! Pareto front and the defaults marked; and temporal error per frame.

use std::path::Path;

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

/// One series: a method's points (seconds, error) in ladder order, drawn as a line when
/// `joined`, with per-point labels shown for the highlighted ones.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub joined: bool,
    pub colour: RGBColor,
}

/// What one chart shows.
pub struct ErrorTimeChart<'a> {
    pub title: String,
    pub y_label: String,
    pub series: &'a [Series],
    /// Points on the Pareto front (drawn ringed).
    pub front: Vec<(f64, f64)>,
    /// The defaults (drawn as a large star-like mark with a label).
    pub highlight: Option<((f64, f64), String)>,
    /// Vertical markers (seconds, label), e.g. the `reference` method's time.
    pub markers: Vec<(f64, String)>,
}

pub const COLOURS: [RGBColor; 7] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
];

/// Registers a TrueType font for the labels (ab_glyph needs one; any sans face will do).
pub fn register_font() -> bool {
    for p in [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    ] {
        if let Ok(bytes) = std::fs::read(p) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
    }
    false
}

/// Writes `STEM.svg` and `STEM.png`.
pub fn error_time(stem: &Path, chart: &ErrorTimeChart<'_>) {
    let svg = stem.with_extension("svg");
    draw_error_time(SVGBackend::new(&svg, (960, 640)).into_drawing_area(), chart);
    let png = stem.with_extension("png");
    draw_error_time(BitMapBackend::new(&png, (960, 640)).into_drawing_area(), chart);
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| *v > 0.0 && v.is_finite()).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil()))
}

fn draw_error_time<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, c: &ErrorTimeChart<'_>) {
    root.fill(&WHITE).unwrap();
    let all = || c.series.iter().flat_map(|s| s.points.iter().copied());
    let xs = bounds(all().map(|p| p.0).chain(c.markers.iter().map(|m| m.0)));
    let ys = bounds(all().map(|p| p.1));
    let mut chart = ChartBuilder::on(&root)
        .caption(&c.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d((xs.0..xs.1).log_scale(), (ys.0..ys.1).log_scale())
        .unwrap();
    chart
        .configure_mesh()
        .x_desc("seconds per frame (2 threads)")
        .y_desc(&c.y_label)
        .y_label_formatter(&|v| format!("{}%", trim(100.0 * v)))
        .x_label_formatter(&|v| trim(*v))
        .label_style(("sans-serif", 14))
        .draw()
        .unwrap();
    for (t, label) in &c.markers {
        chart
            .draw_series(LineSeries::new([(*t, ys.0), (*t, ys.1)], BLACK.mix(0.4).stroke_width(1)))
            .unwrap()
            .label(label.clone())
            .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.mix(0.4)));
    }
    for s in c.series {
        let colour = s.colour;
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| p.0 > 0.0 && p.1 > 0.0).collect();
        let anno = if s.joined {
            chart.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2))).unwrap()
        } else {
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, colour.filled()))).unwrap()
        };
        anno.label(s.name.clone()).legend(move |(x, y)| Circle::new((x + 9, y), 4, colour.filled()));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled()))).unwrap();
    }
    chart.draw_series(c.front.iter().map(|&p| Circle::new(p, 8, BLACK.stroke_width(1)))).unwrap();
    if let Some((p, label)) = &c.highlight {
        chart.draw_series([Cross::new(*p, 9, BLACK.stroke_width(3))]).unwrap();
        chart
            .draw_series([Text::new(label.clone(), (p.0 * 1.15, p.1 * 1.15), ("sans-serif", 15).into_font())])
            .unwrap();
    }
    legend(&mut chart);
    root.present().unwrap();
}

/// Temporal error per frame, one line per method: `STEM.svg` and `STEM.png`.
pub fn per_frame(stem: &Path, title: &str, y_label: &str, series: &[Series]) {
    let svg = stem.with_extension("svg");
    draw_per_frame(SVGBackend::new(&svg, (960, 480)).into_drawing_area(), title, y_label, series);
    let png = stem.with_extension("png");
    draw_per_frame(BitMapBackend::new(&png, (960, 480)).into_drawing_area(), title, y_label, series);
}

fn draw_per_frame<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, title: &str, y_label: &str, series: &[Series]) {
    root.fill(&WHITE).unwrap();
    let all = || series.iter().flat_map(|s| s.points.iter().copied());
    let (x0, x1) = all().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let ys = bounds(all().map(|p| p.1));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, (ys.0..ys.1).log_scale())
        .unwrap();
    chart
        .configure_mesh()
        .x_desc("frame f (error of the change f → f + 1)")
        .y_desc(y_label)
        .y_label_formatter(&|v| format!("{}%", trim(100.0 * v)))
        .label_style(("sans-serif", 14))
        .draw()
        .unwrap();
    for s in series {
        let colour = s.colour;
        chart
            .draw_series(LineSeries::new(s.points.iter().copied().filter(|p| p.1 > 0.0), colour.stroke_width(2)))
            .unwrap()
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
    }
    legend(&mut chart);
    root.present().unwrap();
}

/// The series' legend, top right.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(chart: &mut ChartContext<'a, DB, CT>) {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .unwrap();
}

/// A tick label without trailing zeros.
fn trim(v: f64) -> String {
    let s = if v >= 10.0 {
        format!("{v:.0}")
    } else if v >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    };
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    s
}
