//! Image sensor: pixel grid, pitch and presets.
//!
//! Sensor frame: origin at the sensor centre, x to the right and y up when looking from the lens toward
//! the sensor (along +z of the lens frame), z = 0 on the sensor plane. Pixel (col, row) has its centre at
//! x = (col + 0.5 − width_px / 2) · s_px, y = (height_px / 2 − row − 0.5) · s_px; row 0 is the top row
//! of the stored image.
use serde::{Deserialize, Serialize};

use super::CameraError;

/// A rectangular pixel sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sensor {
    /// Number of pixel columns.
    pub width_px: u32,
    /// Number of pixel rows.
    pub height_px: u32,
    /// Pixel pitch s_px (the paper's pixel size), mm.
    pub s_px_mm: f64,
}

/// Named sensor formats.
pub const SENSOR_PRESETS: &[(&str, Sensor, &str)] = &[
    (
        "paper",
        Sensor { width_px: 1161, height_px: 1161, s_px_mm: 0.020 },
        "the paper's 23.22 mm square sensor: 1161 × 1161 px of 20 µm (129 microlenses × 9 px)",
    ),
    (
        "paper-small",
        Sensor { width_px: 387, height_px: 387, s_px_mm: 0.020 },
        "a third of the paper's sensor side: 7.74 mm, 387 × 387 px of 20 µm (43 microlenses × 9 px)",
    ),
    (
        "full-frame",
        Sensor { width_px: 6000, height_px: 4000, s_px_mm: 0.006 },
        "36 × 24 mm, 6000 × 4000 px of 6 µm",
    ),
    (
        "aps-c",
        Sensor { width_px: 6000, height_px: 4000, s_px_mm: 0.0039 },
        "23.4 × 15.6 mm, 6000 × 4000 px of 3.9 µm",
    ),
    (
        "imx264",
        Sensor { width_px: 2448, height_px: 2048, s_px_mm: 0.00345 },
        "2/3\" small-pixel machine-vision format (as the Sony IMX264): 8.45 × 7.07 mm, 2448 × 2048 px of 3.45 µm",
    ),
];

impl Sensor {
    /// Creates a sensor, rejecting empty grids and non-positive or non-finite pitch.
    pub fn new(width_px: u32, height_px: u32, s_px_mm: f64) -> Result<Self, CameraError> {
        let sensor = Self {
            width_px,
            height_px,
            s_px_mm,
        };
        sensor.validate()?;
        Ok(sensor)
    }

    /// Looks up a preset by name (see [`SENSOR_PRESETS`]).
    pub fn preset(name: &str) -> Result<Self, CameraError> {
        SENSOR_PRESETS
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|(_, s, _)| *s)
            .ok_or_else(|| CameraError::UnknownSensor {
                name: name.to_string(),
                known: SENSOR_PRESETS
                    .iter()
                    .map(|(n, _, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Checks that the grid is non-empty and the pitch positive and finite.
    pub fn validate(&self) -> Result<(), CameraError> {
        if self.width_px == 0 || self.height_px == 0 {
            return Err(CameraError::Invalid {
                field: "sensor.width_px/height_px".into(),
                reason: format!(
                    "sensor has zero pixels ({} × {})",
                    self.width_px, self.height_px
                ),
            });
        }
        if !(self.s_px_mm.is_finite() && self.s_px_mm > 0.0) {
            return Err(CameraError::Invalid {
                field: "sensor.s_px_mm".into(),
                reason: format!(
                    "pixel pitch must be positive and finite, got {}",
                    self.s_px_mm
                ),
            });
        }
        Ok(())
    }

    /// Sensor width in mm.
    pub fn width_mm(&self) -> f64 {
        f64::from(self.width_px) * self.s_px_mm
    }

    /// Sensor height in mm.
    pub fn height_mm(&self) -> f64 {
        f64::from(self.height_px) * self.s_px_mm
    }

    /// Half of the sensor diagonal in mm (the default field for aperture sizing).
    pub fn half_diagonal_mm(&self) -> f64 {
        0.5 * self.width_mm().hypot(self.height_mm())
    }

    /// Sensor-frame position (x, y) in mm of a point given in continuous pixel coordinates
    /// (col, row), where (0, 0) is the top-left corner of the top-left pixel.
    pub fn position_mm(&self, col: f64, row: f64) -> (f64, f64) {
        (
            (col - 0.5 * f64::from(self.width_px)) * self.s_px_mm,
            (0.5 * f64::from(self.height_px) - row) * self.s_px_mm,
        )
    }

    /// Inverse of [`Sensor::position_mm`]: continuous pixel coordinates of a sensor-frame point.
    pub fn pixel_coords(&self, x_mm: f64, y_mm: f64) -> (f64, f64) {
        (
            x_mm / self.s_px_mm + 0.5 * f64::from(self.width_px),
            0.5 * f64::from(self.height_px) - y_mm / self.s_px_mm,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_sensor_is_23_22_mm() {
        let s = Sensor::preset("paper").unwrap();
        assert!((s.width_mm() - 23.22).abs() < 1e-12);
        assert!((s.half_diagonal_mm() - 23.22 / 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn pixel_coordinates_round_trip() {
        let s = Sensor::new(7, 5, 0.01).unwrap();
        // Centre of the top-left pixel.
        let (x, y) = s.position_mm(0.5, 0.5);
        assert!((x + 0.03).abs() < 1e-15 && (y - 0.02).abs() < 1e-15);
        let (c, r) = s.pixel_coords(x, y);
        assert!((c - 0.5).abs() < 1e-12 && (r - 0.5).abs() < 1e-12);
    }

    #[test]
    fn rejects_zero_pixels_and_bad_pitch() {
        assert!(Sensor::new(0, 10, 0.01).is_err());
        assert!(Sensor::new(10, 10, f64::NAN).is_err());
        assert!(Sensor::preset("nope")
            .unwrap_err()
            .to_string()
            .contains("paper"));
    }
}
