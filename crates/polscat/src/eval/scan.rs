//! A signed in-plane scan of the scattering angle, `START:STOP:STEP`, as typed on the
//! command line.

use crate::data::GeometryRow;
use crate::geometry::GeometryError;
use std::fmt;
use std::str::FromStr;

/// The most points a [`Scan`] may have.
pub const MAX_SCAN_POINTS: usize = 100_000_000;

/// A signed in-plane scan of `θs` in degrees, `START:STOP:STEP` (negative angles on the
/// source side), inclusive of STOP when it falls on the grid (to within 1e-9 of a step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scan {
    start: f64,
    stop: f64,
    step: f64,
    count: usize,
}

/// The error of a scan specification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// Not three fields.
    #[error("expected START:STOP:STEP in degrees, got '{0}'")]
    Syntax(String),
    /// A field that is not a finite number.
    #[error("{field}: '{text}' is not {what}")]
    Number {
        /// START, STOP or STEP.
        field: &'static str,
        /// The field as written.
        text: String,
        /// "a number" or "a finite number".
        what: &'static str,
    },
    /// A zero step.
    #[error("STEP must not be 0")]
    ZeroStep,
    /// A step of the wrong sign.
    #[error("STEP {step} goes away from STOP {stop} (START {start})")]
    Direction {
        /// START.
        start: f64,
        /// STOP.
        stop: f64,
        /// STEP.
        step: f64,
    },
    /// START or STOP beyond ±90°.
    #[error("{field} {value}° is outside [-90°, 90°]")]
    Range {
        /// START or STOP.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// More than [`MAX_SCAN_POINTS`] points.
    #[error("{0} points is too many")]
    TooMany(usize),
}

/// A finite number, or why `text` is not one; `field` names it in the error.
fn finite(field: &'static str, text: &str) -> Result<f64, ScanError> {
    let bad = |what| ScanError::Number {
        field,
        text: text.to_string(),
        what,
    };
    let x: f64 = text.trim().parse().map_err(|_| bad("a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(bad("a finite number"))
    }
}

impl Scan {
    /// The scan from `start` to `stop` by `step` (degrees).
    ///
    /// # Errors
    /// [`ScanError`] for a zero step or one pointing away from `stop`, an end beyond ±90°,
    /// or too many points.
    pub fn new(start: f64, stop: f64, step: f64) -> Result<Self, ScanError> {
        if step == 0.0 {
            return Err(ScanError::ZeroStep);
        }
        if (stop - start) * step < 0.0 {
            return Err(ScanError::Direction { start, stop, step });
        }
        for (field, value) in [("START", start), ("STOP", stop)] {
            if value.abs() > 90.0 {
                return Err(ScanError::Range { field, value });
            }
        }
        let count = ((stop - start) / step + 1e-9).floor() as usize + 1;
        if count > MAX_SCAN_POINTS {
            return Err(ScanError::TooMany(count));
        }
        Ok(Scan {
            start,
            stop,
            step,
            count,
        })
    }

    /// The number of angles.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether the scan has no angle (never: a scan holds at least START).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The signed scattering angles, degrees.
    pub fn angles(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        (0..self.count).map(|i| self.start + self.step * i as f64)
    }

    /// The geometries of the scan at incidence `theta_i` and azimuth `phi_s` (degrees).
    ///
    /// # Errors
    /// [`GeometryError`] for an incidence outside `[0°, 90°)` or a non-finite angle.
    pub fn rows(&self, theta_i: f64, phi_s: f64) -> Result<Vec<GeometryRow>, GeometryError> {
        self.angles()
            .map(|t| GeometryRow::from_degrees(theta_i, t, phi_s))
            .collect()
    }
}

impl FromStr for Scan {
    type Err = ScanError;
    fn from_str(text: &str) -> Result<Self, ScanError> {
        let parts: Vec<&str> = text.split(':').collect();
        let [start, stop, step] = parts[..] else {
            return Err(ScanError::Syntax(text.to_string()));
        };
        Scan::new(
            finite("START", start)?,
            finite("STOP", stop)?,
            finite("STEP", step)?,
        )
    }
}

impl fmt::Display for Scan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.start, self.stop, self.step)
    }
}
