//! Figures: the paper's scan figure — stacked panels of BRDF (log axis), degree of
//! polarization, degree of circular polarization and principal angle of polarization
//! against the signed scattering angle, one labelled curve per model and measured points
//! with error bars — the general [`Figure`] of stacked panels it is a case of (also drawn
//! by `polscat fit --plot`), and the single-panel [`LineChart`] of the paper's Fig. 1; as
//! SVG or PNG, with a bundled font.
//!
//! * [`panels`]: the figure model — panels, series, marks, scales, legend;
//! * [`axis`]: vertical axes, ticks and their labels, clipping of curves to a panel;
//! * `render`: the layout and drawing of a [`Figure`] with plotters;
//! * [`line_chart`]: the single-panel chart;
//! * [`scan`]: the scan figure's curves and measured points from models and data files;
//! * [`color`]: the colour figure of `polscat color --plot`;
//! * [`wavelengths`]: the parameters of a fit across wavelengths, `polscat fit --plot-wavelengths`.
//!
//! Images are made in memory (PNG drawn at twice the size and averaged down) and written
//! by [`crate::io::write_atomically`], whole or not at all.

pub mod axis;
pub mod color;
pub mod line_chart;
pub mod panels;
mod render;
pub mod scan;
pub mod wavelengths;

pub use line_chart::{draw_line_chart, LineChart, Series};
pub use panels::{label_of, scale_of, Figure, LegendEntry, Mark, PanelData, PanelSeries, Scale};
pub use scan::{data_points, scan_curve, scan_curve_in};

use crate::io::write_atomically;
use anyhow::{bail, Context};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use polscat::PolarizationParameters;
use std::path::Path;
use std::sync::Once;

/// The font every bitmap figure is rendered with: a Latin/Greek subset of DejaVu Sans
/// (licence in `assets/FONT-LICENSE.txt`), so that PNG output needs no system fonts.
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");

/// Registers the bundled font as "sans-serif", once; every figure calls it before drawing.
pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font is a valid TrueType file; a failure here is a build defect.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            panic!("the bundled font assets/DejaVuSans-subset.ttf is not a valid font");
        }
    });
}

/// How a curve is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Dash {
    /// A continuous line.
    #[default]
    Solid,
    /// Long dashes.
    Dashed,
    /// Short dashes, nearly dots.
    Dotted,
}

/// One model curve: its legend label and `(signed scattering angle in degrees, parameters)`
/// along the scan.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Points in scan order.
    pub points: Vec<(f64, PolarizationParameters)>,
    /// Line style.
    pub dash: Dash,
}

impl Curve {
    /// A solid curve.
    pub fn new(label: impl Into<String>, points: Vec<(f64, PolarizationParameters)>) -> Self {
        Curve {
            label: label.into(),
            points,
            dash: Dash::Solid,
        }
    }

    /// The same curve with another line style.
    pub fn dashed(mut self, dash: Dash) -> Self {
        self.dash = dash;
        self
    }
}

/// One measured value with its optional standard uncertainty (one standard deviation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// The value.
    pub value: f64,
    /// Its uncertainty, drawn as an error bar.
    pub err: Option<f64>,
}

/// A measured point of the scan: the signed scattering angle (degrees) and whichever of
/// the four plotted quantities were measured there.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DataPoint {
    /// Signed scattering angle (degrees; negative on the source side).
    pub angle: f64,
    /// BRDF (sr⁻¹).
    pub brdf: Option<Measured>,
    /// Degree of polarization.
    pub dop: Option<Measured>,
    /// Degree of circular polarization.
    pub docp: Option<Measured>,
    /// Principal angle of polarization (degrees).
    pub eta: Option<Measured>,
}

/// Labels of a scan figure.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureText {
    /// A title above the legend, if any.
    pub title: Option<String>,
    /// A caption below the panels, if any (wrapped to the figure width).
    pub caption: Option<String>,
    /// Legend label of the measured points.
    pub data_label: String,
    /// Axis label of the top panel, `BRDF (sr⁻¹)` or `BTDF (sr⁻¹)`.
    pub brdf_label: String,
    /// Axis label of the scattering angle.
    pub angle_label: String,
}

impl Default for FigureText {
    fn default() -> Self {
        FigureText {
            title: None,
            caption: None,
            data_label: "measured".into(),
            brdf_label: "BRDF (sr⁻¹)".into(),
            angle_label: "scattering angle θs (deg)".into(),
        }
    }
}

/// The image format of an output path, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// Scalable vector graphics.
    Svg,
    /// Portable network graphics.
    Png,
}

impl ImageFormat {
    /// The format named by the extension of `path` (`.svg` or `.png`, any case).
    ///
    /// # Errors
    /// Any other extension.
    pub fn of(path: &Path) -> anyhow::Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(ImageFormat::Svg),
            Some("png") => Ok(ImageFormat::Png),
            _ => bail!("{}: the output must end in .svg or .png", path.display()),
        }
    }
}

/// Draws the scan figure and writes it to `out` (`.svg` or `.png`). The file appears
/// whole or not at all: the image is made in memory and written to a temporary file
/// beside `out` that is then renamed.
///
/// # Errors
/// A bad extension, nothing to plot, or an unwritable output.
pub fn draw_scan_figure(
    curves: &[Curve],
    data: &[DataPoint],
    text: &FigureText,
    out: &Path,
) -> anyhow::Result<()> {
    let format = ImageFormat::of(out)?;
    if curves.iter().all(|c| c.points.is_empty()) && data.is_empty() {
        bail!("nothing to plot: no curve points and no data points");
    }
    let bytes = Figure::scan(curves, data, text).image(format)?;
    write_atomically(out, &bytes)
}

/// A drawing that can be rendered on any plotters backend, at the size it says.
pub(crate) trait Drawing {
    /// Width and height in pixels of the drawing area.
    fn size(&self) -> (u32, u32);
    /// Draws on `root` (already sized).
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// The bytes of `drawing` as an SVG document or a PNG image. PNG drawings are made at
/// twice their final size (the bitmap backend does not antialias) and averaged down.
pub(crate) fn image_bytes(drawing: &impl Drawing, format: ImageFormat) -> anyhow::Result<Vec<u8>> {
    register_font();
    let (w, h) = drawing.size();
    let failed = |e: &dyn std::fmt::Display| anyhow::anyhow!("drawing the figure: {e}");
    match format {
        ImageFormat::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                drawing.render(&root).map_err(|e| failed(&e))?;
                root.present().map_err(|e| failed(&e))?;
            }
            Ok(svg.into_bytes())
        }
        ImageFormat::Png => {
            let mut rgb = vec![0u8; w as usize * h as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                drawing.render(&root).map_err(|e| failed(&e))?;
                root.present().map_err(|e| failed(&e))?;
            }
            let (small, sw, sh) = downsample(&rgb, w, h);
            encode_png(&small, sw, sh)
        }
    }
}

pub(crate) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Halves an RGB image by averaging 2×2 blocks (an odd last row or column is dropped).
fn downsample(rgb: &[u8], w: u32, h: u32) -> (Vec<u8>, u32, u32) {
    let (sw, sh) = (w / 2, h / 2);
    let (w, sw_us) = (w as usize, sw as usize);
    let mut out = vec![0u8; sw_us * sh as usize * 3];
    for y in 0..sh as usize {
        for x in 0..sw_us {
            for c in 0..3 {
                let at = |yy: usize, xx: usize| u32::from(rgb[(yy * w + xx) * 3 + c]);
                let sum = at(2 * y, 2 * x)
                    + at(2 * y, 2 * x + 1)
                    + at(2 * y + 1, 2 * x)
                    + at(2 * y + 1, 2 * x + 1);
                out[(y * sw_us + x) * 3 + c] = ((sum + 2) / 4) as u8;
            }
        }
    }
    (out, sw, sh)
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> anyhow::Result<Vec<u8>> {
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        let mut writer = enc.write_header().context("encoding PNG")?;
        writer.write_image_data(rgb).context("encoding PNG")?;
    }
    Ok(png_bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_image_extensions_are_refused() {
        assert!(ImageFormat::of(Path::new("a.pdf")).is_err());
        assert_eq!(
            ImageFormat::of(Path::new("a.PNG")).unwrap(),
            ImageFormat::Png
        );
    }
}
