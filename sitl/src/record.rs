//! Ground-truth recording: CSV, one row per vehicle per telemetry tick (50 Hz). A fixed-wing
//! run appends two columns: `heading` (radians from north toward east, in (-pi, pi]) and `bank`
//! (radians, right wing down positive); `ax,ay,az` are then the velocity change per second
//! (along-track plus centripetal acceleration).
//!
//! May import: `vehicle`. Never `core` or `run`, which feed it.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use skylane_model::fixed_wing::angle_diff;

use crate::vehicle::{Mode, SimVehicle};

/// A CSV recorder.
pub struct Recorder {
    out: BufWriter<File>,
    fixed_wing: bool,
}

impl Recorder {
    /// Creates `path` and writes the header (with `heading,bank` when `fixed_wing`).
    pub fn create(path: &Path, fixed_wing: bool) -> std::io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        write!(out, "t,sysid,x,y,z,vx,vy,vz,ax,ay,az,mode,armed,crashed")?;
        writeln!(out, "{}", if fixed_wing { ",heading,bank" } else { "" })?;
        Ok(Recorder { out, fixed_wing })
    }

    /// Appends one row for `v` at time `t`.
    pub fn row(&mut self, t: f64, v: &SimVehicle) -> std::io::Result<()> {
        let (p, w, a) = (v.state.pos, v.state.vel, v.acc);
        let mode = match v.mode {
            Mode::Hold | Mode::Brake => "hold",
            Mode::Offboard => "offboard",
            Mode::Land => "land",
        };
        write!(
            self.out,
            "{t:.3},{},{},{},{},{},{},{},{},{},{},{mode},{},{}",
            v.sysid,
            p.x,
            p.y,
            p.z,
            w.x,
            w.y,
            w.z,
            a.x,
            a.y,
            a.z,
            u8::from(v.armed),
            u8::from(v.crashed)
        )?;
        if self.fixed_wing {
            let (heading, bank) = v
                .fixed_wing
                .map_or((0.0, 0.0), |p| (angle_diff(p.state.psi, 0.0), p.state.phi));
            write!(self.out, ",{heading},{bank}")?;
        }
        writeln!(self.out)
    }

    /// Flushes buffered rows.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
