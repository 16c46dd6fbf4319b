//! MAVLink framing of a byte stream (TCP, serial), shared by the daemon's and the SITL's
//! stream links (through [`super::stream::Cutter`]). A datagram holds whole frames; a stream does not: a frame may arrive in
//! pieces, two may arrive in one read, and a serial line adds noise. [`Framer`] keeps the
//! bytes of one connection and hands out only complete frames whose CRC is right.
//!
//! Pure bytes: no I/O, no clock, no `mavlink` dependency (the caller passes its dialect's
//! CRC_EXTRA lookup, `MavMessage::extra_crc`). A frame starts at a magic byte (0xFD for
//! MAVLink 2, 0xFE for MAVLink 1: passed on, so that the decoder counts it as today) and its
//! length follows from the length byte: MAVLink 2 is a 10-byte header, the payload, a 2-byte
//! CRC and 13 signature bytes if `incompat_flags & 0x01`. A candidate whose CRC fails, or that
//! sets an incompatibility flag other than "signed", is retried from its second byte, so a
//! magic byte inside garbage never swallows the real frame behind it. The buffer never holds
//! more than one frame's worth of bytes after a push. Imports nothing.

/// The first byte of a MAVLink 2 frame.
pub const MAGIC_V2: u8 = 0xFD;
/// The first byte of a MAVLink 1 frame.
pub const MAGIC_V1: u8 = 0xFE;
/// The longest MAVLink 2 frame: header 10, payload 255, CRC 2, signature 13.
pub const MAX_FRAME: usize = 280;
/// The MAVLink 2 incompatibility flag "signed" (13 signature bytes follow the CRC).
pub const FLAG_SIGNED: u8 = 0x01;
/// Length of a MAVLink 2 signature.
const SIGNATURE_LEN: usize = 13;

/// What one [`Framer::push`] found.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Pushed {
    /// Complete, CRC-valid frames appended to the output.
    pub frames: u64,
    /// Bytes thrown away (garbage, or candidates that failed their CRC).
    pub skipped_bytes: u64,
    /// Runs of skipped bytes that began in this push (one per loss of synchronisation: the
    /// number the links count as bad frames).
    pub resyncs: u64,
}

/// The receive buffer of one stream connection.
#[derive(Debug, Clone)]
pub struct Framer {
    buf: Vec<u8>,
    extra_crc: fn(u32) -> u8,
    skipping: bool,
}

/// What the bytes at the start of the buffer are.
enum Candidate {
    /// A valid frame of this many bytes.
    Frame(usize),
    /// Possibly a frame; more bytes are needed to tell.
    Incomplete,
    /// Not a frame starting here.
    Reject,
}

impl Framer {
    /// An empty buffer checking CRCs with `extra_crc` (the dialect's CRC_EXTRA by message id).
    pub fn new(extra_crc: fn(u32) -> u8) -> Framer {
        Framer {
            buf: Vec::with_capacity(2 * MAX_FRAME),
            extra_crc,
            skipping: false,
        }
    }

    /// Appends `bytes` and moves every complete frame now in the buffer to the end of
    /// `frames`, byte for byte; the start of an unfinished frame is kept for the next push.
    pub fn push(&mut self, bytes: &[u8], frames: &mut Vec<u8>) -> Pushed {
        self.buf.extend_from_slice(bytes);
        let mut p = Pushed::default();
        let mut at = 0;
        while at < self.buf.len() {
            let rest = &self.buf[at..];
            let skip = match rest.iter().position(|&b| b == MAGIC_V2 || b == MAGIC_V1) {
                None => rest.len(),
                Some(0) => match candidate(rest, self.extra_crc) {
                    Candidate::Frame(len) => {
                        frames.extend_from_slice(&rest[..len]);
                        at += len;
                        p.frames += 1;
                        self.skipping = false;
                        continue;
                    }
                    Candidate::Incomplete => break,
                    Candidate::Reject => 1,
                },
                Some(garbage) => garbage,
            };
            at += skip;
            p.skipped_bytes += skip as u64;
            if !self.skipping {
                self.skipping = true;
                p.resyncs += 1;
            }
        }
        self.buf.drain(..at);
        p
    }

    /// Bytes held back as the start of an unfinished frame (lost if the connection ends).
    pub fn pending(&self) -> usize {
        self.buf.len()
    }
}

/// Looks at the frame that may start at `rest[0]` (a magic byte).
fn candidate(rest: &[u8], extra_crc: fn(u32) -> u8) -> Candidate {
    let Some(&len) = rest.get(1) else {
        return Candidate::Incomplete;
    };
    let len = usize::from(len);
    let (header, total, id) = if rest[0] == MAGIC_V2 {
        let Some(&flags) = rest.get(2) else {
            return Candidate::Incomplete;
        };
        if flags & !FLAG_SIGNED != 0 {
            return Candidate::Reject;
        }
        let signature = if flags & FLAG_SIGNED != 0 {
            SIGNATURE_LEN
        } else {
            0
        };
        let total = 10 + len + 2 + signature;
        let id = match rest.get(7..10) {
            Some(b) => u32::from_le_bytes([b[0], b[1], b[2], 0]),
            None => return Candidate::Incomplete,
        };
        (10, total, id)
    } else {
        let total = 6 + len + 2;
        let Some(&id) = rest.get(5) else {
            return Candidate::Incomplete;
        };
        (6, total, u32::from(id))
    };
    let Some(frame) = rest.get(..total) else {
        return Candidate::Incomplete;
    };
    let end = header + len;
    let want = u16::from_le_bytes([frame[end], frame[end + 1]]);
    if crc(&frame[1..end], extra_crc(id)) == want {
        Candidate::Frame(total)
    } else {
        Candidate::Reject
    }
}

/// A MAVLink 2 HEARTBEAT frame from system 1, component 1, with sequence `seq` (a ground
/// station's, no autopilot, MAVLink 3): the frame the link tests of the daemon and the SITL
/// send, valid in every dialect (HEARTBEAT is message 0 with CRC_EXTRA 50 in all).
pub fn heartbeat(seq: u8) -> Vec<u8> {
    v2_frame(seq, 0, &[0, 0, 0, 0, 6, 8, 0, 0, 3], 50, false)
}

/// A MAVLink 2 frame of message `id` with `payload`, sequence `seq`, from system 1 component
/// 1, its CRC made with `extra` (signed: 13 signature bytes appended).
fn v2_frame(seq: u8, id: u32, payload: &[u8], extra: u8, signed: bool) -> Vec<u8> {
    let flags = if signed { FLAG_SIGNED } else { 0 };
    let [a, b, c, _] = id.to_le_bytes();
    let len = u8::try_from(payload.len()).unwrap_or(u8::MAX);
    let mut f = vec![MAGIC_V2, len, flags, 0, seq, 1, 1, a, b, c];
    f.extend_from_slice(&payload[..usize::from(len)]);
    let c = crc(&f[1..], extra);
    f.extend_from_slice(&c.to_le_bytes());
    if signed {
        f.extend_from_slice(&[9; SIGNATURE_LEN]);
    }
    f
}

/// MAVLink's checksum (CRC-16/MCRF4XX, X.25 accumulation) of `data` and then `extra`.
pub fn crc(data: &[u8], extra: u8) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in data.iter().chain(std::iter::once(&extra)) {
        let mut t = b ^ (crc & 0xFF) as u8;
        t ^= t << 4;
        let t = u16::from(t);
        crc = (crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4);
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CRC_EXTRA of the test dialect: 50 for every id (HEARTBEAT's, id 0).
    fn extra(_: u32) -> u8 {
        50
    }

    /// A hand-made MAVLink 2 frame of message `id` with `payload` (signed: 13 bytes appended).
    fn v2(id: u32, payload: &[u8], signed: bool) -> Vec<u8> {
        v2_frame(7, id, payload, extra(id), signed)
    }

    fn push_all(reads: &[&[u8]]) -> (Vec<u8>, Pushed, usize) {
        let mut f = Framer::new(extra);
        let mut out = Vec::new();
        let mut sum = Pushed::default();
        for r in reads {
            let p = f.push(r, &mut out);
            sum.frames += p.frames;
            sum.skipped_bytes += p.skipped_bytes;
            sum.resyncs += p.resyncs;
        }
        (out, sum, f.pending())
    }

    #[test]
    fn the_test_heartbeat_is_one_whole_frame() {
        let f = heartbeat(9);
        assert_eq!((f.len(), f[4]), (10 + 9 + 2, 9));
        assert_eq!(
            push_all(&[&f]),
            (
                f,
                Pushed {
                    frames: 1,
                    ..Pushed::default()
                },
                0
            )
        );
    }

    #[test]
    fn the_checksum_is_crc16_mcrf4xx() {
        // The catalogued check value of CRC-16/MCRF4XX over "123456789" (the extra byte is
        // accumulated last, as the ninth byte here).
        assert_eq!(crc(b"12345678", b'9'), 0x6F91);
    }

    #[test]
    fn a_frame_split_across_reads_comes_out_whole_once_complete() {
        let f = v2(0, &[1, 2, 3, 4, 5, 6, 7, 8, 9], false);
        for cut in 1..f.len() {
            let (out, p, pending) = push_all(&[&f[..cut], &f[cut..]]);
            assert_eq!(
                (&out, p.frames, p.skipped_bytes, pending),
                (&f, 1, 0, 0),
                "{cut}"
            );
        }
        let bytes: Vec<&[u8]> = f.chunks(1).collect();
        assert_eq!(push_all(&bytes).0, f, "one byte at a time");
        let mut framer = Framer::new(extra);
        let mut out = Vec::new();
        assert_eq!(framer.push(&f[..5], &mut out).frames, 0);
        assert_eq!((out.len(), framer.pending()), (0, 5), "held, not passed on");
    }

    #[test]
    fn two_frames_in_one_read_come_out_as_two() {
        let a = v2(0, &[1; 9], false);
        let b = v2(0, &[2; 9], false);
        let (out, p, pending) = push_all(&[&[a.clone(), b.clone()].concat()]);
        assert_eq!((out, p.frames, pending), ([a, b].concat(), 2, 0));
    }

    #[test]
    fn garbage_between_frames_is_skipped_and_counted_once_per_run() {
        let a = v2(0, &[1; 9], false);
        let b = v2(0, &[2; 9], false);
        let junk = [0x00, 0x13, 0x37, MAGIC_V1, 0x01, 0x55];
        let (out, p, pending) = push_all(&[&[&a[..], &junk, &b].concat()]);
        assert_eq!(out, [a.clone(), b.clone()].concat());
        assert_eq!(
            (p.frames, p.skipped_bytes, p.resyncs, pending),
            (2, 6, 1, 0)
        );
        let (out, p, _) = push_all(&[&junk[..4], &junk[4..], &a]);
        assert_eq!(
            (out, p.resyncs, p.skipped_bytes),
            (a, 1, 6),
            "one run over two reads"
        );
    }

    #[test]
    fn a_false_frame_start_in_garbage_is_given_up_once_its_length_has_arrived() {
        let a = v2(0, &[1; 9], false);
        let b = v2(0, &[2; 9], false);
        // A magic byte in the garbage, with a length byte of 240: a candidate of 252 bytes.
        let junk = [0x00, 0x13, MAGIC_V2, 0xF0, 0x00, 0x37];
        let mut framer = Framer::new(extra);
        let mut out = Vec::new();
        framer.push(&[&a[..], &junk, &b].concat(), &mut out);
        assert_eq!(out, a, "b waits behind the candidate");
        assert_eq!(framer.pending(), 4 + b.len());
        let more: Vec<u8> = (0..12).flat_map(|i| v2(0, &[i; 9], false)).collect();
        let p = framer.push(&more, &mut out);
        assert_eq!(out, [&a[..], &b, &more].concat(), "nothing lost");
        assert_eq!((p.frames, p.skipped_bytes, p.resyncs), (13, 4, 0));
        assert_eq!(framer.pending(), 0);
    }

    #[test]
    fn a_truncated_frame_does_not_hide_the_next_one() {
        let a = v2(0, &[1; 30], false);
        let b = v2(0, &[2; 9], false);
        let c = v2(0, &[3; 9], false);
        // `a` lost its tail; its length byte claims bytes that belong to `b` and `c`.
        let stream = [&a[..12], &b, &c].concat();
        let (out, p, pending) = push_all(&[&stream]);
        assert_eq!((out, p.frames, pending), ([b, c].concat(), 2, 0));
        assert_eq!((p.skipped_bytes, p.resyncs), (12, 1));
    }

    #[test]
    fn a_signed_frame_includes_its_signature_and_other_flags_are_refused() {
        let s = v2(0, &[4; 9], true);
        assert_eq!(s.len(), 10 + 9 + 2 + 13);
        let u = v2(0, &[5; 9], false);
        let (out, p, _) = push_all(&[&[s.clone(), u.clone()].concat()]);
        assert_eq!((out, p.frames), ([s, u.clone()].concat(), 2));
        let mut odd = u.clone();
        odd[2] = 0x02;
        let (out, p, _) = push_all(&[&[odd, u.clone()].concat()]);
        assert_eq!((out, p.frames, p.resyncs), (u, 1, 1));
    }

    #[test]
    fn a_bad_crc_is_skipped_and_mavlink1_frames_pass_through() {
        let mut bad = v2(0, &[1; 9], false);
        bad[12] ^= 0xFF;
        let good = v2(0, &[2; 9], false);
        let (out, p, _) = push_all(&[&[bad.clone(), good.clone()].concat()]);
        assert_eq!(
            (out, p.frames, p.skipped_bytes),
            (good, 1, bad.len() as u64)
        );
        let mut v1 = vec![MAGIC_V1, 9, 0, 1, 1, 0];
        v1.extend_from_slice(&[0; 9]);
        let c = crc(&v1[1..], extra(0));
        v1.extend_from_slice(&c.to_le_bytes());
        assert_eq!(push_all(&[&v1]).0, v1);
    }

    #[test]
    fn noise_never_panics_and_the_buffer_stays_bounded() {
        let mut f = Framer::new(extra);
        let mut out = Vec::new();
        let mut x: u32 = 0x1234_5678;
        for _ in 0..2000 {
            let read: Vec<u8> = (0..97)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 17;
                    x ^= x << 5;
                    // Magic bytes often, so that candidates of every length are tried.
                    if x % 7 == 0 { MAGIC_V2 } else { x as u8 }
                })
                .collect();
            f.push(&read, &mut out);
            assert!(f.pending() < MAX_FRAME, "{}", f.pending());
        }
    }
}
