//! The fuzz targets' seed corpus (fuzz/seeds/), run through the same parsers on stable Rust so
//! that `tests/run` exercises it without cargo-fuzz: every seed world and config loads (they
//! are the shipped files), a loaded config reloads from its own YAML, and every ingress seed
//! decodes to at least one MAVLink 2 message.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::path::Path;

use skylane::config::Config;
use skylane::daemon::link;
use skylane::world::World;

fn seeds(kind: &str) -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/seeds")
        .join(kind);
    let mut out: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (p.display().to_string(), std::fs::read(&p).unwrap())
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "no seeds in {}", dir.display());
    out
}

#[test]
fn world_seeds_load() {
    for (name, bytes) in seeds("world") {
        let text = String::from_utf8(bytes).unwrap();
        World::from_yaml(&text, &name).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn config_seeds_load_and_reload() {
    for (name, bytes) in seeds("config") {
        let text = String::from_utf8(bytes).unwrap();
        let cfg = Config::from_yaml(&text, &name).unwrap_or_else(|e| panic!("{name}: {e}"));
        Config::from_yaml(&cfg.to_yaml(), "again").unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn ingress_seeds_decode() {
    for (name, bytes) in seeds("ingress") {
        let mut msgs = Vec::new();
        link::decode(&bytes, &mut msgs);
        assert!(!msgs.is_empty(), "{name} decodes to nothing");
    }
}
