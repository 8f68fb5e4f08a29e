//! The figure of `polscat fit --plot-wavelengths`: a fit across wavelengths, its
//! parameters against wavelength — one panel per key freed at each wavelength (`PATH@each`,
//! the fitted values with their standard errors), one per key given as a Cauchy dispersion
//! with free coefficients (the fitted curve, marked at the data's wavelengths), and χ²/dof
//! at each wavelength — with the shared parameters in the caption.

use super::panels::PALETTE;
use super::render::wrap;
use super::{image_bytes, DrawResult, Drawing, ImageFormat};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One panel: a label, and either points with error bars or a curve with marked nodes.
#[derive(Clone, Debug, PartialEq)]
pub struct WavelengthPanel {
    /// Vertical axis label.
    pub label: String,
    /// `(λ in nm, value, standard error)` at the data's wavelengths.
    pub points: Vec<(f64, f64, f64)>,
    /// A curve `(λ in nm, value)` drawn under the points (a dispersion), if any.
    pub curve: Vec<(f64, f64)>,
}

/// The figure: a title, the panels top to bottom, and a caption.
#[derive(Clone, Debug, PartialEq)]
pub struct WavelengthFigure {
    /// Title.
    pub title: String,
    /// The panels.
    pub panels: Vec<WavelengthPanel>,
    /// The caption (wrapped).
    pub caption: String,
    scale: f64,
}

impl WavelengthFigure {
    /// The figure for `format`.
    pub fn new(
        title: String,
        panels: Vec<WavelengthPanel>,
        caption: String,
        format: ImageFormat,
    ) -> Self {
        let scale = match format {
            ImageFormat::Svg => 1.0,
            ImageFormat::Png => 2.5,
        };
        WavelengthFigure {
            title,
            panels,
            caption,
            scale,
        }
    }

    /// The bytes of the figure.
    pub fn image(&self, format: ImageFormat) -> anyhow::Result<Vec<u8>> {
        image_bytes(self, format)
    }

    fn px(&self, v: f64) -> u32 {
        (v * self.scale).round() as u32
    }

    fn font(&self, size: f64) -> TextStyle<'static> {
        TextStyle::from(("sans-serif", size * self.scale).into_font()).color(&BLACK)
    }

    fn caption_lines(&self) -> Vec<String> {
        wrap(&self.caption, 100)
    }

    /// The horizontal range (nm): every point and curve, with a margin.
    fn x_range(&self) -> (f64, f64) {
        let xs: Vec<f64> = self
            .panels
            .iter()
            .flat_map(|p| {
                p.points
                    .iter()
                    .map(|q| q.0)
                    .chain(p.curve.iter().map(|c| c.0))
            })
            .collect();
        let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.05 * (hi - lo).max(1.0);
        (lo - pad, hi + pad)
    }
}

impl Drawing for WavelengthFigure {
    fn size(&self) -> (u32, u32) {
        let caption = 18.0 * self.caption_lines().len() as f64 + 12.0;
        (
            self.px(760.0),
            self.px(40.0 + 170.0 * self.panels.len() as f64 + 30.0 + caption),
        )
    }

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let (title, rest) = root.split_vertically(self.px(40.0));
        title.draw_text(
            &self.title,
            &self.font(15.0),
            (self.px(12.0) as i32, self.px(12.0) as i32),
        )?;
        let lines = self.caption_lines();
        let caption_height = self.px(18.0 * lines.len() as f64 + 12.0);
        let (panels, caption) = rest.split_vertically(rest.dim_in_pixel().1 - caption_height);
        for (k, line) in lines.iter().enumerate() {
            caption.draw_text(
                line,
                &self.font(11.0),
                (self.px(12.0) as i32, self.px(4.0 + 18.0 * k as f64) as i32),
            )?;
        }
        let (x0, x1) = self.x_range();
        let areas = panels.split_evenly((self.panels.len().max(1), 1));
        for (k, (panel, area)) in self.panels.iter().zip(&areas).enumerate() {
            let values: Vec<f64> = panel
                .points
                .iter()
                .flat_map(|(_, v, e)| [v - e, v + e])
                .chain(panel.curve.iter().map(|c| c.1))
                .filter(|v| v.is_finite())
                .collect();
            let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let pad = ((hi - lo) * 0.12).max(1e-3 * hi.abs().max(1e-3));
            let last = k + 1 == areas.len();
            let mut chart = ChartBuilder::on(area)
                .margin_left(self.px(16.0))
                .margin_right(self.px(20.0))
                .margin_top(self.px(6.0))
                .x_label_area_size(self.px(if last { 40.0 } else { 8.0 }))
                .y_label_area_size(self.px(84.0))
                .build_cartesian_2d(x0..x1, (lo - pad)..(hi + pad))?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(panel.label.as_str())
                .label_style(self.font(11.0))
                .axis_desc_style(self.font(12.0))
                .light_line_style(WHITE.mix(0.0))
                .bold_line_style(BLACK.mix(0.08));
            if last {
                mesh.x_desc("wavelength (nm)");
            } else {
                mesh.x_label_formatter(&|_| String::new());
            }
            mesh.draw()?;
            let color = PALETTE[k % PALETTE.len()];
            if !panel.curve.is_empty() {
                chart.draw_series(LineSeries::new(
                    panel.curve.clone(),
                    ShapeStyle::from(&color).stroke_width(self.px(1.6)),
                ))?;
            } else if panel.points.len() > 1 {
                chart.draw_series(LineSeries::new(
                    panel.points.iter().map(|(x, y, _)| (*x, *y)),
                    ShapeStyle::from(&color.mix(0.5)).stroke_width(self.px(1.0)),
                ))?;
            }
            let bar = ShapeStyle::from(&BLACK).stroke_width(self.px(1.2));
            for (x, y, e) in &panel.points {
                if *e > 0.0 {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(*x, y - e), (*x, y + e)],
                        bar,
                    )))?;
                }
            }
            chart.draw_series(
                panel
                    .points
                    .iter()
                    .map(|(x, y, _)| Circle::new((*x, *y), self.px(3.5), color.filled())),
            )?;
        }
        Ok(())
    }
}

/// The figure of a fit across wavelengths (module docs), from the problem, its report and
/// the fitted model file's text (which holds every coefficient of a dispersion, free or
/// not); `None` when the fit has neither a parameter freed per wavelength nor a free
/// dispersion coefficient.
pub fn of_fit(
    problem: &polscat::fit::ScanFit,
    report: &polscat::fit::FitReport,
    fitted_text: &str,
    title: String,
    format: ImageFormat,
) -> Option<WavelengthFigure> {
    use polscat::fit::ParamKey;
    let fitted: toml::Table = fitted_text.parse().ok()?;
    let nm = |w: f64| 1000.0 * w;
    let mut panels: Vec<WavelengthPanel> = Vec::new();
    let mut shared: Vec<String> = Vec::new();
    let mut dispersions: Vec<(usize, String, String)> = Vec::new();
    for (p, r) in problem.parameters().iter().zip(&report.parameters) {
        let se = r.stderr.unwrap_or(0.0);
        match p.wavelength {
            Some(w) => {
                let family = p.path.split('@').next().unwrap_or(&p.path).to_string();
                match panels.iter_mut().find(|q| q.label == family) {
                    Some(panel) => panel.points.push((nm(w), r.value, se)),
                    None => panels.push(WavelengthPanel {
                        label: family,
                        points: vec![(nm(w), r.value, se)],
                        curve: Vec::new(),
                    }),
                }
            }
            None => {
                if let Some((i, ParamKey::Cauchy { key, .. })) = p.targets.first() {
                    let label = p.path.split(".cauchy[").next().unwrap_or(key).to_string();
                    if !dispersions.iter().any(|d| d.2 == label) {
                        dispersions.push((*i, key.clone(), label));
                    }
                }
                shared.push(format!("{} = {:.5} ± {:.2e}", r.path, r.value, se));
            }
        }
    }
    let wavelengths = problem.data_wavelengths();
    let (lo, hi) = (wavelengths[0], wavelengths[wavelengths.len() - 1]);
    for (i, key, label) in dispersions {
        let coefficients: Vec<f64> = fitted
            .get("component")?
            .get(i)?
            .get(&key)?
            .get("cauchy")?
            .as_array()?
            .iter()
            .filter_map(|c| c.as_float().or_else(|| c.as_integer().map(|i| i as f64)))
            .collect();
        let n = |l: f64| {
            coefficients
                .iter()
                .rev()
                .fold(0.0, |acc, c| acc / (l * l) + c)
        };
        let curve = (0..=200)
            .map(|k| lo + (hi - lo) * k as f64 / 200.0)
            .map(|l| (nm(l), n(l)))
            .collect();
        let points = wavelengths.iter().map(|&l| (nm(l), n(l), 0.0)).collect();
        panels.insert(
            0,
            WavelengthPanel {
                label: format!("{label} (Cauchy)"),
                points,
                curve,
            },
        );
    }
    if panels.is_empty() {
        return None;
    }
    panels.push(WavelengthPanel {
        label: "χ²/dof".into(),
        points: report
            .chi2_by_wavelength
            .iter()
            .map(|w| (nm(w.wavelength), w.reduced_chi2, 0.0))
            .collect(),
        curve: Vec::new(),
    });
    let caption = format!(
        "Shared by every wavelength: {}. χ² = {:.0} for {} values (χ²/dof {:.3}); error bars: standard errors of the fit.",
        if shared.is_empty() {
            "nothing".to_string()
        } else {
            shared.join(", ")
        },
        report.chi2,
        report.residuals,
        report.reduced_chi2
    );
    Some(WavelengthFigure::new(title, panels, caption, format))
}
