//! The figure of `polscat fit --plot`: one panel per measured quantity with the data
//! (error bars where the file gives them) and the fitted model, and a panel of the
//! weighted residuals, all against the signed in-plane scattering angle.

use anyhow::anyhow;
use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;
use polscat::data::{GeometryRow, Quantity};
use polscat::fit::{model_quantity, Comparison, FitReport, ScanFit};

const PANEL_HEIGHT: u32 = 230;
const WIDTH: u32 = 760;
const DATA: RGBColor = RGBColor(31, 119, 180);
const MODEL: RGBColor = RGBColor(214, 39, 40);
const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("cannot draw the figure: {e:?}")
}

fn label(q: Quantity) -> String {
    match q {
        Quantity::Brdf => "brdf (sr⁻¹)".into(),
        Quantity::Eta => "η (deg)".into(),
        Quantity::Dop => "dop".into(),
        Quantity::Docp => "docp".into(),
        Quantity::Mueller(r, c) => format!("m{r}{c} (sr⁻¹)"),
    }
}

/// The fitted model of `q`: a curve on a dense grid of the scan when every point lies in
/// the plane of incidence at one incidence angle with one incident polarization (`true`),
/// else its values at the measured geometries, to be drawn as markers (`false`).
fn curve(
    q: Quantity,
    points: &[&Comparison],
    model: &polscat::Model,
    x_range: (f64, f64),
) -> (Vec<(f64, f64)>, bool) {
    let first = points[0];
    let in_plane = |c: &Comparison| c.row.geometry.phi_s.sin().abs() < 1e-9;
    let one_scan = points.iter().all(|c| {
        in_plane(c) && c.row.theta_i == first.row.theta_i && c.polarization == first.polarization
    });
    let s_in = first.polarization.stokes();
    if one_scan {
        let (lo, hi) = x_range;
        let n = 400;
        let line = (0..=n)
            .filter_map(|k| {
                let t = lo + (hi - lo) * k as f64 / n as f64;
                let row = GeometryRow::from_degrees(first.row.theta_i, t, 0.0).ok()?;
                Some((t, model_quantity(q, &model.mueller(&row.geometry), &s_in)))
            })
            .collect();
        (line, true)
    } else {
        let v = points
            .iter()
            .map(|c| (c.row.signed_theta_s(), c.model))
            .collect();
        (v, false)
    }
}

/// Draws the figure as SVG text.
///
/// # Errors
/// When the model cannot be evaluated or the figure cannot be drawn.
pub fn draw_fit_figure(problem: &ScanFit, report: &FitReport) -> anyhow::Result<String> {
    let values = report.values();
    let comparisons = problem.compare(&values)?;
    let model = problem.model_at(&values)?;
    let quantities = problem.quantities().to_vec();
    let xs = comparisons.iter().map(|c| c.row.signed_theta_s());
    let (xmin, xmax) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let pad = ((xmax - xmin) * 0.03).max(1.0);
    let (x0, x1) = (xmin - pad, xmax + pad);

    crate::plot::register_font();
    let mut svg = String::new();
    {
        let height = PANEL_HEIGHT * (quantities.len() as u32 + 1);
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let panels = root.split_evenly((quantities.len() + 1, 1));
        for (area, &q) in panels.iter().zip(&quantities) {
            let points: Vec<&Comparison> = comparisons.iter().filter(|c| c.quantity == q).collect();
            let (line, is_line) = curve(q, &points, &model, (xmin, xmax));
            let bars: Vec<(f64, f64, f64, f64)> = points
                .iter()
                .map(|c| {
                    let e = c.err.unwrap_or(0.0);
                    (
                        c.row.signed_theta_s(),
                        c.measured - e,
                        c.measured,
                        c.measured + e,
                    )
                })
                .collect();
            let ys = bars
                .iter()
                .flat_map(|b| [b.1, b.3])
                .chain(line.iter().map(|p| p.1));
            if q == Quantity::Brdf {
                let positive = ys.filter(|y| *y > 0.0);
                let (lo, hi) =
                    positive.fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
                let (lo, hi) = (lo / 1.5, hi * 1.5);
                let mut chart = ChartBuilder::on(area)
                    .margin(8)
                    .x_label_area_size(28)
                    .y_label_area_size(64)
                    .build_cartesian_2d(x0..x1, (lo..hi).log_scale())
                    .map_err(plot_err)?;
                chart
                    .configure_mesh()
                    .y_desc(label(q))
                    .x_desc("θs (deg)")
                    .draw()
                    .map_err(plot_err)?;
                chart
                    .draw_series(bars.iter().map(|b| {
                        ErrorBar::new_vertical(b.0, b.1.max(lo), b.2, b.3, DATA.filled(), 3)
                    }))
                    .map_err(plot_err)?;
                chart
                    .draw_series(
                        bars.iter()
                            .map(|b| Circle::new((b.0, b.2), 2, DATA.filled())),
                    )
                    .map_err(plot_err)?
                    .label("data")
                    .legend(|(x, y)| Circle::new((x + 8, y), 3, DATA.filled()));
                let fitted = if is_line {
                    chart.draw_series(LineSeries::new(line, MODEL.stroke_width(2)))
                } else {
                    chart.draw_series(line.iter().map(|&p| Cross::new(p, 3, MODEL)))
                };
                fitted
                    .map_err(plot_err)?
                    .label("fit")
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], MODEL));
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .border_style(BLACK)
                    .background_style(WHITE.mix(0.8))
                    .draw()
                    .map_err(plot_err)?;
            } else {
                let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                    (a.min(y), b.max(y))
                });
                let span = (hi - lo).max(1e-6);
                let (lo, hi) = (lo - 0.05 * span, hi + 0.05 * span);
                let mut chart = ChartBuilder::on(area)
                    .margin(8)
                    .x_label_area_size(28)
                    .y_label_area_size(64)
                    .build_cartesian_2d(x0..x1, lo..hi)
                    .map_err(plot_err)?;
                chart
                    .configure_mesh()
                    .y_desc(label(q))
                    .x_desc("θs (deg)")
                    .draw()
                    .map_err(plot_err)?;
                chart
                    .draw_series(
                        bars.iter()
                            .map(|b| ErrorBar::new_vertical(b.0, b.1, b.2, b.3, DATA.filled(), 3)),
                    )
                    .map_err(plot_err)?;
                chart
                    .draw_series(
                        bars.iter()
                            .map(|b| Circle::new((b.0, b.2), 2, DATA.filled())),
                    )
                    .map_err(plot_err)?;
                if is_line {
                    chart.draw_series(LineSeries::new(line, MODEL.stroke_width(2)))
                } else {
                    chart.draw_series(line.iter().map(|&p| Cross::new(p, 3, MODEL)))
                }
                .map_err(plot_err)?;
            }
        }

        // Residuals, in standard errors, one colour per quantity.
        let area = panels.last().expect("one panel more than quantities");
        let rmax = comparisons
            .iter()
            .map(|c| c.residual.abs())
            .fold(3.0f64, f64::max)
            * 1.1;
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, -rmax..rmax)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .y_desc("residual (σ)")
            .x_desc("θs (deg)")
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK))
            .map_err(plot_err)?;
        for (k, &q) in quantities.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(
                    comparisons.iter().filter(|c| c.quantity == q).map(|c| {
                        Circle::new((c.row.signed_theta_s(), c.residual), 2, color.filled())
                    }),
                )
                .map_err(plot_err)?
                .label(q.column())
                .legend(move |(x, y)| Circle::new((x + 8, y), 3, color.filled()));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
