//! The colour figure of `polscat color --plot`: two strips of sRGB swatches, one swatch
//! per geometry — the colour as it is (a highlight brighter than the white clips to white)
//! and its chromaticity at one luminance (Y = 20, so the hue and saturation show even
//! where the light is bright) — above panels of L*, of a* and b*, and of the chromaticity
//! x, y against the signed scattering angle.

use super::panels::PALETTE;
use super::{image_bytes, DrawResult, Drawing, ImageFormat};
use plotters::coord::Shift;
use plotters::prelude::*;
use polscat::color::{ColorRow, Xyz};

/// A colour scan as drawn: a title and `(signed θs in degrees, colour)` in scan order.
pub struct ColorFigure<'a> {
    /// Title above the swatches.
    pub title: String,
    /// The rows, in scan order.
    pub rows: &'a [(f64, ColorRow)],
    /// 1 for SVG, 2.5 for PNG (drawn at twice 1.25× and averaged down).
    scale: f64,
}

impl<'a> ColorFigure<'a> {
    /// The figure of `rows` (signed angle and colour) under `title`, for `format`.
    pub fn new(title: String, rows: &'a [(f64, ColorRow)], format: ImageFormat) -> Self {
        let scale = match format {
            ImageFormat::Svg => 1.0,
            ImageFormat::Png => 2.5,
        };
        ColorFigure { title, rows, scale }
    }

    fn px(&self, v: f64) -> u32 {
        (v * self.scale).round() as u32
    }

    fn font(&self, size: f64) -> TextStyle<'static> {
        TextStyle::from(("sans-serif", size * self.scale).into_font()).color(&BLACK)
    }

    /// The horizontal range: the scan's angles, half a step wider on each side.
    fn x_range(&self) -> (f64, f64) {
        let xs: Vec<f64> = self.rows.iter().map(|(a, _)| *a).collect();
        let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let half = self.half_width();
        (lo - half, hi + half)
    }

    /// Half the spacing of neighbouring angles (the half-width of a swatch).
    fn half_width(&self) -> f64 {
        let mut xs: Vec<f64> = self.rows.iter().map(|(a, _)| *a).collect();
        xs.sort_by(f64::total_cmp);
        let gap = xs
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        if gap.is_finite() {
            gap / 2.0
        } else {
            1.0
        }
    }

    /// The bytes of the figure.
    pub fn image(&self, format: ImageFormat) -> anyhow::Result<Vec<u8>> {
        image_bytes(self, format)
    }
}

/// The 8-bit sRGB a swatch strip shows for a row.
type Swatch = dyn Fn(&ColorRow) -> [u8; 3];

/// One line panel: its label and series `(label, values per row)`.
type Panel = (&'static str, Vec<(&'static str, Vec<f64>)>);

impl Drawing for ColorFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (
            self.px(760.0),
            self.px(40.0 + 2.0 * 60.0 + 3.0 * 170.0 + 30.0),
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
        let (strips, panels) = rest.split_vertically(self.px(120.0));
        let (x0, x1) = self.x_range();
        let left = self.px(84.0);
        // The swatches line up with the panels' plotting areas (their 16 px margin and
        // 84 px labels).
        let right = self.px(20.0);
        let half = self.half_width();
        let (as_is, at_one_luminance) = strips.split_vertically(self.px(60.0));
        let swatches: [(&DrawingArea<DB, Shift>, &str, &Swatch); 2] = [
            (&as_is, "sRGB", &|r: &ColorRow| r.color.srgb.bytes()),
            (&at_one_luminance, "at Y = 20", &|r: &ColorRow| {
                let xyz = r.color.xyz;
                let k = if xyz.y > 0.0 { 20.0 / xyz.y } else { 0.0 };
                Xyz {
                    x: k * xyz.x,
                    y: k * xyz.y,
                    z: k * xyz.z,
                }
                .srgb()
                .bytes()
            }),
        ];
        for (area, label, rgb) in swatches {
            let mut chart = ChartBuilder::on(area)
                .margin_left(left + self.px(16.0))
                .margin_right(right)
                .margin_top(self.px(4.0))
                .margin_bottom(self.px(4.0))
                .build_cartesian_2d(x0..x1, 0.0..1.0)?;
            chart.draw_series(self.rows.iter().map(|(a, r)| {
                let [red, green, blue] = rgb(r);
                Rectangle::new(
                    [(a - half, 0.0), (a + half, 1.0)],
                    RGBColor(red, green, blue).filled(),
                )
            }))?;
            area.draw_text(
                label,
                &self.font(11.0),
                (self.px(8.0) as i32, self.px(24.0) as i32),
            )?;
        }

        let column = |f: &dyn Fn(&ColorRow) -> f64| -> Vec<f64> {
            self.rows.iter().map(|(_, r)| f(r)).collect()
        };
        let panels_data: [Panel; 3] = [
            ("L*", vec![("L*", column(&|r| r.color.lab.l))]),
            (
                "a*, b*",
                vec![
                    ("a*", column(&|r| r.color.lab.a)),
                    ("b*", column(&|r| r.color.lab.b)),
                ],
            ),
            (
                "x, y",
                vec![
                    ("x", column(&|r| r.color.chromaticity.0)),
                    ("y", column(&|r| r.color.chromaticity.1)),
                ],
            ),
        ];
        let areas = panels.split_evenly((3, 1));
        for (k, ((label, series), area)) in panels_data.iter().zip(&areas).enumerate() {
            let values: Vec<f64> = series
                .iter()
                .flat_map(|(_, v)| v.iter().cloned())
                .filter(|v| v.is_finite())
                .collect();
            let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let pad = ((hi - lo) * 0.08).max(1e-3 * hi.abs().max(1.0));
            let last = k + 1 == areas.len();
            let mut chart = ChartBuilder::on(area)
                .margin_left(self.px(16.0))
                .margin_right(right)
                .margin_top(self.px(6.0))
                .x_label_area_size(self.px(if last { 40.0 } else { 8.0 }))
                .y_label_area_size(left)
                .build_cartesian_2d(x0..x1, (lo - pad)..(hi + pad))?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(*label)
                .label_style(self.font(11.0))
                .axis_desc_style(self.font(12.0))
                .light_line_style(WHITE.mix(0.0))
                .bold_line_style(BLACK.mix(0.08));
            if last {
                mesh.x_desc("signed scattering angle θs (deg)");
            } else {
                mesh.x_label_formatter(&|_| String::new());
            }
            mesh.draw()?;
            for (s, (name, ys)) in series.iter().enumerate() {
                let color = PALETTE[s % PALETTE.len()];
                let points: Vec<(f64, f64)> = self
                    .rows
                    .iter()
                    .zip(ys)
                    .map(|((a, _), y)| (*a, *y))
                    .filter(|(_, y)| y.is_finite())
                    .collect();
                let style = ShapeStyle::from(&color).stroke_width(self.px(1.6));
                chart
                    .draw_series(LineSeries::new(points, style))?
                    .label(*name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
                    });
            }
            if series.len() > 1 {
                chart
                    .configure_series_labels()
                    .label_font(self.font(11.0))
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK.mix(0.3))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()?;
            }
        }
        Ok(())
    }
}
