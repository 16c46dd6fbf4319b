//! The warm start: the last solution shifted one step (the first step of this tick's
//! horizon is the second of the last one's), and how far inside the cone it is pushed.

use super::super::condensed::{HU, Increments, NDU};
use super::super::program::NL;
use super::cone::Rows;

/// How far inside the cone a warm start is pushed ([`super::cone::push_inside`]): each block to `WARM_MU`
/// over its partner's size, within [`WARM_LOW`, `WARM_HIGH`]. Measured on the default city
/// flight's 2,000 fixed-wing ticks: 38 ticks at 5 or more iterations, 10 at 6 or more (p99 5,
/// mean 3.10), where a uniform margin of 0.2 on every block (CVXOPT's rule) gave 101 and 43
/// (p99 6, mean 3.16), 0.1 a p99 of 7; `WARM_MU` 0.7 or 2 gave 42 and 45 at 5 or more,
/// `WARM_HIGH` 0.2, 42; `WARM_LOW` binds only above 5e-4 (0.005: 65).
pub const WARM_MU: f64 = 1.0;
/// The least a block is pushed to (a guard against a huge partner; it does not bind here).
pub const WARM_LOW: f64 = 1e-4;
/// The most a block is pushed to (a block whose partner is about zero).
pub const WARM_HIGH: f64 = 0.3;

/// `v` with its per-step blocks moved one step earlier (the last kept): the previous tick's
/// solution as a guess for this one, whose first step is the previous second.
pub fn shift(x: &Increments) -> Increments {
    let mut out = *x;
    for i in 0..NDU - 3 {
        out[i] = x[i + 3];
    }
    for i in NDU - 3..NDU {
        out[i] = 0.0;
    }
    out
}

/// The duals' blocks shifted like [`shift`]: box rows by an increment, the minimum-speed
/// rows, speed cones and acceleration cones of steps 1..HU-1 by a step. The step-HU blocks
/// keep their own, as their successors are the held tail's (the step-HZ speed limit, the
/// control held from step HU on), whose multipliers sum over up to HZ-HU+1 steps: handed to a
/// single step they made the start's dual residual 13x larger on the climb. Measured on the
/// bench flight: ticks at 6 or more iterations 81 -> 43 of 2,000.
pub fn shift_duals(z: &Rows) -> Rows {
    let mut out = *z;
    for i in 0..NDU - 3 {
        out[i] = z[i + 3];
        out[NDU + i] = z[NDU + i + 3];
    }
    for r in 0..HU - 1 {
        out[2 * NDU + r] = z[2 * NDU + r + 1];
    }
    for k in (0..HU - 2).chain(HU..2 * HU - 2) {
        for d in 0..4 {
            out[NL + 4 * k + d] = z[NL + 4 * (k + 1) + d];
        }
    }
    out
}
