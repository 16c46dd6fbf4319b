//! Ground-truth recording: CSV, one row per vehicle per telemetry tick (50 Hz).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::vehicle::{Mode, SimVehicle};

/// A CSV recorder.
pub struct Recorder {
    out: BufWriter<File>,
}

impl Recorder {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        writeln!(out, "t,sysid,x,y,z,vx,vy,vz,ax,ay,az,mode,armed,crashed")?;
        Ok(Recorder { out })
    }

    /// Appends one row for `v` at time `t`.
    pub fn row(&mut self, t: f64, v: &SimVehicle) -> std::io::Result<()> {
        let (p, w, a) = (v.state.pos, v.state.vel, v.acc);
        let mode = match v.mode {
            Mode::Hold => "hold",
            Mode::Offboard => "offboard",
        };
        writeln!(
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
        )
    }

    /// Flushes buffered rows.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
