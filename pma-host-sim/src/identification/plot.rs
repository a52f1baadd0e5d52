//! SVG of a battery fit (plotters), like the publication's Fig. 6b: (a)
//! logged and fitted terminal voltage over time, (b) their difference, (c)
//! logged and model SOC over time.

use super::BatteryFit;
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

const WIDTH: u32 = 1100;
const HEIGHT: u32 = 900;
const FONT: &str = "sans-serif";
/// Most points drawn per line; longer logs are drawn every n-th row (the
/// caption says which).
pub const MAX_POINTS: usize = 8000;

fn range(values: impl Iterator<Item = f64>, pad_frac: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * pad_frac).max(1e-6);
    (lo - pad, hi + pad)
}

/// One line of a panel: its legend label, points, stroke, and the stroke of
/// its legend sample (two pixels wide unless set).
struct Line<'a> {
    label: &'a str,
    points: Vec<(f64, f64)>,
    style: ShapeStyle,
    legend: ShapeStyle,
}

impl<'a> Line<'a> {
    fn new(label: &'a str, points: Vec<(f64, f64)>, style: ShapeStyle) -> Self {
        Self {
            label,
            points,
            style,
            legend: style.stroke_width(2),
        }
    }
}

/// One panel over time: `caption`, the y axis `y_desc`, the ranges
/// `(x, y)`, its lines and their legend at `legend_at`.
fn panel(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    caption: &str,
    y_desc: &str,
    ((t0, t1), (lo, hi)): ((f64, f64), (f64, f64)),
    lines: [Line<'_>; 2],
    legend_at: SeriesLabelPosition,
) -> std::result::Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let mut c = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(10)
        .x_label_area_size(34)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, lo..hi)?;
    c.configure_mesh()
        .x_desc("time [s]")
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .draw()?;
    for line in lines {
        let legend = line.legend;
        c.draw_series(LineSeries::new(line.points, line.style))?
            .label(line.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], legend));
    }
    c.configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(legend_at)
        .draw()
}

/// Writes the figure of `fit` to `path`.
///
/// # Errors
/// The file cannot be written.
pub fn fig6b(path: &Path, fit: &BatteryFit) -> Result<()> {
    let e = |err: DrawingAreaErrorKind<std::io::Error>| {
        anyhow!("cannot draw {}: {err}", path.display())
    };
    let tr = &fit.trace;
    let step = tr.time_s.len().div_ceil(MAX_POINTS).max(1);
    let idx: Vec<usize> = (0..tr.time_s.len()).step_by(step).collect();
    let pts =
        |y: &[f64]| -> Vec<(f64, f64)> { idx.iter().map(|&k| (tr.time_s[k], y[k])).collect() };
    let (t0, t1) = (
        tr.time_s.first().copied().unwrap_or(0.0),
        tr.time_s.last().copied().unwrap_or(1.0).max(1e-9),
    );
    let every = if step > 1 {
        format!(", every {step}th row drawn")
    } else {
        String::new()
    };

    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let areas = root.split_evenly((3, 1));
    let x = (t0, t1);

    // (a) voltage
    let y = range(
        idx.iter()
            .flat_map(|&k| [tr.voltage_log_v[k], tr.voltage_fit_v[k]]),
        0.05,
    );
    panel(
        &areas[0],
        &format!(
            "(a) terminal voltage, battery {}: logged vs fitted model (RMS error {:.3} V{every})",
            fit.battery, fit.rms_voltage_fit_v
        ),
        "U_BAT [V]",
        (x, y),
        [
            Line::new("logged", pts(&tr.voltage_log_v), BLUE.stroke_width(1)),
            Line::new("fitted model", pts(&tr.voltage_fit_v), RED.stroke_width(1)),
        ],
        SeriesLabelPosition::LowerRight,
    )
    .map_err(e)?;

    // (b) residuals
    let r_fit: Vec<f64> = tr
        .voltage_log_v
        .iter()
        .zip(&tr.voltage_fit_v)
        .map(|(a, b)| a - b)
        .collect();
    let r_prior: Vec<f64> = tr
        .voltage_log_v
        .iter()
        .zip(&tr.voltage_prior_v)
        .map(|(a, b)| a - b)
        .collect();
    let y = range(idx.iter().flat_map(|&k| [r_fit[k], r_prior[k]]), 0.05);
    panel(
        &areas[1],
        &format!(
            "(b) logged − model voltage: prior tables (RMS {:.3} V) and fitted tables (RMS {:.3} V)",
            fit.rms_voltage_prior_v, fit.rms_voltage_fit_v
        ),
        "deviation [V]",
        (x, y),
        [
            Line {
                legend: BLACK.mix(0.4).into(),
                ..Line::new("prior", pts(&r_prior), BLACK.mix(0.4).stroke_width(1))
            },
            Line::new("fitted", pts(&r_fit), RED.stroke_width(1)),
        ],
        SeriesLabelPosition::LowerRight,
    )
    .map_err(e)?;

    // (c) SOC
    let y = range(
        idx.iter()
            .flat_map(|&k| [tr.soc_log[k] * 100.0, tr.soc_model[k] * 100.0]),
        0.08,
    );
    let soc_pts = |y: &[f64]| -> Vec<(f64, f64)> {
        idx.iter().map(|&k| (tr.time_s[k], y[k] * 100.0)).collect()
    };
    panel(
        &areas[2],
        &format!(
            "(c) SOC: logged (SOC_Mes) vs model on the logged current (SOC_Sim), RMS deviation {:.4} %",
            fit.rms_soc_deviation * 100.0
        ),
        "SOC [%]",
        (x, y),
        [
            Line::new("SOC_Mes (logged)", soc_pts(&tr.soc_log), BLUE.stroke_width(2)),
            Line::new("SOC_Sim (model)", soc_pts(&tr.soc_model), RED.stroke_width(1)),
        ],
        SeriesLabelPosition::UpperRight,
    )
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
