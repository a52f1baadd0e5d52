//! SVG plots like the publication's Figs. 9, 10 and 11 (plotters, SVG backend).

use crate::report::series::Sample;
use anyhow::{anyhow, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

const WIDTH: u32 = 1100;
const HEIGHT: u32 = 760;
const FONT: &str = "sans-serif";

/// plotters' errors borrow the backend's type; turn them into one-line messages
/// naming the file.
pub fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow!("cannot draw {}: {e}", path.display())
}

fn range(values: impl Iterator<Item = f64>, pad_frac: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * pad_frac).max(1e-9);
    (lo - pad, hi + pad)
}

fn t_max(series: &[&[Sample]]) -> f64 {
    series
        .iter()
        .flat_map(|s| s.last())
        .map(|s| s.time_s)
        .fold(1.0, f64::max)
}

/// A chart with two `f64` axes on an SVG drawing area.
pub type LineChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A line chart in the house style on `area` (drawn to `path`, for errors):
/// `caption` with its font size, px; each axis its range and description
/// (with the unit), mesh drawn.
///
/// # Errors
/// plotters cannot draw (named by file).
pub fn line_chart<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    path: &Path,
    caption: (&str, u32),
    x: (Range<f64>, &str),
    y: (Range<f64>, &str),
) -> Result<LineChart<'a, 'b>> {
    let e = err(path);
    let mut c = ChartBuilder::on(area)
        .caption(caption.0, (FONT, caption.1))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x.0, y.0)
        .map_err(&e)?;
    c.configure_mesh()
        .x_desc(x.1)
        .y_desc(y.1)
        .label_style((FONT, 15))
        .draw()
        .map_err(&e)?;
    Ok(c)
}

/// The legend of `chart` in the house style, at `position` (plotters'
/// default, middle right, when `None`).
///
/// # Errors
/// plotters cannot draw (named by file).
pub fn legend<'a, 'b: 'a>(
    chart: &mut LineChart<'a, 'b>,
    path: &Path,
    position: Option<SeriesLabelPosition>,
) -> Result<()> {
    let mut labels = chart.configure_series_labels();
    labels
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK);
    if let Some(p) = position {
        labels.position(p);
    }
    labels.draw().map_err(err(path))
}

/// Fig. 9: speed over time of each `(label, run)` (top; the first run in blue,
/// the second in red, further runs in other colours) and the altitude profile
/// of the last run over time (bottom).
pub fn fig9(path: &Path, runs: &[(&str, &[Sample])]) -> Result<()> {
    let e = err(path);
    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (top, bottom) = root.split_vertically(HEIGHT * 55 / 100);
    let all: Vec<&[Sample]> = runs.iter().map(|(_, s)| *s).collect();
    let tmax = t_max(&all);
    let vmax = all
        .iter()
        .flat_map(|s| s.iter())
        .map(|s| s.speed_limit_mps.max(s.speed_mps) * 3.6)
        .fold(10.0, f64::max)
        * 1.08;
    let hybrid: &[Sample] = all.last().copied().unwrap_or(&[]);
    let title = if runs.len() == 2 {
        format!("Fig. 9: velocity, {} vs {}", runs[0].0, runs[1].0)
    } else {
        "Fig. 9: velocity".to_string()
    };

    let mut c = line_chart(
        &top,
        path,
        (&title, 22),
        (0.0..tmax, "time [s]"),
        (0.0..vmax, "speed [km/h]"),
    )?;
    c.draw_series(LineSeries::new(
        hybrid.iter().map(|s| (s.time_s, s.speed_limit_mps * 3.6)),
        BLACK.mix(0.35).stroke_width(1),
    ))
    .map_err(&e)?
    .label("speed limit")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.35)));
    let colours = [BLUE, RED, GREEN, MAGENTA, CYAN];
    for (i, (label, samples)) in runs.iter().enumerate() {
        let colour = colours[i % colours.len()];
        c.draw_series(LineSeries::new(
            samples.iter().map(|s| (s.time_s, s.speed_mps * 3.6)),
            colour.stroke_width(2),
        ))
        .map_err(&e)?
        .label(*label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    legend(&mut c, path, Some(SeriesLabelPosition::UpperRight))?;

    let (amin, amax) = range(hybrid.iter().map(|s| s.altitude_m), 0.08);
    let mut c = line_chart(
        &bottom,
        path,
        (
            "altitude along the journey (last run's position over time)",
            18,
        ),
        (0.0..tmax, "time [s]"),
        (amin..amax, "altitude [m]"),
    )?;
    c.draw_series(LineSeries::new(
        hybrid.iter().map(|s| (s.time_s, s.altitude_m)),
        GREEN.stroke_width(2),
    ))
    .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// Fig. 10: (a) SOC and its target over time; (b) the charge factor ϱ over time.
pub fn fig10(path: &Path, hybrid: &[Sample]) -> Result<()> {
    let e = err(path);
    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (top, bottom) = root.split_vertically(HEIGHT / 2);
    let tmax = t_max(&[hybrid]);
    let (smin, smax) = range(
        hybrid
            .iter()
            .flat_map(|s| [s.soc * 100.0, s.soc_target * 100.0]),
        0.1,
    );
    let mut c = line_chart(
        &top,
        path,
        ("Fig. 10a: SOC and its target", 22),
        (0.0..tmax, "time [s]"),
        (smin..smax, "SOC [%]"),
    )?;
    c.draw_series(LineSeries::new(
        hybrid.iter().map(|s| (s.time_s, s.soc_target * 100.0)),
        BLACK.stroke_width(1),
    ))
    .map_err(&e)?
    .label("SOC target")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    c.draw_series(LineSeries::new(
        hybrid.iter().map(|s| (s.time_s, s.soc * 100.0)),
        RED.stroke_width(2),
    ))
    .map_err(&e)?
    .label("SOC")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    legend(&mut c, path, None)?;

    let (rmin, rmax) = range(hybrid.iter().filter_map(|s| s.charge_factor), 0.1);
    let mut c = line_chart(
        &bottom,
        path,
        ("Fig. 10b: energy-cost-equivalent charge factor ϱ", 22),
        (0.0..tmax, "time [s]"),
        (rmin..rmax, "ϱ [-]"),
    )?;
    c.draw_series(LineSeries::new(
        hybrid
            .iter()
            .filter_map(|s| s.charge_factor.map(|r| (s.time_s, r))),
        BLUE.stroke_width(2),
    ))
    .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// One bar of a bar chart.
#[derive(Clone, Debug)]
pub struct Bar {
    /// Label under the bar.
    pub label: String,
    /// Height, in the chart's unit.
    pub value: f64,
    /// Drawn in the second colour (e.g. the publication's figure).
    pub alternate: bool,
}

fn bar_chart(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    path: &Path,
    caption: &str,
    y_desc: &str,
    bars: &[Bar],
) -> Result<()> {
    let e = err(path);
    let n = bars.len().max(1);
    let (lo, hi) = range(
        bars.iter().map(|b| b.value).chain(std::iter::once(0.0)),
        0.12,
    );
    let lo = lo.min(0.0);
    let mut c = ChartBuilder::on(area)
        .caption(caption, (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((0..n - 1).into_segmented(), lo..hi)
        .map_err(&e)?;
    let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
    let fmt = move |v: &SegmentValue<usize>| match v {
        SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
            labels.get(*i).cloned().unwrap_or_default()
        }
        SegmentValue::Last => String::new(),
    };
    c.configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&fmt)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .draw()
        .map_err(&e)?;
    for (i, b) in bars.iter().enumerate() {
        let colour = if b.alternate {
            BLACK.mix(0.45)
        } else {
            BLUE.mix(0.8)
        };
        c.draw_series(std::iter::once(Rectangle::new(
            [
                (SegmentValue::Exact(i), 0.0),
                (SegmentValue::Exact(i + 1), b.value),
            ],
            colour.filled(),
        )))
        .map_err(&e)?;
        let y = if b.value >= 0.0 { b.value } else { 0.0 };
        c.draw_series(std::iter::once(Text::new(
            format!("{:.1}", b.value),
            (SegmentValue::CenterOf(i), y + (hi - lo) * 0.04),
            (FONT, 15).into_font(),
        )))
        .map_err(&e)?;
    }
    Ok(())
}

/// Fig. 11: (a) mode shares during acceleration and cruising, percent;
/// (b) FC_Cor reductions, ours beside the publication's, percent.
pub fn fig11(path: &Path, mode_share_pct: &[Bar], reductions_pct: &[Bar]) -> Result<()> {
    let e = err(path);
    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (top, bottom) = root.split_vertically(HEIGHT / 2);
    bar_chart(
        &top,
        path,
        "Fig. 11a: operation modes during acceleration and cruising (hybrid)",
        "share [%]",
        mode_share_pct,
    )?;
    bar_chart(
        &bottom,
        path,
        "Fig. 11b: FC_Cor reductions, points of the conventional FC_Cor (blue: this simulation, grey: publication)",
        "reduction [%]",
        reductions_pct,
    )?;
    root.present().map_err(&e)?;
    Ok(())
}
