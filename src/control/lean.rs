//! What a multicopter's lean tells: the thrust tilted with the body carries the horizontal
//! acceleration its autopilot commands. While the autopilot flies its own controller (its
//! take-off, a hold, a pilot's position mode) skylane does not know that command, but the
//! attitude shows it, so the air's push can be estimated there too and the estimate is ready
//! when skylane takes over (ARCHITECTURE.md, lower layer).
//!
//! Pure, no allocation.

use skylane_model::fixed_wing::G;

use crate::geometry::Vec3;

/// The steepest lean read as thrust, radians: beyond it the vehicle is not holding height on
/// its rotors (and the division by the cosine would blow the figure up).
pub const MAX_LEAN_RAD: f64 = 1.0;

/// An ATTITUDE: roll, pitch, yaw in radians (ZYX Euler angles of the body to north-east-down).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Attitude {
    /// Roll, right wing down positive.
    pub roll: f64,
    /// Pitch, nose up positive.
    pub pitch: f64,
    /// Yaw, radians from north toward east.
    pub yaw: f64,
}

impl Attitude {
    /// The horizontal acceleration (north, east; z 0, m/s²) of rotors' thrust along the body's
    /// negative z axis whose vertical part holds the vehicle's weight: `g` times the body z
    /// axis's horizontal part over its vertical one, turned by the yaw. `None` for a lean
    /// beyond [`MAX_LEAN_RAD`] or a non-finite angle.
    pub fn hover_thrust(&self) -> Option<Vec3> {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        let up = cp * cr;
        if !(up.is_finite() && sy.is_finite()) || up < MAX_LEAN_RAD.cos() {
            return None;
        }
        // The body z axis in north-east-down; the thrust points the other way.
        let z_north = cy * sp * cr + sy * sr;
        let z_east = sy * sp * cr - cy * sr;
        Some(Vec3::new(-G * z_north / up, -G * z_east / up, 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(roll: f64, pitch: f64, yaw: f64) -> Vec3 {
        Attitude { roll, pitch, yaw }.hover_thrust().unwrap()
    }

    #[test]
    fn level_is_no_thrust_and_a_lean_pushes_toward_its_low_side() {
        assert!(at(0.0, 0.0, 1.2).norm() < 1e-12);
        // Nose down facing north: north at g tan(pitch).
        let a = at(0.0, -0.2, 0.0);
        assert!(
            (a - Vec3::new(G * 0.2f64.tan(), 0.0, 0.0)).norm() < 1e-12,
            "{a:?}"
        );
        // Right wing down facing north: east.
        let a = at(0.2, 0.0, 0.0);
        assert!(
            (a - Vec3::new(0.0, G * 0.2f64.tan(), 0.0)).norm() < 1e-12,
            "{a:?}"
        );
        // The same nose-down lean facing east pushes east.
        let a = at(0.0, -0.2, std::f64::consts::FRAC_PI_2);
        assert!(
            (a - Vec3::new(0.0, G * 0.2f64.tan(), 0.0)).norm() < 1e-9,
            "{a:?}"
        );
    }

    #[test]
    fn a_lean_too_steep_to_hover_or_not_a_number_tells_nothing() {
        let steep = Attitude {
            roll: 1.1,
            ..Attitude::default()
        };
        assert_eq!(steep.hover_thrust(), None);
        let nan = Attitude {
            pitch: f64::NAN,
            ..Attitude::default()
        };
        assert_eq!(nan.hover_thrust(), None);
    }

    /// The SITL's multicopter leans as `skylane-sitl`'s telemetry does (roll asin(e / |f|),
    /// pitch atan2(-n, g + up)): read back, its thrust comes out.
    #[test]
    fn reads_back_the_thrust_a_lean_was_made_from() {
        let thrust = Vec3::new(1.5, -2.7, 0.0);
        let total = (thrust.x.powi(2) + thrust.y.powi(2) + G * G).sqrt();
        let roll = (thrust.y / total).asin();
        let pitch = (-thrust.x).atan2(G);
        let back = at(roll, pitch, 0.0);
        assert!((back - thrust).norm() < 1e-9, "{back:?}");
    }
}
