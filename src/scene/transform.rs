//! Object placement: scale, then rotate, then translate (`p' = T·R·S·p`), lengths in mm.
//!
//! Rotation convention: `rotate_deg = [α, β, γ]` are rotations in **degrees** about the fixed
//! scene axes x, then y, then z: `R = Rz(γ)·Ry(β)·Rx(α)`, each right-handed (counter-clockwise
//! looking down the axis toward the origin). Degrees are used only here, in the file format;
//! [`Transform::rotation`] returns the quaternion.
use glam::{DAffine3, DQuat, DVec3};

/// A similarity-plus-anisotropic-scale placement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Translation (mm), applied last.
    pub translate_mm: DVec3,
    /// Rotation angles in degrees about x, then y, then z (fixed axes).
    pub rotate_deg: DVec3,
    /// Scale factors along x, y, z (dimensionless, > 0), applied first.
    pub scale: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// No change.
    pub const IDENTITY: Self = Self {
        translate_mm: DVec3::ZERO,
        rotate_deg: DVec3::ZERO,
        scale: DVec3::ONE,
    };

    /// A pure translation.
    pub fn translation(translate_mm: DVec3) -> Self {
        Self {
            translate_mm,
            ..Self::IDENTITY
        }
    }

    /// The rotation `Rz(γ)·Ry(β)·Rx(α)`.
    pub fn rotation(&self) -> DQuat {
        let r = self.rotate_deg * (std::f64::consts::PI / 180.0);
        DQuat::from_rotation_z(r.z) * DQuat::from_rotation_y(r.y) * DQuat::from_rotation_x(r.x)
    }

    /// The affine map `T·R·S`.
    pub fn to_affine(&self) -> DAffine3 {
        DAffine3::from_scale_rotation_translation(self.scale, self.rotation(), self.translate_mm)
    }

    /// Checks that all numbers are finite and the scale positive; returns the offending field.
    pub fn validate(&self) -> Result<(), String> {
        if !self.translate_mm.is_finite() {
            return Err(format!("translate is not finite: {}", self.translate_mm));
        }
        if !self.rotate_deg.is_finite() {
            return Err(format!("rotate_deg is not finite: {}", self.rotate_deg));
        }
        if !self.scale.is_finite() || self.scale.min_element() <= 0.0 {
            return Err(format!("scale must be finite and > 0, got {}", self.scale));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_order_is_x_then_y_then_z() {
        // Rx(90°) maps +y to +z; then Rz(90°) leaves +z alone. The reverse order would give +z too,
        // so test +x: Rx leaves +x, Rz(90°) maps it to +y.
        let t = Transform {
            rotate_deg: DVec3::new(90.0, 0.0, 90.0),
            ..Transform::IDENTITY
        };
        let m = t.to_affine();
        assert!((m.transform_vector3(DVec3::X) - DVec3::Y).length() < 1e-12);
        // +y: Rx(90°) → +z, Rz(90°) keeps +z. (Rz first would give −x → −x.)
        assert!((m.transform_vector3(DVec3::Y) - DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn scale_before_translate() {
        let t = Transform {
            translate_mm: DVec3::new(0.0, 0.0, 600.0),
            scale: DVec3::splat(20.0),
            ..Transform::IDENTITY
        };
        let p = t.to_affine().transform_point3(DVec3::new(1.0, 0.0, 0.0));
        assert_eq!(p, DVec3::new(20.0, 0.0, 600.0));
    }
}
