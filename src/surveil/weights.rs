//! The weights of the horizon objective's terms.

/// Weights of the objective's terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Weight of the wide score (per UAV, per second).
    pub wide: f64,
    /// Penalty per second at a full margin's depth inside a no-fly zone's margin.
    pub zone: f64,
    /// Margin kept from no-fly zones, metres.
    pub zone_margin: f64,
    /// Penalty per second at zero distance between two UAVs.
    pub separation: f64,
    /// Distance below which separation is penalised, metres.
    pub separation_goal: f64,
    /// Penalty on squared normalised acceleration and bank changes, per segment.
    pub effort: f64,
    /// Penalty per second at one leash length beyond the leash from the target.
    pub leash: f64,
    /// Distance from the target beyond which a UAV is pulled back, metres.
    pub leash_m: f64,
    /// [`Weights::leash`] while the orbiters have not yet had the target in view: then the
    /// free UAVs alone can see it, and a view now is worth more than closing in.
    pub approach_leash: f64,
    /// [`Weights::leash_m`] while the orbiters have not yet had the target in view.
    pub approach_leash_m: f64,
}

impl Weights {
    /// These weights with the approach's leash in place of the settled one.
    pub fn approaching(self) -> Weights {
        Weights {
            leash: self.approach_leash,
            leash_m: self.approach_leash_m,
            ..self
        }
    }
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            wide: 0.1,
            zone: 60.0,
            zone_margin: 40.0,
            separation: 60.0,
            separation_goal: 80.0,
            effort: 0.02,
            leash: 1.0,
            leash_m: 500.0,
            approach_leash: 0.2,
            approach_leash_m: 700.0,
        }
    }
}
