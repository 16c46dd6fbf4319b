//! The receive side of one byte-stream connection (a TCP client or server, a serial line):
//! a read buffer and the connection's own [`Framer`], turning each read into the whole frames
//! it completed and the losses of synchronisation it found ([`Cut`]), and telling at the end
//! whether the stream stopped inside a frame (one more bad frame). Both links count a resync
//! and a frame cut short as one bad frame each; where they count it (the daemon's
//! `bad_frames`, the SITL's `LinkStats::resyncs`) is theirs.
//!
//! Pure bytes, no I/O: the daemon reads into [`Cutter::buf`] through tokio, the SITL through a
//! blocking read. Imports only [`super::framing`].

use super::framing::Framer;

/// Bytes asked for per read (well below the daemon's 64 KiB receive buffer, which one cut
/// fills at most: one read plus one unfinished frame).
pub const READ_SIZE: usize = 4096;

/// What one read of a connection gave.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Cut {
    /// Whole, CRC-valid frames, back to back.
    pub frames: Vec<u8>,
    /// How many frames.
    pub count: u64,
    /// Losses of synchronisation that began in this read (garbage skipped), each a bad frame.
    pub resyncs: u64,
}

/// One connection's read buffer and framing state.
#[derive(Debug, Clone)]
pub struct Cutter {
    framer: Framer,
    buf: Vec<u8>,
}

impl Cutter {
    /// A fresh connection, checking CRCs with `extra_crc` (the dialect's
    /// `MavMessage::extra_crc`).
    pub fn new(extra_crc: fn(u32) -> u8) -> Cutter {
        Cutter {
            framer: Framer::new(extra_crc),
            buf: vec![0u8; READ_SIZE],
        }
    }

    /// Where the next read goes ([`READ_SIZE`] bytes).
    pub fn buf(&mut self) -> &mut [u8] {
        &mut self.buf
    }

    /// Cuts the `n` bytes the last read put in [`Cutter::buf`] (0: a read that timed out).
    pub fn cut(&mut self, n: usize) -> Cut {
        let mut frames = Vec::new();
        let p = self.framer.push(&self.buf[..n], &mut frames);
        Cut {
            frames,
            count: p.frames,
            resyncs: p.resyncs,
        }
    }

    /// Whether the stream, ending now, stopped inside a frame (counted as one bad frame).
    pub fn cut_short(&self) -> bool {
        self.framer.pending() > 0
    }
}

#[cfg(test)]
mod tests {
    use super::super::framing::heartbeat;
    use super::*;

    fn extra(_: u32) -> u8 {
        50
    }

    #[test]
    fn reads_come_out_as_whole_frames_with_each_garbage_run_counted_once() {
        let f = heartbeat(3);
        let sent = [&[0x55, 0x00][..], &f, &f[..5]].concat();
        let mut c = Cutter::new(extra);
        let mut got = Vec::new();
        let mut resyncs = 0;
        for piece in sent.chunks(7) {
            c.buf()[..piece.len()].copy_from_slice(piece);
            let cut = c.cut(piece.len());
            got.extend(cut.frames);
            resyncs += cut.resyncs;
        }
        assert_eq!((got, resyncs), (f, 1));
        assert_eq!(c.cut(0), Cut::default(), "a read that timed out");
        assert!(c.cut_short(), "the stream ended inside the second frame");
    }
}
