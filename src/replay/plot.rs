//! The paper's Figure 18 view of a replay, as a PNG: residuals, classes, decisions, truth.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use rotorfdi_residual::Feature;

use super::ReplayError;
use super::engine::{Replay, StepRecord};
use super::events::ReplayEvent;
use super::plot_options::PlotOptions;
use super::summary::MarkerSummary;

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVu-LICENSE.txt`), compiled in so that text
/// renders without system fonts or fontconfig.
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FONT_FAMILY: &str = "sans-serif";

const GROUND_TRUTH: RGBColor = RGBColor(0, 0, 0);
const CONFIRMED: RGBColor = RGBColor(230, 140, 0);
const DECISION: RGBColor = RGBColor(210, 30, 30);
const RESIDUAL: RGBColor = RGBColor(30, 90, 200);
const REGION: RGBColor = RGBColor(110, 60, 170);
const LOCATOR: RGBColor = RGBColor(20, 150, 60);
/// A residual step larger than this (degrees) is a wrap at ±180°, not a movement.
const HALF_TURN_DEG: f64 = 180.0;
/// Space around each panel, pixels.
const PANEL_MARGIN: u32 = 8;
/// Width of the left and right axis label areas, pixels.
const Y_LABEL_AREA: u32 = 60;

fn register_font() -> Result<(), ReplayError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReplayError::Plot(
            "the bundled font could not be loaded".into(),
        ))
    }
}

fn plot_error(error: impl std::fmt::Display) -> ReplayError {
    ReplayError::Plot(error.to_string())
}

/// A vertical line to draw across every panel.
struct Marker {
    time: f64,
    colour: RGBColor,
    label: String,
}

fn vertical_lines(replay: &Replay, markers: &[MarkerSummary], origin_s: f64) -> Vec<Marker> {
    let mut lines: Vec<Marker> = markers
        .iter()
        .map(|m| Marker {
            time: m.time_s - origin_s,
            colour: GROUND_TRUTH,
            label: match m.motor {
                Some(motor) => format!("ground truth: motor {motor} fails"),
                None => "fault marker (log)".to_string(),
            },
        })
        .collect();
    for event in &replay.events {
        let (time_s, colour, label) = match event {
            ReplayEvent::RegionConfirmed {
                region,
                vehicle_time_s,
                ..
            } => (
                vehicle_time_s,
                CONFIRMED,
                format!("region {region} confirmed"),
            ),
            ReplayEvent::RegionReleased {
                region,
                vehicle_time_s,
            } => (
                vehicle_time_s,
                CONFIRMED,
                format!("region {region} released"),
            ),
            ReplayEvent::FaultDetected {
                motor,
                decision_time_s,
                ..
            } => (
                decision_time_s,
                DECISION,
                format!("decision: motor {motor}"),
            ),
            ReplayEvent::SeverityEstimated {
                text,
                vehicle_time_s,
                ..
            } => (vehicle_time_s, DECISION, text.clone()),
            ReplayEvent::Ready { .. }
            | ReplayEvent::Reset { .. }
            | ReplayEvent::InputsChanged { .. } => continue,
        };
        lines.push(Marker {
            time: time_s - origin_s,
            colour,
            label,
        });
    }
    lines
}

/// Splits `points` into runs wherever consecutive times are more than `max_step` apart or the
/// values jump by more than `max_jump`, so a gap in the log shows as a gap in the line rather
/// than a straight interpolation across it, and an angle wrapping at ±180° as a wrap rather
/// than a vertical stroke through the panel.
fn runs(points: Vec<(f64, f64)>, max_step: f64, max_jump: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    for point in points {
        let continues = |last: &(f64, f64)| {
            point.0 - last.0 <= max_step && (point.1 - last.1).abs() <= max_jump
        };
        match out.last_mut() {
            Some(run) if run.last().is_some_and(continues) => {
                run.push(point);
            }
            _ => out.push(vec![point]),
        }
    }
    out
}

/// Draws the figure: three stacked residual panels (roll, pitch, yaw, degrees), then the region
/// model's top class (0 = no fault) with the locator's motor on a second axis, and vertical
/// lines at ground truth / log fault markers (black), region confirmations (orange) and fault
/// decisions (red).
pub fn plot_png(
    path: &Path,
    replay: &Replay,
    markers: &[MarkerSummary],
    options: &PlotOptions,
) -> Result<(), ReplayError> {
    register_font()?;
    let steps = &replay.trace.steps;
    let (Some(first), Some(last)) = (steps.first(), steps.last()) else {
        return Err(ReplayError::Plot(
            "the replay produced no residual steps".into(),
        ));
    };
    let origin = options.origin_s;
    let x_range = (first.time_s - origin)..(last.time_s - origin).max(first.time_s - origin + 1.0);
    let max_step = 1.5 / replay.rate_hz;
    let lines = vertical_lines(replay, markers, origin);

    let root = BitMapBackend::new(path, (options.width, options.height)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let body = root
        .titled(&options.title, (FONT_FAMILY, 22))
        .map_err(plot_error)?;
    let panels = body.split_evenly((4, 1));
    let residual_panels = [
        (Feature::Roll, "roll residual [deg]"),
        (Feature::Pitch, "pitch residual [deg]"),
        (Feature::Yaw, "yaw residual [deg]"),
    ];
    for (index, (feature, label)) in residual_panels.iter().enumerate() {
        residual_panel(
            &panels[index],
            steps,
            origin,
            *feature,
            label,
            x_range.clone(),
            max_step,
            &lines,
            index == 0,
        )?;
    }
    class_panel(&panels[3], replay, origin, x_range, max_step, &lines)?;
    root.present().map_err(plot_error)?;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn residual_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    steps: &[StepRecord],
    origin: f64,
    feature: Feature,
    label: &str,
    x_range: std::ops::Range<f64>,
    max_step: f64,
    lines: &[Marker],
    legend: bool,
) -> Result<(), ReplayError> {
    let points: Vec<(f64, f64)> = steps
        .iter()
        .map(|s| {
            (
                s.time_s - origin,
                f64::from(s.features[feature.column()]).to_degrees(),
            )
        })
        .collect();
    let extent = points
        .iter()
        .map(|p| p.1.abs())
        .filter(|v| v.is_finite())
        .fold(1.0_f64, f64::max)
        .min(180.0)
        * 1.1;
    let mut chart = ChartBuilder::on(area)
        .margin(PANEL_MARGIN)
        .x_label_area_size(28)
        .y_label_area_size(Y_LABEL_AREA)
        // Room for the class panel's second axis, so all time axes line up.
        .margin_right(PANEL_MARGIN + Y_LABEL_AREA)
        .build_cartesian_2d(x_range, -extent..extent)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .y_desc(label)
        .label_style((FONT_FAMILY, 13))
        .axis_desc_style((FONT_FAMILY, 14))
        .light_line_style(WHITE)
        .draw()
        .map_err(plot_error)?;
    for run in runs(points, max_step, HALF_TURN_DEG) {
        chart
            .draw_series(LineSeries::new(run, RESIDUAL.stroke_width(1)))
            .map_err(plot_error)?;
    }
    for line in lines {
        let drawn = chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(line.time, -extent), (line.time, extent)],
                line.colour.stroke_width(2),
            )))
            .map_err(plot_error)?;
        if legend {
            let colour = line.colour;
            drawn.label(&line.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        }
    }
    if legend && !lines.is_empty() {
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(plot_error)?;
    }
    Ok(())
}

fn class_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    replay: &Replay,
    origin: f64,
    x_range: std::ops::Range<f64>,
    max_step: f64,
    lines: &[Marker],
) -> Result<(), ReplayError> {
    let steps = &replay.trace.steps;
    let classes = replay.region_count as f64;
    let motors = replay.rotor_count as f64;
    let mut chart = ChartBuilder::on(area)
        .margin(PANEL_MARGIN)
        .x_label_area_size(40)
        .y_label_area_size(Y_LABEL_AREA)
        .right_y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x_range.clone(), -0.5..classes + 0.5)
        .map_err(plot_error)?
        .set_secondary_coord(x_range, 0.5..motors + 0.5);
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("region class (0 = no fault)")
        .y_labels(replay.region_count + 1)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT_FAMILY, 13))
        .axis_desc_style((FONT_FAMILY, 14))
        .light_line_style(WHITE)
        .draw()
        .map_err(plot_error)?;
    chart
        .configure_secondary_axes()
        .y_desc("located motor")
        .y_labels(replay.rotor_count)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT_FAMILY, 13))
        .axis_desc_style((FONT_FAMILY, 14))
        .draw()
        .map_err(plot_error)?;
    let region_points: Vec<(f64, f64)> = steps
        .iter()
        .filter_map(|s| s.region.map(|r| (s.time_s - origin, r.top_target as f64)))
        .collect();
    let mut labelled = false;
    for run in runs(region_points, max_step, f64::INFINITY) {
        let drawn = chart
            .draw_series(LineSeries::new(run, REGION.stroke_width(2)))
            .map_err(plot_error)?;
        if !labelled {
            drawn
                .label("region model top class (runs until a region is confirmed)")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], REGION.stroke_width(2))
                });
            labelled = true;
        }
    }
    let locator_points: Vec<(f64, f64)> = steps
        .iter()
        .filter_map(|s| {
            s.locator
                .map(|l| (s.time_s - origin, l.output.top_target as f64))
        })
        .collect();
    if !locator_points.is_empty() {
        chart
            .draw_secondary_series(
                locator_points
                    .into_iter()
                    .map(|p| Circle::new(p, 3, LOCATOR.filled())),
            )
            .map_err(plot_error)?
            .label("locator top motor (right axis)")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, LOCATOR.filled()));
    }
    for line in lines {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(line.time, -0.5), (line.time, classes + 0.5)],
                line.colour.stroke_width(2),
            )))
            .map_err(plot_error)?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT_FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_break_at_gaps_and_at_wraps_but_not_in_between() {
        let points = vec![
            (0.00, 170.0),
            (0.02, 175.0),
            (0.04, -178.0), // wrapped: a new run
            (0.06, -176.0),
            (0.50, -175.0), // gap: a new run
            (0.52, -174.0),
        ];
        let split = runs(points, 0.03, HALF_TURN_DEG);
        let lengths: Vec<usize> = split.iter().map(Vec::len).collect();
        assert_eq!(lengths, [2, 2, 2]);
        let unsplit = runs(
            vec![(0.0, 0.0), (0.02, 4.0), (0.04, 0.0)],
            0.03,
            f64::INFINITY,
        );
        assert_eq!(unsplit.len(), 1);
    }
}
