//! The fleet's wind for the surveil planner: the mean of the fresh vehicles' own estimates
//! (WIND_COV, WIND), and the air mass's rollout carried back onto the ground. Pure.

use crate::control::WIND_MAX_AGE_S;
use crate::daemon::telemetry::Telemetry;
use crate::geometry::Vec3;
use crate::vehicle::State;

/// The horizontal wind (north, east, m/s) the `active` vehicles report at simulated `now`:
/// the mean of their fresh estimates, still air if none has one.
pub fn fleet_wind(vehicles: &[Telemetry], active: &[usize], now: f64) -> [f64; 2] {
    let fresh: Vec<Vec3> = active
        .iter()
        .filter_map(|&i| vehicles.get(i)?.wind)
        .filter(|(_, at)| now - at <= WIND_MAX_AGE_S)
        .map(|(w, _)| w)
        .collect();
    if fresh.is_empty() {
        return [0.0; 2];
    }
    let n = fresh.len() as f64;
    let sum = fresh.iter().fold(Vec3::zeros(), |a, w| a + w);
    [sum.x / n, sum.y / n]
}

/// A vehicle's state as the air mass sees it: its velocity less the wind.
pub fn through_the_air(state: &State, wind: [f64; 2]) -> State {
    State {
        pos: state.pos,
        vel: state.vel - Vec3::new(wind[0], wind[1], 0.0),
    }
}

/// Samples rolled out in the air mass from its coincidence with the ground (sample 0), `dt`
/// apart, carried onto the ground: the wind's drift added to each.
pub fn onto_the_ground(samples: &mut [State], wind: [f64; 2], dt: f64) {
    let w = Vec3::new(wind[0], wind[1], 0.0);
    for (j, s) in samples.iter_mut().enumerate() {
        s.pos += w * (dt * j as f64);
        s.vel += w;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fleet_wind_is_the_mean_of_the_fresh_estimates() {
        let mut a = Telemetry::default();
        let mut b = Telemetry::default();
        a.wind = Some((Vec3::new(8.0, 0.0, 0.0), 10.0));
        b.wind = Some((Vec3::new(6.0, 2.0, 0.0), 9.0));
        assert_eq!(fleet_wind(&[a, b], &[0, 1], 11.0), [7.0, 1.0]);
        // b's estimate is older than WIND_MAX_AGE_S by 20 s: a's alone.
        assert_eq!(fleet_wind(&[a, b], &[0, 1], 14.5), [8.0, 0.0]);
        assert_eq!(fleet_wind(&[a, b], &[], 11.0), [0.0, 0.0]);
    }

    #[test]
    fn an_air_track_carried_onto_the_ground_drifts_with_the_wind() {
        let s = State {
            pos: Vec3::new(0.0, 0.0, 100.0),
            vel: Vec3::new(22.0, 0.0, 0.0),
        };
        let air = through_the_air(&s, [8.0, 0.0]);
        assert_eq!(air.vel, Vec3::new(14.0, 0.0, 0.0));
        let mut track = vec![air, air, air];
        onto_the_ground(&mut track, [8.0, 0.0], 0.5);
        assert_eq!(track[2].pos, Vec3::new(8.0, 0.0, 100.0));
        assert_eq!(track[1].vel, s.vel);
    }
}
