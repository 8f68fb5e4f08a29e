//! The figure of `polscat fit --plot`: one panel per measured quantity with the data
//! (error bars where the file gives them) and the fitted model, and a panel of the
//! weighted residuals, all against the signed in-plane scattering angle. It is drawn by
//! the scan figure's renderer ([`crate::figure::Figure`]), so it looks like `polscat plot`'s;
//! what is particular to it is the choice of panels, the model at the measured geometries
//! and the residual panel.

use crate::figure::{
    label_of, scale_of, Figure, ImageFormat, LegendEntry, Mark, Measured, PanelData, PanelSeries,
    Scale,
};
use polscat::data::{GeometryRow, Quantity};
use polscat::fit::{model_quantity, Comparison, FitReport, ScanFit};
use polscat::Mode;

/// Palette index of the fitted model; the residuals of the k-th quantity take `k + 1`.
const FIT_COLOR: usize = 0;

/// The fitted model of `q`: a curve on a dense grid of the scan when every point lies in
/// the plane of incidence at one incidence angle with one incident polarization (a line),
/// else its values at the measured geometries (crosses). The line is the model at the
/// scan's wavelength; a scan whose rows hold several wavelengths is drawn as crosses.
fn curve(
    q: Quantity,
    points: &[&Comparison],
    problem: &ScanFit,
    values: &[f64],
    x_range: (f64, f64),
) -> anyhow::Result<PanelSeries> {
    let first = points[0];
    let in_plane = |c: &Comparison| c.row.geometry.phi_s.sin().abs() < 1e-9;
    let one_scan = points.iter().all(|c| {
        in_plane(c)
            && c.row.theta_i == first.row.theta_i
            && c.polarization == first.polarization
            && c.row.wavelength.map(f64::to_bits) == first.row.wavelength.map(f64::to_bits)
    });
    let s_in = first.polarization.stokes();
    Ok(if one_scan {
        let model = problem.model_at_wavelength(values, first.row.wavelength)?;
        let (lo, hi) = x_range;
        let n = 400;
        let line = (0..=n)
            .filter_map(|k| {
                let t = lo + (hi - lo) * k as f64 / n as f64;
                let row = GeometryRow::from_degrees(first.row.theta_i, t, 0.0).ok()?;
                Some((t, model_quantity(q, &model.mueller(&row.geometry), &s_in)))
            })
            .collect();
        PanelSeries {
            points: line,
            mark: Mark::Line {
                color: FIT_COLOR,
                dash: Default::default(),
            },
        }
    } else {
        PanelSeries {
            points: points
                .iter()
                .map(|c| (c.row.signed_theta_s(), c.model))
                .collect(),
            mark: Mark::Cross { color: FIT_COLOR },
        }
    })
}

/// The figure of a finished fit.
///
/// # Errors
/// When the model cannot be evaluated at the fitted values.
pub fn fit_figure(problem: &ScanFit, report: &FitReport) -> anyhow::Result<Figure> {
    let values = report.values();
    let comparisons = problem.compare(&values)?;
    let model = problem.model_at(&values)?;
    let quantities = problem.quantities().to_vec();
    let (xmin, xmax) = comparisons
        .iter()
        .map(|c| c.row.signed_theta_s())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let transmission = model.mode() == Mode::Transmission;
    let brdf_label = if transmission {
        "BTDF (sr⁻¹)"
    } else {
        "BRDF (sr⁻¹)"
    };
    let mut legend = vec![
        LegendEntry {
            label: "fit".into(),
            mark: Mark::Line {
                color: FIT_COLOR,
                dash: Default::default(),
            },
        },
        LegendEntry {
            label: "data".into(),
            mark: Mark::Data,
        },
    ];
    let mut panels = Vec::new();
    let mut residuals = Vec::new();
    for (k, &q) in quantities.iter().enumerate() {
        let points: Vec<&Comparison> = comparisons.iter().filter(|c| c.quantity == q).collect();
        if points.is_empty() {
            continue;
        }
        panels.push(PanelData {
            label: label_of(q, brdf_label),
            scale: scale_of(q),
            series: vec![curve(q, &points, problem, &values, (xmin, xmax))?],
            data: points
                .iter()
                .map(|c| {
                    let m = Measured {
                        value: c.measured,
                        err: c.err,
                    };
                    (c.row.signed_theta_s(), m)
                })
                .collect(),
            reference: None,
            series_over_data: true,
        });
        // Residuals in standard errors, one colour per quantity.
        let color = FIT_COLOR + 1 + k;
        residuals.push(PanelSeries {
            points: points
                .iter()
                .map(|c| (c.row.signed_theta_s(), c.residual))
                .collect(),
            mark: Mark::Dot { color },
        });
        legend.push(LegendEntry {
            label: format!("{} residual", q.column()),
            mark: Mark::Dot { color },
        });
    }
    panels.push(PanelData {
        label: "residual (σ)".into(),
        scale: Scale::Symmetric { min: 3.0 },
        series: residuals,
        data: Vec::new(),
        reference: Some(0.0),
        series_over_data: false,
    });
    Ok(Figure {
        title: Some(format!(
            "fit: χ²/dof = {:.4} ({} residuals, {} free parameters)",
            report.reduced_chi2,
            report.residuals,
            report.parameters.len()
        )),
        caption: Some(format!(
            "{} fitted to {}. Residuals: (model − data) / uncertainty, as the fit weighs them (brdf on a log scale).",
            report.model, report.data
        )),
        angle_label: if transmission {
            "transmission angle θt (deg)".into()
        } else {
            "scattering angle θs (deg)".into()
        },
        legend,
        panels,
    })
}

/// Draws the figure as SVG text.
///
/// # Errors
/// When the model cannot be evaluated or the figure cannot be drawn.
pub fn draw_fit_figure(problem: &ScanFit, report: &FitReport) -> anyhow::Result<String> {
    let bytes = fit_figure(problem, report)?.image(ImageFormat::Svg)?;
    Ok(String::from_utf8(bytes)?)
}
