//! The two models the optimiser differentiates, each as a trained network or as the exact
//! function it approximates (for `--exact` and for training data):
//! - segment dynamics: from `(V, phi0, u_a, phi_u)` at a node to the UAV's displacement in the
//!   node's heading frame (forward, right), heading change and bank at `SUBSAMPLES` instants
//!   along the segment, and the airspeed at its end. Position and heading drop out (the
//!   kinematics are invariant to both), which keeps the network small.
//! - view: from the target's position in the UAV's heading frame `(forward, right)` and the
//!   bank to a smooth in-view score (a sigmoid of the camera angle's margin) and a wide score
//!   that still has a slope when the target is far out of view.
//!
//! The objective along a segment is the view network evaluated at the dynamics network's
//! sub-samples, so the whole objective comes from the networks and its gradient from their
//! Jacobians by the chain rule.

use nalgebra::{SMatrix, SVector};
use skylane_model::fixed_wing::{Camera, FwControl, FwLimits, FwState, view_angle};

use super::network::{Mlp, NetworkError};

/// Instants per segment at which the objective is sampled.
pub const SUBSAMPLES: usize = 4;
/// Outputs of the segment model: `(forward, right, dpsi, phi)` per sub-sample, then `V`.
pub const SEG_OUT: usize = 4 * SUBSAMPLES + 1;
/// Hidden units of the dynamics network.
pub const SEG_HIDDEN: usize = 32;
/// Hidden units of the view network.
pub const VIEW_HIDDEN: usize = 64;
/// Width of the sigmoid of the in-view score, radians.
pub const SHARP_WIDTH: f64 = 0.05;
/// The in-view score is one half this far inside the field of view, radians: the planner
/// aims a little inside the cone so that model errors do not cost coverage.
pub const SHARP_INSET: f64 = 0.08;
/// Width of the wide score's fall-off beyond the field of view, radians.
pub const WIDE_WIDTH: f64 = 0.7;

/// Input of the segment model: `(V, phi0, u_a, phi_u)`.
pub type SegIn = SVector<f64, 4>;
/// Output of the segment model.
pub type SegOut = SVector<f64, SEG_OUT>;
/// Input of the view model: `(forward, right, phi)`.
pub type ViewIn = SVector<f64, 3>;
/// Output of the view model: `(in-view score, wide score)`.
pub type ViewOut = SVector<f64, 2>;
/// The view model's scores and their Jacobian at one input.
pub type ViewEval = (ViewOut, SMatrix<f64, 2, 3>);
/// The dynamics network.
pub type SegmentNet = Mlp<4, SEG_HIDDEN, SEG_OUT>;
/// The view network.
pub type ViewNet = Mlp<3, VIEW_HIDDEN, 2>;

/// Segment dynamics with their Jacobian.
pub trait SegmentModel {
    /// Output and Jacobian at `x`.
    fn segment(&self, x: &SegIn) -> (SegOut, SMatrix<f64, SEG_OUT, 4>);
}

/// View scores with their gradient.
pub trait ViewModel {
    /// Scores and Jacobian at `x`.
    fn view(&self, x: &ViewIn) -> ViewEval;
    /// Scores and Jacobians at every input of `xs`, into the same index of `out` (as many as
    /// the shorter holds). The default calls [`ViewModel::view`] per input; the network
    /// overrides it with a batched pass.
    fn view_batch(&self, xs: &[ViewIn], out: &mut [ViewEval]) {
        for (x, o) in xs.iter().zip(out.iter_mut()) {
            *o = self.view(x);
        }
    }
}

impl SegmentModel for SegmentNet {
    fn segment(&self, x: &SegIn) -> (SegOut, SMatrix<f64, SEG_OUT, 4>) {
        self.forward_jacobian(x)
    }
}

impl ViewModel for ViewNet {
    fn view(&self, x: &ViewIn) -> ViewEval {
        self.forward_jacobian(x)
    }

    fn view_batch(&self, xs: &[ViewIn], out: &mut [ViewEval]) {
        self.forward_jacobian_batch(xs, out);
    }
}

/// The exact segment: the kinematics integrated over one segment.
#[derive(Debug, Clone, Copy)]
pub struct ExactSegment {
    /// Segment length, seconds.
    pub segment_s: f64,
    /// Airframe limits.
    pub limits: FwLimits,
}

impl ExactSegment {
    /// The exact output at `x`.
    pub fn eval(&self, x: &SegIn) -> SegOut {
        let mut s = FwState {
            x: 0.0,
            y: 0.0,
            v: x[0],
            psi: 0.0,
            phi: x[1],
        };
        let c = FwControl {
            accel: x[2],
            bank: x[3],
        };
        let h = self.segment_s / SUBSAMPLES as f64;
        let mut out = SegOut::zeros();
        for k in 0..SUBSAMPLES {
            s = s.step(c, &self.limits, h);
            out[4 * k] = s.x;
            out[4 * k + 1] = s.y;
            out[4 * k + 2] = s.psi;
            out[4 * k + 3] = s.phi;
        }
        out[SEG_OUT - 1] = s.v;
        out
    }
}

impl SegmentModel for ExactSegment {
    fn segment(&self, x: &SegIn) -> (SegOut, SMatrix<f64, SEG_OUT, 4>) {
        let steps = [1e-3, 1e-4, 1e-3, 1e-4];
        let mut j = SMatrix::<f64, SEG_OUT, 4>::zeros();
        for (c, h) in steps.iter().enumerate() {
            let mut e = SegIn::zeros();
            e[c] = *h;
            let d = (self.eval(&(x + e)) - self.eval(&(x - e))) / (2.0 * h);
            j.set_column(c, &d);
        }
        (self.eval(x), j)
    }
}

/// The exact view scores for a camera at a height above the target.
#[derive(Debug, Clone, Copy)]
pub struct ExactView {
    /// Camera.
    pub camera: Camera,
    /// Height above the target, metres.
    pub height: f64,
}

impl ExactView {
    /// The exact scores at `x`.
    pub fn eval(&self, x: &ViewIn) -> ViewOut {
        let angle = view_angle(self.camera.depression, 0.0, x[2], [x[0], x[1], self.height]);
        let margin = self.camera.half_fov - angle;
        let sharp = 1.0 / (1.0 + ((SHARP_INSET - margin) / SHARP_WIDTH).exp());
        let beyond = (-margin).max(0.0) / WIDE_WIDTH;
        ViewOut::new(sharp, (-0.5 * beyond * beyond).exp())
    }
}

impl ViewModel for ExactView {
    fn view(&self, x: &ViewIn) -> ViewEval {
        let steps = [1e-3, 1e-3, 1e-6];
        let mut j = SMatrix::<f64, 2, 3>::zeros();
        for (c, h) in steps.iter().enumerate() {
            let mut e = ViewIn::zeros();
            e[c] = *h;
            let d = (self.eval(&(x + e)) - self.eval(&(x - e))) / (2.0 * h);
            j.set_column(c, &d);
        }
        (self.eval(x), j)
    }
}

/// The trained networks shipped under `config/models/`, compiled in.
pub const SHIPPED_SEGMENT: &str = include_str!("../../config/models/segment.json");
/// See [`SHIPPED_SEGMENT`].
pub const SHIPPED_VIEW: &str = include_str!("../../config/models/view.json");

/// Both networks with what they were trained for.
#[derive(Debug, Clone)]
pub struct Networks {
    /// Segment dynamics.
    pub segment: SegmentNet,
    /// View scores.
    pub view: ViewNet,
    /// Segment length the dynamics network was trained for, seconds.
    pub segment_s: f64,
    /// Height above the target the view network was trained for, metres.
    pub height: f64,
}

impl Networks {
    /// Read both networks from their JSON texts.
    pub fn from_json(segment: &str, view: &str) -> Result<Self, NetworkError> {
        let (seg, seg_meta) = SegmentNet::from_json("segment", segment)?;
        let (view, view_meta) = ViewNet::from_json("view", view)?;
        let num = |v: &serde_json::Value, k: &'static str| {
            v[k].as_f64()
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or(NetworkError::NotFinite(k))
        };
        Ok(Networks {
            segment: seg,
            view,
            segment_s: num(&seg_meta, "segment_s")?,
            height: num(&view_meta, "height")?,
        })
    }

    /// The networks shipped with this build.
    pub fn shipped() -> Result<Self, NetworkError> {
        Self::from_json(SHIPPED_SEGMENT, SHIPPED_VIEW)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_segment_of_straight_flight() {
        let m = ExactSegment {
            segment_s: 2.0,
            limits: FwLimits::default(),
        };
        let y = m.eval(&SegIn::new(20.0, 0.0, 1.0, 0.0));
        // Forward 20 t + t²/2 at t = 2: 42 m; speed 22.
        assert!((y[4 * (SUBSAMPLES - 1)] - 42.0).abs() < 1e-9);
        assert!((y[SEG_OUT - 1] - 22.0).abs() < 1e-12);
    }

    #[test]
    fn exact_view_scores_on_and_off_the_boresight() {
        let v = ExactView {
            camera: Camera::default(),
            height: 100.0,
        };
        let on = v.eval(&ViewIn::new(0.0, 100.0 / 30f64.to_radians().tan(), 0.0));
        assert!(on[0] > 0.99 && on[1] == 1.0);
        let behind = v.eval(&ViewIn::new(0.0, -500.0, 0.0));
        assert!(behind[0] < 1e-6 && behind[1] < 0.1 && behind[1] > 0.0);
    }
}
