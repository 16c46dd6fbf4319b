//! The bytes on a wire, once for the daemon and the SITL: what a link does below "which
//! messages, and what to answer". [`serial`] opens a tty raw at a standard baud; [`framing`]
//! and [`stream`] cut a byte stream into whole frames per connection, counting what they
//! skip; [`peers`] keeps a link's connections and UDP peers; [`mission_item`] is MISSION_ITEM_INT's
//! layout for the items a dialect cannot decode; [`backoff`] is the reconnect
//! policy. Everything here is synchronous or pure: the daemon's tokio tasks and the SITL's
//! threads are thin adapters over it (`src/daemon/link/`, `sitl/src/link/`) and keep their own
//! I/O, queues, logging and error wording.
//!
//! May import: `std` and `libc` (termios) only; no other model module, no `mavlink` (a caller
//! passes its dialect's `extra_crc`), no tokio, nothing of the daemon or the SITL.

pub mod backoff;
pub mod framing;
pub mod mission_item;
pub mod peers;
pub mod serial;
pub mod stream;
