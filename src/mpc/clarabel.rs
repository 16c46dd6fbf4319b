//! The tick's [`Program`] handed to Clarabel: built once, updated in place (q, b and, with a
//! minimum speed, the changing A entries). A is assembled column by column from the program's
//! structural pattern, so explicit zeros keep their slots; presolve and zero-dropping are off.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::SMatrix;

use super::MpcError;
use super::condensed::{Increments, NDU};
use super::program::{M, NL, NSOC, Program};

/// Solver bounds.
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    /// Iteration limit.
    pub max_iter: u32,
    /// Gap and feasibility tolerance.
    pub tolerance: f64,
    /// Time limit, seconds.
    pub time_limit: f64,
}

/// Clarabel with its in-place buffers.
pub struct ClarabelQp {
    solver: DefaultSolver<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    nzval: Vec<f64>,
    /// (row, col) of every stored entry of A, in CSC order.
    slots: Vec<(usize, usize)>,
    varying_a: bool,
    /// Iterations of the last solve.
    pub last_iterations: u32,
}

impl ClarabelQp {
    /// Builds the solver for `prog` with Hessian `h` (upper triangle used).
    pub fn new(
        prog: &Program,
        h: &SMatrix<f64, NDU, NDU>,
        varying_a: bool,
        bounds: Bounds,
    ) -> Result<Self, MpcError> {
        let (mut colptr, mut rowval, mut nzval, mut slots) =
            (vec![0usize], Vec::new(), Vec::new(), Vec::new());
        for col in 0..NDU {
            for r in 0..M {
                if prog.pattern[(r, col)] {
                    rowval.push(r);
                    nzval.push(prog.g[(r, col)]);
                    slots.push((r, col));
                }
            }
            colptr.push(nzval.len());
        }
        let a = CscMatrix::new(M, NDU, colptr, rowval, nzval.clone());
        let (mut pc, mut pr, mut pv) = (vec![0usize], Vec::new(), Vec::new());
        for col in 0..NDU {
            for r in 0..=col {
                pr.push(r);
                pv.push(h[(r, col)]);
            }
            pc.push(pv.len());
        }
        let p = CscMatrix::new(NDU, NDU, pc, pr, pv);
        let mut cones = vec![SupportedConeT::NonnegativeConeT(NL)];
        cones.extend((0..NSOC).map(|_| SupportedConeT::SecondOrderConeT(4)));
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(bounds.max_iter)
            .time_limit(bounds.time_limit)
            .tol_gap_abs(bounds.tolerance)
            .tol_gap_rel(bounds.tolerance)
            .tol_feas(bounds.tolerance)
            .build()
            .map_err(|e| MpcError::ClarabelSettings(e.to_string()))?;
        let q = vec![0.0; NDU];
        let b: Vec<f64> = prog.h.iter().copied().collect();
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| MpcError::ClarabelSetup(e.to_string()))?;
        Ok(ClarabelQp {
            solver,
            q,
            b,
            nzval,
            slots,
            varying_a,
            last_iterations: 0,
        })
    }

    /// Solves this tick's program with linear cost `lin`; writes ΔU to `out` on success.
    pub fn solve(
        &mut self,
        prog: &Program,
        lin: &Increments,
        out: &mut Increments,
    ) -> Result<(), SolverStatus> {
        self.q.copy_from_slice(lin.as_slice());
        self.b.copy_from_slice(prog.h.as_slice());
        if self.varying_a {
            for (v, &(r, c)) in self.nzval.iter_mut().zip(&self.slots) {
                *v = prog.g[(r, c)];
            }
        }
        let updated = self
            .solver
            .update_q(&self.q)
            .and_then(|_| self.solver.update_b(&self.b))
            .and_then(|_| {
                if self.varying_a {
                    self.solver.update_A(&self.nzval)
                } else {
                    Ok(())
                }
            });
        if updated.is_err() {
            return Err(SolverStatus::NumericalError);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        self.last_iterations = sol.iterations;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if sol.x.len() == NDU && sol.x.iter().all(|v| v.is_finite()) =>
            {
                out.as_mut_slice().copy_from_slice(&sol.x);
                Ok(())
            }
            SolverStatus::Solved | SolverStatus::AlmostSolved => Err(SolverStatus::NumericalError),
            other => Err(other),
        }
    }
}
