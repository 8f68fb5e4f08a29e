//! The paper's figure of an in-plane scan: four stacked panels — BRDF (log axis), degree of
//! polarization, degree of circular polarization and principal angle of polarization —
//! against the signed scattering angle, one labelled curve per model and measured points
//! with error bars; SVG or PNG. Also `polscat plot`, which draws it for model files.

use crate::eval::plan_geometries;
use anyhow::{bail, Context};
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;
use polscat::data::{read_measured_where, MeasuredData, Quantity, RowFilter};
use polscat::{load_model, Mode, Mueller, Polarization, PolarizationParameters, Stokes};
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The font every bitmap figure is rendered with: a Latin/Greek subset of DejaVu Sans
/// (licence in `assets/FONT-LICENSE.txt`), so that PNG output needs no system fonts.
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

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
    register_font();
    let layout = Layout::new(curves, data, text, format);
    let bytes = match format {
        ImageFormat::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (layout.width, layout.height))
                    .into_drawing_area();
                render(&root, &layout, curves, data, text)
                    .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
                root.present()
                    .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
            }
            svg.into_bytes()
        }
        ImageFormat::Png => {
            // The bitmap backend does not antialias: draw at twice the size and average
            // 2×2 blocks.
            let (w, h) = (layout.width, layout.height);
            let mut rgb = vec![0u8; w as usize * h as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                render(&root, &layout, curves, data, text)
                    .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
                root.present()
                    .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
            }
            let (small, sw, sh) = downsample(&rgb, w, h);
            encode_png(&small, sw, sh)?
        }
    };
    write_atomically(out, &bytes)
}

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

/// Writes `bytes` to a temporary file beside `path` and renames it over `path`, so that a
/// failed write never leaves a partial file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        bail!("{}: cannot write: {e}", path.display());
    }
    Ok(())
}

/// The Okabe–Ito palette (distinguishable with colour-vision deficiencies), without yellow.
const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
];

/// One of the four panels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Panel {
    Brdf,
    Dop,
    Docp,
    Eta,
}

const PANELS: [Panel; 4] = [Panel::Brdf, Panel::Dop, Panel::Docp, Panel::Eta];

impl Panel {
    fn of_params(&self, p: &PolarizationParameters) -> f64 {
        match self {
            Panel::Brdf => p.brdf,
            Panel::Dop => p.dop,
            Panel::Docp => p.docp,
            // η is undefined where the light has no linear polarization (e.g. a
            // depolarizing model at normal viewing): leave a gap rather than a spike.
            Panel::Eta if p.dop * p.dop - p.docp * p.docp <= 1e-20 => f64::NAN,
            Panel::Eta => wrap_eta(p.eta),
        }
    }

    fn of_data(&self, d: &DataPoint) -> Option<Measured> {
        let m = match self {
            Panel::Brdf => d.brdf,
            Panel::Dop => d.dop,
            Panel::Docp => d.docp,
            Panel::Eta => d.eta.map(|m| Measured {
                value: wrap_eta(m.value),
                ..m
            }),
        }?;
        m.value.is_finite().then_some(m)
    }

    fn label(&self, text: &FigureText) -> String {
        match self {
            Panel::Brdf => text.brdf_label.clone(),
            Panel::Dop => "P (DOP)".into(),
            Panel::Docp => "Pc (DOCP)".into(),
            Panel::Eta => "η (deg)".into(),
        }
    }
}

/// `η` folded into `(−90°, 90°]` (it is defined modulo 180°).
fn wrap_eta(eta: f64) -> f64 {
    let mut e = eta % 180.0;
    if e <= -90.0 {
        e += 180.0;
    } else if e > 90.0 {
        e -= 180.0;
    }
    e
}

/// A vertical axis: its range, tick positions, and whether it is logarithmic.
#[derive(Clone, Debug, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    log: bool,
}

impl Axis {
    /// Display coordinate: log10 for a log axis.
    fn t(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }
    fn inv(&self, t: f64) -> f64 {
        if self.log {
            10f64.powf(t)
        } else {
            t
        }
    }
}

/// "Nice" ticks (1, 2, 2.5 or 5 × 10^k apart) covering `[lo, hi]`, about 5 of them.
fn nice_ticks(lo: f64, hi: f64) -> (f64, f64, Vec<f64>) {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let a = (lo / step).floor() * step;
    let b = (hi / step).ceil() * step;
    let n = ((b - a) / step).round() as i64;
    let ticks = (0..=n).map(|i| a + step * i as f64).collect();
    (a, b, ticks)
}

/// The axis of one panel, covering every curve value and data point with its error bar.
fn panel_axis(panel: Panel, curves: &[Curve], data: &[DataPoint]) -> Axis {
    let mut values: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|(_, p)| panel.of_params(p)))
        .filter(|v| v.is_finite())
        .collect();
    for d in data {
        if let Some(m) = panel.of_data(d) {
            let e = m.err.unwrap_or(0.0);
            values.extend([m.value - e, m.value, m.value + e]);
        }
    }
    match panel {
        Panel::Brdf => {
            let pos: Vec<f64> = values.into_iter().filter(|v| *v > 0.0).collect();
            let max = pos.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let min = pos.iter().cloned().fold(f64::INFINITY, f64::min);
            let (max, min) = if max.is_finite() {
                // At most seven decades: a facet term far from its peak falls off the
                // axis rather than squeezing the rest of the panel.
                (max, min.max(max * 1e-7))
            } else {
                (1.0, 0.1)
            };
            let mut lo = 10f64.powf(min.log10().floor());
            let mut hi = 10f64.powf(max.log10().ceil());
            if hi / lo < 100.0 {
                lo = (lo / 10.0).min(min / 3.0);
                hi = (hi * 1.0).max(max * 3.0);
            }
            let (a, b) = (lo.log10().round() as i32, hi.log10().round() as i32);
            let every = if b - a > 6 { 2 } else { 1 };
            let ticks = (a..=b)
                .filter(|k| (k - a) % every == 0)
                .map(|k| 10f64.powi(k))
                .collect();
            Axis {
                lo,
                hi,
                ticks,
                log: true,
            }
        }
        // Linear axes get a 4% margin beyond their outer ticks, so that a curve at
        // P = 1 or η = ±90° is not hidden under the frame.
        Panel::Eta => Axis {
            lo: -97.2,
            hi: 97.2,
            ticks: vec![-90.0, -45.0, 0.0, 45.0, 90.0],
            log: false,
        },
        Panel::Dop | Panel::Docp => {
            let (dlo, dhi) = if panel == Panel::Dop {
                (0.0, 1.0)
            } else {
                (-0.2, 0.2)
            };
            // Rounding puts P a few ulps above 1; only a real excess widens the axis.
            let slack = 1e-9;
            let lo = values.iter().cloned().fold(dlo, f64::min);
            let hi = values.iter().cloned().fold(dhi, f64::max);
            let lo = if lo >= dlo - slack { dlo } else { lo };
            let hi = if hi <= dhi + slack { dhi } else { hi };
            let (a, b, ticks) = nice_ticks(lo, hi);
            let pad = 0.04 * (b - a);
            Axis {
                lo: a - pad,
                hi: b + pad,
                ticks,
                log: false,
            }
        }
    }
}

/// The polylines of a curve inside `[lo, hi]` of `axis`: segments are cut where they leave
/// the axis (interpolated in display coordinates) and at jumps of `η` by more than 90°
/// (its wrap-around), so nothing is drawn outside a panel.
fn clipped_polylines(
    points: &[(f64, f64)],
    axis: &Axis,
    break_jumps: bool,
) -> Vec<Vec<(f64, f64)>> {
    let (tlo, thi) = (axis.t(axis.lo), axis.t(axis.hi));
    let mut lines: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let valid = |v: f64| v.is_finite() && (!axis.log || v > 0.0);
    let flush = |current: &mut Vec<(f64, f64)>, lines: &mut Vec<Vec<(f64, f64)>>| {
        if current.len() >= 2 {
            lines.push(std::mem::take(current));
        } else {
            current.clear();
        }
    };
    for w in points.windows(2) {
        let ((x0, v0), (x1, v1)) = (w[0], w[1]);
        if !valid(v0) || !valid(v1) || (break_jumps && (v1 - v0).abs() > 90.0) {
            flush(&mut current, &mut lines);
            continue;
        }
        let (t0, t1) = (axis.t(v0), axis.t(v1));
        // Liang–Barsky clipping of the segment against tlo ≤ t ≤ thi.
        let (mut u0, mut u1) = (0.0f64, 1.0f64);
        let dt = t1 - t0;
        let mut inside = true;
        for (p, q) in [(-dt, t0 - tlo), (dt, thi - t0)] {
            if p == 0.0 {
                if q < 0.0 {
                    inside = false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    u0 = u0.max(r);
                } else {
                    u1 = u1.min(r);
                }
            }
        }
        if !inside || u0 > u1 {
            flush(&mut current, &mut lines);
            continue;
        }
        let at = |u: f64| (x0 + u * (x1 - x0), axis.inv(t0 + u * dt));
        let (a, b) = (at(u0), at(u1));
        if current.last() != Some(&a) {
            flush(&mut current, &mut lines);
            current.push(a);
        }
        current.push(b);
        if u1 < 1.0 {
            flush(&mut current, &mut lines);
        }
    }
    flush(&mut current, &mut lines);
    lines
}

/// Sizes of the figure, in pixels (SVG user units).
struct Layout {
    scale: f64,
    width: u32,
    height: u32,
    header: u32,
    panel: u32,
    x_axis: u32,
    caption_lines: Vec<String>,
    legend_columns: u32,
    x_range: (f64, f64),
}

impl Layout {
    fn new(curves: &[Curve], data: &[DataPoint], text: &FigureText, format: ImageFormat) -> Self {
        let scale = match format {
            ImageFormat::Svg => 1.0,
            // Drawn at twice the final 1.25× size, then downsampled.
            ImageFormat::Png => 2.5,
        };
        let px = |v: f64| (v * scale).round() as u32;
        let entries = curves.len() + usize::from(!data.is_empty());
        let legend_columns = if entries > 3 { 2 } else { 1 };
        let legend_rows = entries.div_ceil(legend_columns) as u32;
        let caption_lines = text
            .caption
            .as_deref()
            .map(|c| wrap(c, 112))
            .unwrap_or_default();
        let header =
            px(if text.title.is_some() { 34.0 } else { 10.0 } + 21.0 * legend_rows as f64 + 6.0);
        let panel = px(175.0);
        let x_axis = px(44.0);
        let bottom = px(8.0 + 18.0 * caption_lines.len() as f64 + 6.0);
        let width = px(760.0);
        let height = header + 4 * panel + x_axis + bottom;
        // The x axis covers the scan (and the data), widened to multiples of 30°.
        let mut xs: Vec<f64> = curves
            .iter()
            .flat_map(|c| c.points.iter().map(|(a, _)| *a))
            .chain(data.iter().map(|d| d.angle))
            .collect();
        xs.retain(|x| x.is_finite());
        let xmin = xs.iter().cloned().fold(f64::INFINITY, f64::min);
        let xmax = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let x_range = if xmin < xmax {
            let lo = ((xmin - 1e-9) / 30.0).floor() * 30.0;
            let hi = ((xmax + 1e-9) / 30.0).ceil() * 30.0;
            (lo.max(-90.0).min(xmin), hi.min(90.0).max(xmax))
        } else {
            (-90.0, 90.0)
        };
        Layout {
            scale,
            width,
            height,
            header,
            panel,
            x_axis,
            caption_lines,
            legend_columns: legend_columns as u32,
            x_range,
        }
    }

    fn px(&self, v: f64) -> i32 {
        (v * self.scale).round() as i32
    }

    fn font(&self, size: f64) -> TextStyle<'static> {
        TextStyle::from(("sans-serif", size * self.scale).into_font()).color(&BLACK)
    }
}

/// Greedy word wrap at `width` characters.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// `10ⁿ` with a Unicode superscript exponent, for log-axis tick labels.
fn pow10_label(v: f64) -> String {
    let k = v.log10().round() as i32;
    if (v / 10f64.powi(k) - 1.0).abs() > 1e-6 {
        return format!("{v:.1e}");
    }
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if k < 0 {
        s.push('⁻');
    }
    for c in k.unsigned_abs().to_string().chars() {
        s.push(SUP[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

fn tick_label(v: f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    let s = format!("{r}");
    if s == "-0" {
        "0".into()
    } else {
        s.replace('-', "−")
    }
}

fn stroke(color: RGBColor, scale: f64) -> ShapeStyle {
    color.stroke_width((2.0 * scale).round().max(1.0) as u32)
}

/// Dash and gap lengths (pixels) of a line style; `None` for a solid line.
fn dash_lengths(dash: Dash, scale: f64) -> Option<(i32, i32)> {
    match dash {
        Dash::Solid => None,
        Dash::Dashed => Some(((9.0 * scale) as i32, (5.0 * scale) as i32)),
        Dash::Dotted => Some(((2.0 * scale).max(1.0) as i32, (4.0 * scale) as i32)),
    }
}

/// A coordinate with the tick positions given, not chosen by plotters.
struct Ticked<R> {
    inner: R,
    ticks: Vec<f64>,
}

impl<R: Ranged<ValueType = f64>> Ranged for Ticked<R> {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        // Only the bold (labelled) grid; no light lines between ticks.
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

impl<R> ValueFormatter<f64> for Ticked<R> {
    fn format(value: &f64) -> String {
        tick_label(*value)
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
    curves: &[Curve],
    data: &[DataPoint],
    text: &FigureText,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (header, rest) = root.split_vertically(layout.header);
    let (panels_area, footer) = rest.split_vertically(4 * layout.panel + layout.x_axis);
    let left = layout.px(95.0);
    let right = layout.px(22.0);

    // Title and legend.
    let mut y = layout.px(8.0);
    if let Some(title) = &text.title {
        header.draw_text(title, &layout.font(19.0), (left, y))?;
        y += layout.px(26.0);
    }
    let col_width = (layout.width as i32 - left - right) / layout.legend_columns as i32;
    let mut entry = 0usize;
    let legend_pos = |entry: usize| {
        let row = entry as i32 / layout.legend_columns as i32;
        let col = entry as i32 % layout.legend_columns as i32;
        (left + col * col_width, y + row * layout.px(21.0))
    };
    for (k, c) in curves.iter().enumerate() {
        let (x0, y0) = legend_pos(entry);
        let ym = y0 + layout.px(8.0);
        let style = stroke(PALETTE[k % PALETTE.len()], layout.scale);
        let seg = vec![(x0, ym), (x0 + layout.px(36.0), ym)];
        match dash_lengths(c.dash, layout.scale) {
            None => header.draw(&PathElement::new(seg, style))?,
            Some((d, g)) => header.draw(&DashedPathElement::new(seg, d, g, style))?,
        }
        header.draw_text(&c.label, &layout.font(15.0), (x0 + layout.px(44.0), y0))?;
        entry += 1;
    }
    if !data.is_empty() {
        let (x0, y0) = legend_pos(entry);
        let ym = y0 + layout.px(8.0);
        let xm = x0 + layout.px(18.0);
        header.draw(&PathElement::new(
            vec![(xm, ym - layout.px(7.0)), (xm, ym + layout.px(7.0))],
            BLACK.stroke_width(1),
        ))?;
        header.draw(&Circle::new((xm, ym), layout.px(3.2), BLACK.filled()))?;
        header.draw_text(
            &text.data_label,
            &layout.font(15.0),
            (x0 + layout.px(44.0), y0),
        )?;
    }

    // The four panels.
    let p = layout.panel as i32;
    let areas = panels_area.split_by_breakpoints([] as [i32; 0], [p, 2 * p, 3 * p]);
    let x_ticks: Vec<f64> = {
        let (a, b) = layout.x_range;
        let step = if b - a > 60.0 { 30.0 } else { 10.0 };
        let first = (a / step).ceil() as i64;
        let last = (b / step).floor() as i64;
        (first..=last).map(|k| k as f64 * step).collect()
    };
    for (i, (panel, area)) in PANELS.iter().zip(areas.iter()).enumerate() {
        let axis = panel_axis(*panel, curves, data);
        let last = i == PANELS.len() - 1;
        let x_spec = Ticked {
            inner: RangedCoordf64::from(layout.x_range.0..layout.x_range.1),
            ticks: x_ticks.clone(),
        };
        let mut builder = ChartBuilder::on(area);
        builder
            .margin_left(layout.px(8.0))
            .margin_right(right)
            .margin_top(layout.px(7.0))
            .margin_bottom(layout.px(if last { 0.0 } else { 7.0 }))
            .x_label_area_size(if last { layout.x_axis } else { 0 })
            .y_label_area_size(left - layout.px(8.0));
        if axis.log {
            let y_spec = Ticked {
                inner: LogCoord::from((axis.lo..axis.hi).log_scale()),
                ticks: axis.ticks.clone(),
            };
            let mut chart = builder.build_cartesian_2d(x_spec, y_spec)?;
            draw_panel(&mut chart, *panel, &axis, layout, curves, data, text, last)?;
        } else {
            let y_spec = Ticked {
                inner: RangedCoordf64::from(axis.lo..axis.hi),
                ticks: axis.ticks.clone(),
            };
            let mut chart = builder.build_cartesian_2d(x_spec, y_spec)?;
            draw_panel(&mut chart, *panel, &axis, layout, curves, data, text, last)?;
        }
    }

    // Caption.
    let mut y = layout.px(6.0);
    for line in &layout.caption_lines {
        footer.draw_text(line, &layout.font(13.5), (left - layout.px(60.0), y))?;
        y += layout.px(18.0);
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn draw_panel<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    panel: Panel,
    axis: &Axis,
    layout: &Layout,
    curves: &[Curve],
    data: &[DataPoint],
    text: &FigureText,
    last: bool,
) -> DrawResult<DB>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let grid = RGBColor(225, 225, 225);
    let x_fmt = |v: &f64| if last { tick_label(*v) } else { String::new() };
    let y_fmt = |v: &f64| {
        if axis.log {
            pow10_label(*v)
        } else {
            tick_label(*v)
        }
    };
    let y_label = panel.label(text);
    let mut mesh = chart.configure_mesh();
    mesh.bold_line_style(grid.stroke_width(1))
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.stroke_width(1))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(layout.font(15.0))
        .axis_desc_style(layout.font(16.5))
        .y_desc(y_label.as_str())
        .set_all_tick_mark_size(layout.px(4.0));
    let x_desc = text.angle_label.clone();
    if last {
        mesh.x_desc(x_desc.as_str());
    }
    mesh.draw()?;

    for (k, c) in curves.iter().enumerate() {
        let style = stroke(PALETTE[k % PALETTE.len()], layout.scale);
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .map(|(a, p)| (*a, panel.of_params(p)))
            .collect();
        for line in clipped_polylines(&pts, axis, panel == Panel::Eta) {
            match dash_lengths(c.dash, layout.scale) {
                None => {
                    chart.draw_series(std::iter::once(PathElement::new(line, style)))?;
                }
                Some((d, g)) => {
                    chart.draw_series(DashedLineSeries::new(line, d, g, style))?;
                }
            }
        }
    }

    let bar = BLACK.stroke_width(1);
    let r = layout.px(3.2);
    let cap = layout.px(6.0) as u32;
    for d in data {
        let Some(m) = panel.of_data(d) else { continue };
        if axis.log && m.value <= 0.0 {
            continue;
        }
        let v = m.value.clamp(axis.lo, axis.hi);
        if let Some(e) = m.err {
            let lo = (m.value - e).clamp(axis.lo, axis.hi);
            let hi = (m.value + e).clamp(axis.lo, axis.hi);
            chart.draw_series(std::iter::once(ErrorBar::new_vertical(
                d.angle, lo, v, hi, bar, cap,
            )))?;
        }
        chart.draw_series(std::iter::once(Circle::new(
            (d.angle, v),
            r,
            BLACK.filled(),
        )))?;
    }

    // A frame around the plotting area.
    let (x0, x1) = layout.x_range;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![
            (x0, axis.lo),
            (x1, axis.lo),
            (x1, axis.hi),
            (x0, axis.hi),
            (x0, axis.lo),
        ],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

/// One line of a [`LineChart`].
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// `(x, y)` points in order.
    pub points: Vec<(f64, f64)>,
    /// Line style.
    pub dash: Dash,
}

/// A single-panel chart of lines, for figures that are not scans of the four parameters
/// (the paper's Fig. 1).
#[derive(Clone, Debug, PartialEq)]
pub struct LineChart {
    /// Title and caption (the other fields of [`FigureText`] are not used).
    pub text: FigureText,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// Horizontal range and tick positions.
    pub x_axis: (f64, f64, Vec<f64>),
    /// Vertical range and tick positions.
    pub y_axis: (f64, f64, Vec<f64>),
    /// The lines.
    pub series: Vec<Series>,
}

/// Draws a [`LineChart`] to `out` (`.svg` or `.png`), written whole or not at all.
///
/// # Errors
/// A bad extension or an unwritable output.
pub fn draw_line_chart(chart: &LineChart, out: &Path) -> anyhow::Result<()> {
    let format = ImageFormat::of(out)?;
    register_font();
    let scale = match format {
        ImageFormat::Svg => 1.0,
        ImageFormat::Png => 2.5,
    };
    let px = |v: f64| (v * scale).round() as u32;
    let caption_lines = chart
        .text
        .caption
        .as_deref()
        .map(|c| wrap(c, 94))
        .unwrap_or_default();
    let entries = chart.series.len();
    let legend_columns = if entries > 3 { 2 } else { 1 };
    let header = px(if chart.text.title.is_some() {
        34.0
    } else {
        10.0
    } + 20.0 * entries.div_ceil(legend_columns) as f64
        + 6.0);
    let (width, plot_h) = (px(640.0), px(420.0));
    let footer = px(8.0 + 18.0 * caption_lines.len() as f64 + 6.0);
    let height = header + plot_h + footer;
    let draw = |root: DrawingArea<_, Shift>| -> anyhow::Result<()> {
        render_line_chart(
            &root,
            chart,
            scale,
            header,
            plot_h,
            legend_columns,
            &caption_lines,
        )
        .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
        root.present()
            .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))
    };
    let bytes = match format {
        ImageFormat::Svg => {
            let mut svg = String::new();
            draw(SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area())?;
            svg.into_bytes()
        }
        ImageFormat::Png => {
            let mut rgb = vec![0u8; width as usize * height as usize * 3];
            {
                let root =
                    BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
                render_line_chart(
                    &root,
                    chart,
                    scale,
                    header,
                    plot_h,
                    legend_columns,
                    &caption_lines,
                )
                .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
                root.present()
                    .map_err(|e| anyhow::anyhow!("drawing the figure: {e}"))?;
            }
            let (small, sw, sh) = downsample(&rgb, width, height);
            encode_png(&small, sw, sh)?
        }
    };
    write_atomically(out, &bytes)
}

#[allow(clippy::too_many_arguments)]
fn render_line_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &LineChart,
    scale: f64,
    header_h: u32,
    plot_h: u32,
    legend_columns: usize,
    caption_lines: &[String],
) -> DrawResult<DB> {
    let px = |v: f64| (v * scale).round() as i32;
    let font = |size: f64| TextStyle::from(("sans-serif", size * scale).into_font()).color(&BLACK);
    root.fill(&WHITE)?;
    let (header, rest) = root.split_vertically(header_h);
    let (plot, footer) = rest.split_vertically(plot_h);
    let left = px(80.0);
    let right = px(22.0);
    let mut y = px(8.0);
    if let Some(title) = &chart.text.title {
        header.draw_text(title, &font(19.0), (left, y))?;
        y += px(26.0);
    }
    let width = root.dim_in_pixel().0 as i32;
    let col_width = (width - left - right) / legend_columns as i32;
    for (k, s) in chart.series.iter().enumerate() {
        let (row, col) = ((k / legend_columns) as i32, (k % legend_columns) as i32);
        let (x0, y0) = (left + col * col_width, y + row * px(21.0));
        let ym = y0 + px(8.0);
        let style = stroke(PALETTE[k % PALETTE.len()], scale);
        let seg = vec![(x0, ym), (x0 + px(36.0), ym)];
        match dash_lengths(s.dash, scale) {
            None => header.draw(&PathElement::new(seg, style))?,
            Some((d, g)) => header.draw(&DashedPathElement::new(seg, d, g, style))?,
        }
        header.draw_text(&s.label, &font(15.0), (x0 + px(44.0), y0))?;
    }
    let (x_lo, x_hi, x_ticks) = chart.x_axis.clone();
    let (y_lo, y_hi, y_ticks) = chart.y_axis.clone();
    let y_axis = Axis {
        lo: y_lo,
        hi: y_hi,
        ticks: y_ticks.clone(),
        log: false,
    };
    let mut c = ChartBuilder::on(&plot)
        .margin_left(px(8.0))
        .margin_right(right)
        .margin_top(px(7.0))
        .x_label_area_size(px(46.0))
        .y_label_area_size(left - px(8.0))
        .build_cartesian_2d(
            Ticked {
                inner: RangedCoordf64::from(x_lo..x_hi),
                ticks: x_ticks,
            },
            Ticked {
                inner: RangedCoordf64::from(y_lo..y_hi),
                ticks: y_ticks,
            },
        )?;
    c.configure_mesh()
        .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.stroke_width(1))
        .label_style(font(15.0))
        .axis_desc_style(font(16.5))
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .set_all_tick_mark_size(px(4.0))
        .draw()?;
    for (k, s) in chart.series.iter().enumerate() {
        let style = stroke(PALETTE[k % PALETTE.len()], scale);
        for line in clipped_polylines(&s.points, &y_axis, false) {
            let line: Vec<(f64, f64)> = line
                .into_iter()
                .filter(|(x, _)| *x >= x_lo && *x <= x_hi)
                .collect();
            match dash_lengths(s.dash, scale) {
                None => {
                    c.draw_series(std::iter::once(PathElement::new(line, style)))?;
                }
                Some((d, g)) => {
                    c.draw_series(DashedLineSeries::new(line, d, g, style))?;
                }
            }
        }
    }
    c.draw_series(std::iter::once(PathElement::new(
        vec![
            (x_lo, y_lo),
            (x_hi, y_lo),
            (x_hi, y_hi),
            (x_lo, y_hi),
            (x_lo, y_lo),
        ],
        BLACK.stroke_width(1),
    )))?;
    let mut y = px(6.0);
    for line in caption_lines {
        footer.draw_text(line, &font(13.5), (left - px(50.0), y))?;
        y += px(18.0);
    }
    Ok(())
}

/// The measured points of `data` taken at incidence `theta_i` (degrees) in the plane of
/// incidence, as plotted quantities. Rows measured with another incident polarization than
/// `polarization` are left out, unless the full Mueller matrix is given there, from which
/// the quantities for `polarization` are computed (with first-order errors).
pub fn data_points(
    data: &MeasuredData,
    theta_i: f64,
    polarization: Polarization,
) -> Vec<DataPoint> {
    let mut out = Vec::new();
    for p in &data.points {
        let g = &p.row.geometry;
        let in_plane = g.phi_s.sin().abs() < 1e-9 || g.theta_s == 0.0;
        if !in_plane || (g.theta_i.to_degrees() - theta_i).abs() > 1e-6 {
            continue;
        }
        let find = |q: Quantity| {
            p.observations
                .iter()
                .find(|o| o.quantity == q)
                .map(|o| Measured {
                    value: o.value,
                    err: o.err,
                })
        };
        let mut point = DataPoint {
            angle: p.row.signed_theta_s(),
            ..DataPoint::default()
        };
        if p.polarization == polarization {
            point.brdf = find(Quantity::Brdf);
            point.dop = find(Quantity::Dop);
            point.docp = find(Quantity::Docp);
            point.eta = find(Quantity::Eta);
        }
        if point.brdf.is_none()
            && point.dop.is_none()
            && point.docp.is_none()
            && point.eta.is_none()
        {
            // Derive the four quantities from a full Mueller matrix, if there is one.
            let mut m = Mueller::zeros();
            let mut se = Mueller::zeros();
            let mut full = true;
            for r in 0..4 {
                for c in 0..4 {
                    match find(Quantity::Mueller(r, c)) {
                        Some(o) => {
                            m[(r, c)] = o.value;
                            se[(r, c)] = o.err.unwrap_or(0.0);
                        }
                        None => full = false,
                    }
                }
            }
            if !full {
                continue;
            }
            let e = polscat::Estimate {
                value: m,
                stderr: se,
            };
            let (s, s_se): (Stokes, Stokes) = e.stokes(&polarization.stokes());
            let v = PolarizationParameters::of(&s);
            let ve = PolarizationParameters::stderr_of(&s, &s_se);
            let has_err = se.iter().any(|x| *x > 0.0);
            let mk = |value: f64, err: f64| Measured {
                value,
                err: has_err.then_some(err),
            };
            point.brdf = Some(mk(v.brdf, ve.brdf));
            point.dop = Some(mk(v.dop, ve.dop));
            point.docp = Some(mk(v.docp, ve.docp));
            point.eta = Some(mk(v.eta, ve.eta));
        }
        out.push(point);
    }
    out.sort_by(|a, b| a.angle.total_cmp(&b.angle));
    out
}

/// The curve of `model` along the geometries `rows` (in parallel) for incident light
/// `s_in`, against the signed scattering angle of each row.
pub fn scan_curve(
    model: &polscat::Model,
    label: impl Into<String>,
    rows: &[polscat::data::GeometryRow],
    s_in: &Stokes,
) -> Curve {
    let geometries: Vec<_> = rows.iter().map(|r| r.geometry).collect();
    let points = model
        .estimate_many(&geometries)
        .iter()
        .zip(rows)
        .map(|(e, r)| {
            let (s, _) = e.stokes(s_in);
            (r.signed_theta_s(), PolarizationParameters::of(&s))
        })
        .collect();
    Curve::new(label, points)
}

/// Arguments of `polscat plot`.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// Model files (TOML); one curve each, labelled by file name.
    #[arg(required = true)]
    pub models: Vec<PathBuf>,
    /// Angle of incidence θi in degrees, in [0, 90).
    #[arg(long, allow_hyphen_values = true)]
    pub incidence: String,
    /// Signed in-plane scan of θs, START:STOP:STEP in degrees (negative = source side).
    #[arg(long, allow_hyphen_values = true)]
    pub scan: String,
    /// Incident polarization (s, p, 45, -45, R, L, unpolarized, or I,Q,U,V).
    #[arg(long, allow_hyphen_values = true, default_value = "45")]
    pub polarization: String,
    /// Measured data (CSV with theta_i,theta_s,phi_s and any of brdf, eta, dop, docp,
    /// m00 … m33, each with an optional _err column); points in the plane of incidence at
    /// the given incidence are drawn with error bars.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Keep only the data rows whose COLUMN equals VALUE (e.g. wavelength=0.633), for a
    /// file that holds several measurements; repeat to require several.
    #[arg(long = "where", value_name = "COLUMN=VALUE", requires = "data")]
    pub filters: Vec<String>,
    /// A title above the figure.
    #[arg(long)]
    pub title: Option<String>,
    /// Output figure, .svg or .png.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
}

/// The legend labels of model files: their file names, or the paths as given where two
/// names coincide.
fn labels(paths: &[PathBuf]) -> Vec<String> {
    let names: Vec<String> = paths
        .iter()
        .map(|p| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| p.display().to_string())
        })
        .collect();
    names
        .iter()
        .zip(paths)
        .map(|(n, p)| {
            if names.iter().filter(|m| *m == n).count() > 1 {
                p.display().to_string()
            } else {
                n.clone()
            }
        })
        .collect()
}

pub fn run(a: PlotArgs) -> anyhow::Result<()> {
    // Validate everything before computing anything.
    ImageFormat::of(&a.output)?;
    let pol: Polarization = a
        .polarization
        .parse()
        .map_err(|e| anyhow::anyhow!("--polarization: {e}"))?;
    let filters = a
        .filters
        .iter()
        .map(|f| {
            f.parse::<RowFilter>()
                .map_err(|e| anyhow::anyhow!("--where {e}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let rows = plan_geometries(Some(&a.incidence), Some(&a.scan), "0", None)?;
    let theta_i = rows[0].theta_i;
    let models = a
        .models
        .iter()
        .map(|p| load_model(p))
        .collect::<Result<Vec<_>, _>>()?;
    let data = match &a.data {
        Some(path) => {
            let d = read_measured_where(path, pol, &filters)?;
            let points = data_points(&d, theta_i, pol);
            if points.is_empty() {
                bail!(
                    "{}: no point at theta_i = {theta_i}° in the plane of incidence measured with polarization {pol} (or with a full Mueller matrix)",
                    path.display()
                );
            }
            points
        }
        None => Vec::new(),
    };
    let s_in = pol.stokes();
    let curves: Vec<Curve> = models
        .iter()
        .zip(labels(&a.models))
        .map(|(m, label)| scan_curve(m, label, &rows, &s_in))
        .collect();
    let all_transmission = models.iter().all(|m| m.mode() == Mode::Transmission);
    let text = FigureText {
        title: a.title.clone(),
        caption: Some(format!(
            "θi = {theta_i}°, incident polarization {pol}, in the plane of incidence (negative angles: source side)."
        )),
        brdf_label: if all_transmission {
            "BTDF (sr⁻¹)".into()
        } else {
            "BRDF (sr⁻¹)".into()
        },
        angle_label: if all_transmission {
            "transmission angle θt (deg)".into()
        } else {
            "scattering angle θs (deg)".into()
        },
        data_label: a
            .data
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "measured".into()),
    };
    draw_scan_figure(&curves, &data, &text, &a.output)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_leaving_a_log_axis_are_cut_at_its_edge() {
        let axis = Axis {
            lo: 1e-3,
            hi: 1.0,
            ticks: vec![],
            log: true,
        };
        let pts = [(0.0, 0.1), (1.0, 10.0), (2.0, 0.1), (3.0, 1e-6), (4.0, 0.0)];
        let lines = clipped_polylines(&pts, &axis, false);
        assert_eq!(lines.len(), 2, "{lines:?}");
        for l in &lines {
            for (_, v) in l {
                assert!(*v >= 1e-3 * (1.0 - 1e-12) && *v <= 1.0 + 1e-12, "{v}");
            }
        }
        // The first piece ends where 0.1 → 10 crosses 1 (halfway in log).
        assert!((lines[0].last().unwrap().0 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn eta_wraps_into_the_half_open_interval_and_breaks_the_curve() {
        assert_eq!(wrap_eta(95.0), -85.0);
        assert_eq!(wrap_eta(-90.0), 90.0);
        let axis = Axis {
            lo: -90.0,
            hi: 90.0,
            ticks: vec![],
            log: false,
        };
        let lines = clipped_polylines(
            &[(0.0, 85.0), (1.0, 89.0), (2.0, -89.0), (3.0, -80.0)],
            &axis,
            true,
        );
        assert_eq!(lines.len(), 2);
    }

    #[test]
    fn log_tick_labels_use_superscripts() {
        assert_eq!(pow10_label(1e-3), "10⁻³");
        assert_eq!(pow10_label(100.0), "10²");
        assert_eq!(tick_label(-0.5), "−0.5");
    }

    #[test]
    fn unknown_image_extensions_are_refused() {
        assert!(ImageFormat::of(Path::new("a.pdf")).is_err());
        assert_eq!(
            ImageFormat::of(Path::new("a.PNG")).unwrap(),
            ImageFormat::Png
        );
    }
}
