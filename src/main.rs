//! The `skylane` binary: parse the command line, set up logging, run, report one error line.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::IsTerminal;

use clap::Parser;
use skylane::bench::HEAP;

/// `System`, counting live heap bytes and their peak into [`HEAP`] for `skylane bench
/// --city-scale`'s peak planner memory (see `src/bench/meter.rs`: two relaxed atomics per
/// allocation, a few ns). Only successful allocations are counted.
struct Counting;

#[expect(unsafe_code, reason = "a global allocator forwards to System")]
// SAFETY: every call forwards to `System` with the caller's arguments unchanged; the counting
// only reads sizes and touches atomics.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            HEAP.on_alloc(layout.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            HEAP.on_alloc(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        HEAP.on_dealloc(layout.size());
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            let old = layout.size();
            if new_size >= old {
                HEAP.on_alloc(new_size - old);
            } else {
                HEAP.on_dealloc(old - new_size);
            }
        }
        p
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    // clap's whole message: the argument, what is wrong, the usage line (exit 2).
    let cli = skylane::cli::Cli::parse();
    // The daemon says what it does (a systemd journal's lines); the other commands print their
    // own results and log only warnings. RUST_LOG overrides both.
    let default = match cli.command {
        skylane::cli::Command::Run(_) => "warn,skylane=info",
        _ => "warn",
    };
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default)),
        )
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = skylane::cli::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
