//! Tests of the interior-point solver's shortcuts: the unconstrained optimum and the last tick's active set.

use super::*;
use crate::geometry::Vec3;
use crate::mpc::condensed::{Condensed, Stacked};
use crate::mpc::program::Limits;

/// A fixed-wing's program around a steady 20 m/s flight along x, and an SPD Hessian.
fn problem() -> (SMatrix<f64, NDU, NDU>, Program) {
    let limits = Limits {
        a_max: 4.9,
        v_max: 35.7,
        v_min: 17.8,
        du_max: 4.9,
    };
    let c = Condensed::new(0.1);
    let mut prog = Program::new(&c, limits);
    let free = Stacked::from_fn(|i, _| if i % 6 == 3 { 20.0 } else { 0.0 });
    prog.update(
        &free,
        &Vec3::new(0.5, 0.0, 0.0),
        &Vec3::x(),
        20.0,
        &Vec3::zeros(),
        &Vec3::zeros(),
    );
    // Axes alike and uncoupled, as the controller's cost is (H = H̄ ⊗ I₃).
    let hess = SMatrix::<f64, NDU, NDU>::from_fn(|i, j| match (i % 3 == j % 3, i == j) {
        (_, true) => 2.0,
        (true, false) => 0.2 / (1.0 + (i / 3 + j / 3) as f64),
        _ => 0.0,
    });
    (hess, prog)
}

/// The cost's minimiser for linear term `lin`.
fn minimiser(hess: &SMatrix<f64, NDU, NDU>, lin: &Increments) -> Increments {
    -hess
        .cholesky()
        .map_or(Increments::zeros(), |c| c.solve(lin))
}

/// How far `x` is outside the program's cone (0 inside).
fn violation(prog: &Program, x: &Increments) -> f64 {
    let mut gx = Rows::zeros();
    prog.g_mul_into(x, &mut gx);
    (-min_eig(&(prog.h - gx))).max(0.0)
}

#[test]
fn a_feasible_unconstrained_optimum_is_the_answer_without_an_iteration() {
    let (hess, prog) = problem();
    let lin = Increments::from_fn(|i, _| 0.3 * ((i as f64) * 0.7).sin());
    let best = minimiser(&hess, &lin);
    assert!(
        violation(&prog, &best) == 0.0,
        "the test needs a feasible optimum"
    );
    let mut ipm = Ipm::new(&hess, 40, 1e-8);
    let mut out = Increments::zeros();
    assert!(ipm.solve(&hess, &prog, &lin, &best, &mut out).is_ok());
    assert!(ipm.last_unconstrained && ipm.last_iterations == 0);
    assert_eq!(out, best);
    // The Newton iterations, given a candidate that meets no constraint, find it too.
    let far = Increments::from_element(1e3);
    let mut newton = Increments::zeros();
    let mut cold = Ipm::new(&hess, 40, 1e-8);
    assert!(cold.solve(&hess, &prog, &lin, &far, &mut newton).is_ok());
    assert!(!cold.last_unconstrained && cold.last_iterations > 0);
    assert!((newton - best).amax() < 1e-4, "{}", (newton - best).amax());
}

#[test]
fn an_infeasible_unconstrained_optimum_is_not_taken() {
    let (hess, prog) = problem();
    // A pull of tens of m/s² along y: the minimiser breaks the acceleration cones.
    let lin = Increments::from_fn(|i, _| if i % 3 == 1 { -40.0 } else { 0.0 });
    let best = minimiser(&hess, &lin);
    assert!(violation(&prog, &best) > 1.0);
    let mut ipm = Ipm::new(&hess, 40, 1e-8);
    let mut out = Increments::zeros();
    assert!(ipm.solve(&hess, &prog, &lin, &best, &mut out).is_ok());
    assert!(!ipm.last_unconstrained && ipm.last_iterations > 0);
    assert!(violation(&prog, &out) < 1e-6, "{}", violation(&prog, &out));
    let cost = |x: &Increments| 0.5 * x.dot(&(hess * x)) + lin.dot(x);
    assert!(cost(&out) > cost(&best));
}

#[test]
fn a_tick_on_the_last_ones_active_set_is_settled_without_interior_point_iterations() {
    let (hess, prog) = problem();
    let lin = Increments::from_fn(|i, _| if i % 3 == 1 { -40.0 } else { 0.0 });
    let best = minimiser(&hess, &lin);
    let mut ipm = Ipm::new(&hess, 40, 1e-8);
    let mut first = Increments::zeros();
    assert!(ipm.solve(&hess, &prog, &lin, &best, &mut first).is_ok());
    assert!(!ipm.last_active_set && ipm.last_iterations > 0);
    // The same program again: the warm start is the first solution shifted a step.
    let mut again = Increments::zeros();
    assert!(ipm.solve(&hess, &prog, &lin, &best, &mut again).is_ok());
    assert!(ipm.last_active_set && ipm.last_iterations == 0);
    assert!((again - first).amax() < 1e-5, "{}", (again - first).amax());
    assert!(
        violation(&prog, &again) < 1e-6,
        "{}",
        violation(&prog, &again)
    );
}

#[test]
fn a_changed_active_set_is_found_by_dropping_and_adding_constraints() {
    let (hess, prog) = problem();
    let mut ipm = Ipm::new(&hess, 40, 1e-8);
    let mut out = Increments::zeros();
    for pull in [-40.0, -12.0, -25.0, 30.0] {
        let lin = Increments::from_fn(|i, _| if i % 3 == 1 { pull } else { 0.0 });
        let best = minimiser(&hess, &lin);
        assert!(ipm.solve(&hess, &prog, &lin, &best, &mut out).is_ok());
        let mut cold = Ipm::new(&hess, 40, 1e-8);
        let mut reference = Increments::zeros();
        let far = Increments::from_element(1e3);
        assert!(cold.solve(&hess, &prog, &lin, &far, &mut reference).is_ok());
        let e = (out - reference).amax();
        assert!(e < 1e-4, "pull {pull}: {e}");
        // The first needs the iterations (cold); the reversal changes every cone at once,
        // more than the shortcut tries, and is left to them; the others settle.
        if pull == -12.0 || pull == -25.0 {
            assert!(
                ipm.last_active_set,
                "pull {pull}: settled by the iterations"
            );
        }
    }
}
