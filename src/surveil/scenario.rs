//! A surveillance scenario: the fleet's start, the ground target (stationary or moving at a
//! constant velocity), the no-fly zones at the fleet's altitude, and the airframe and camera.

use skylane_model::fixed_wing::{Camera, FwLimits, FwState};
use skylane_model::geometry::Aabb;
use skylane_model::world::World;

/// Default flight altitude above the target's ground, metres.
pub const DEFAULT_ALTITUDE: f64 = 100.0;
/// Smallest allowed distance between two UAVs, metres.
pub const MIN_SEPARATION: f64 = 30.0;

/// A no-fly zone cut at the fleet's altitude: a north/east rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    /// South-west corner (north, east), metres.
    pub min: [f64; 2],
    /// North-east corner (north, east), metres.
    pub max: [f64; 2],
}

impl Zone {
    /// Signed distance from `(x, y)` to the rectangle: positive outside, negative inside, with
    /// its gradient.
    pub fn signed_distance(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let cx = 0.5 * (self.min[0] + self.max[0]);
        let cy = 0.5 * (self.min[1] + self.max[1]);
        let hx = 0.5 * (self.max[0] - self.min[0]);
        let hy = 0.5 * (self.max[1] - self.min[1]);
        let (dx, dy) = ((x - cx).abs() - hx, (y - cy).abs() - hy);
        let (sx, sy) = ((x - cx).signum(), (y - cy).signum());
        if dx > 0.0 || dy > 0.0 {
            let (ox, oy) = (dx.max(0.0), dy.max(0.0));
            let d = ox.hypot(oy);
            (d, [sx * ox / d, sy * oy / d])
        } else if dx > dy {
            (dx, [sx, 0.0])
        } else {
            (dy, [0.0, sy])
        }
    }

    /// True when `(x, y)` is inside (or on the edge of) the rectangle.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.min[0]..=self.max[0]).contains(&x) && (self.min[1]..=self.max[1]).contains(&y)
    }
}

/// Everything that defines one surveillance run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Start state of each UAV.
    pub starts: Vec<FwState>,
    /// Target position at t = 0 (north, east), metres, on the ground.
    pub target: [f64; 2],
    /// Target velocity (north, east), m/s.
    pub target_velocity: [f64; 2],
    /// Flight altitude above the target's ground, metres.
    pub altitude: f64,
    /// No-fly zones that reach the flight altitude.
    pub zones: Vec<Zone>,
    /// The zones' velocity in this scenario's frame (north, east), m/s: zero on the ground,
    /// minus the wind seen from the air ([`Scenario::seen_from_the_air`]).
    pub zone_drift: [f64; 2],
    /// The wind (north, east), m/s: the ground track is the airspeed plus it.
    pub wind: [f64; 2],
    /// Airframe limits.
    pub limits: FwLimits,
    /// Camera.
    pub camera: Camera,
}

impl Scenario {
    /// The default start for `m` UAVs: UAV i at x = -800 m, y = -300 + 600 i m,
    /// heading north at 22 m/s, level.
    pub fn default_starts(m: usize) -> Vec<FwState> {
        (0..m)
            .map(|i| FwState {
                x: -800.0,
                y: -300.0 + 600.0 * i as f64,
                v: 22.0,
                psi: 0.0,
                phi: 0.0,
            })
            .collect()
    }

    /// A scenario with the default start for `m` UAVs, the target, and the world's no-fly
    /// zones that reach `altitude`.
    pub fn new(m: usize, target: [f64; 2], target_velocity: [f64; 2], world: &World) -> Self {
        Scenario {
            starts: Self::default_starts(m),
            target,
            target_velocity,
            altitude: DEFAULT_ALTITUDE,
            zones: zones_at(world, DEFAULT_ALTITUDE),
            zone_drift: [0.0; 2],
            wind: [0.0; 2],
            limits: FwLimits::default(),
            camera: Camera::default(),
        }
    }

    /// Target position at time `t`.
    pub fn target_at(&self, t: f64) -> [f64; 2] {
        [
            self.target[0] + self.target_velocity[0] * t,
            self.target[1] + self.target_velocity[1] * t,
        ]
    }

    /// The scenario as a planner in the air mass sees it from time `t` on: positions as on
    /// the ground at `t`, the UAVs flying their calm kinematics, the target moving at its
    /// velocity less the wind and the zones drifting against it. Plans are sequences of
    /// airspeed and bank commands, the same in either frame, so a planner of calm air plans
    /// for the wind unchanged.
    pub fn seen_from_the_air(&self, t: f64) -> Scenario {
        let [wn, we] = self.wind;
        Scenario {
            target: [self.target[0] + wn * t, self.target[1] + we * t],
            target_velocity: [self.target_velocity[0] - wn, self.target_velocity[1] - we],
            zone_drift: [self.zone_drift[0] - wn, self.zone_drift[1] - we],
            wind: [0.0; 2],
            ..self.clone()
        }
    }

    /// True when UAV state `s` sees the target at time `t`.
    pub fn sees(&self, s: &FwState, t: f64) -> bool {
        let [tx, ty] = self.target_at(t);
        self.camera.sees(s, self.altitude, tx, ty)
    }
}

/// The no-fly zones of `world` that reach altitude `z`, as rectangles.
pub fn zones_at(world: &World, z: f64) -> Vec<Zone> {
    world
        .no_fly_zones
        .iter()
        .map(|o| o.bounds)
        .filter(|b: &Aabb| b.min.z <= z && z <= b.max.z)
        .map(|b| Zone {
            min: [b.min.x, b.min.y],
            max: [b.max.x, b.max.y],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distance_outside_inside_and_gradient() {
        let z = Zone {
            min: [-10.0, -10.0],
            max: [10.0, 10.0],
        };
        let (d, g) = z.signed_distance(13.0, 14.0);
        assert!((d - 5.0).abs() < 1e-12 && (g[0] - 0.6).abs() < 1e-12);
        let (d, g) = z.signed_distance(0.0, 8.0);
        assert!((d + 2.0).abs() < 1e-12 && g == [0.0, 1.0]);
        assert!(z.contains(10.0, 0.0) && !z.contains(10.1, 0.0));
    }

    #[test]
    fn from_the_air_the_target_is_where_it_is_now_and_moves_against_the_wind() {
        let mut sc = Scenario::new(2, [100.0, 50.0], [4.6, 0.0], &World::from_boxes(0.0, []));
        sc.wind = [8.0, -2.0];
        let air = sc.seen_from_the_air(30.0);
        assert_eq!(air.target_at(30.0), sc.target_at(30.0));
        assert_eq!(air.target_velocity, [4.6 - 8.0, 2.0]);
        assert_eq!((air.zone_drift, air.wind), ([-8.0, 2.0], [0.0, 0.0]));
    }

    #[test]
    fn default_start_matches_the_contract() {
        let s = Scenario::default_starts(3);
        assert_eq!(
            (s[2].x, s[2].y, s[2].v, s[2].psi),
            (-800.0, 900.0, 22.0, 0.0)
        );
    }
}
