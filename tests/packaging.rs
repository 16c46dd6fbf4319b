//! The Debian package's recipe (`[package.metadata.deb]`, read through `cargo metadata`) against
//! the repository: every asset exists, the unit runs the binary and the config the package
//! installs, as the user the sysusers file creates, and the default config and its world load.
//! It needs neither cargo-deb nor dpkg.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use skylane::config::Config;
use skylane::world::World;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn package() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(ROOT)
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).unwrap();
    meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "skylane")
        .expect("package skylane")
        .clone()
}

/// The assets as source -> (destination, mode); sources as written (globs kept).
fn assets(pkg: &Value) -> BTreeMap<String, (String, String)> {
    pkg["metadata"]["deb"]["assets"]
        .as_array()
        .expect("[package.metadata.deb] assets")
        .iter()
        .map(|a| {
            let s = |i: usize| {
                a[i].as_str()
                    .expect("asset [source, dest, mode]")
                    .to_string()
            };
            (s(0), (s(1), s(2)))
        })
        .collect()
}

/// Files matched by a source: a plain path, or `dir/*.ext`.
fn sources(src: &str) -> Vec<PathBuf> {
    match src.rsplit_once("/*") {
        Some((dir, ext)) => std::fs::read_dir(Path::new(ROOT).join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().ends_with(ext))
            .collect(),
        None => vec![Path::new(ROOT).join(src)],
    }
}

/// Where the package puts a source file (dest ending in '/' is a directory).
fn installed(dest: &str, src: &Path) -> String {
    match dest.strip_suffix('/') {
        Some(dir) => format!("/{dir}/{}", src.file_name().unwrap().to_string_lossy()),
        None => format!("/{dest}"),
    }
}

fn unit_values(unit: &str, key: &str) -> Vec<String> {
    unit.lines()
        .filter_map(|l| l.strip_prefix(key)?.strip_prefix('='))
        .map(str::to_string)
        .collect()
}

#[test]
fn every_deb_asset_exists_with_a_sane_mode() {
    let pkg = package();
    let bins: Vec<&str> = pkg["targets"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["kind"].as_array().unwrap().iter().any(|k| k == "bin"))
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    for (src, (dest, mode)) in assets(&pkg) {
        assert!(
            !dest.starts_with('/'),
            "{src}: dest '{dest}' must be relative"
        );
        if let Some(bin) = src.strip_prefix("target/release/") {
            assert!(
                bins.contains(&bin),
                "{src} is not a [[bin]] of the package ({bins:?})"
            );
            assert_eq!(mode, "755", "{src}");
            continue;
        }
        let files = sources(&src);
        assert!(!files.is_empty(), "{src} matches no file");
        for f in files {
            assert!(f.is_file(), "asset {} does not exist", f.display());
        }
        assert_eq!(mode, "644", "{src}");
    }
    let scripts = pkg["metadata"]["deb"]["maintainer-scripts"]
        .as_str()
        .unwrap();
    for s in ["postinst", "prerm", "postrm"] {
        let p = Path::new(ROOT).join(scripts).join(s);
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.starts_with("#!/bin/sh\n") && text.contains("set -e"),
            "{s}"
        );
        use std::os::unix::fs::PermissionsExt;
        assert!(
            p.metadata().unwrap().permissions().mode() & 0o111 != 0,
            "{s} is not executable"
        );
    }
}

#[test]
fn the_unit_runs_what_the_package_installs() {
    let pkg = package();
    let assets = assets(&pkg);
    let dest_of = |src: &str| {
        let (dest, _) = assets.get(src).unwrap_or_else(|| panic!("no asset {src}"));
        installed(dest, Path::new(src))
    };
    let unit_src = "systemd/skylane.service";
    assert_eq!(dest_of(unit_src), "/usr/lib/systemd/system/skylane.service");
    let unit = std::fs::read_to_string(Path::new(ROOT).join(unit_src)).unwrap();
    let exec = unit_values(&unit, "ExecStart");
    assert_eq!(exec.len(), 1);
    let argv: Vec<&str> = exec[0].split_whitespace().collect();
    assert_eq!(argv[0], dest_of("target/release/skylane"));
    assert_eq!(argv[1], "run");
    let config = argv
        .iter()
        .position(|a| *a == "--config")
        .map(|i| argv[i + 1]);
    let config_dest = dest_of("debian/skylane.yaml");
    assert_eq!(config, Some(config_dest.as_str()));
    assert!(
        config_dest.starts_with("/etc/"),
        "the config must be a conffile (under /etc)"
    );
    // The daemon's notify protocol and watchdog (tests/systemd_notify.rs) stay wired.
    assert_eq!(unit_values(&unit, "Type"), ["notify"]);
    assert_eq!(unit_values(&unit, "WatchdogSec").len(), 1);
    assert_eq!(unit_values(&unit, "StateDirectory"), ["skylane"]);
    // The user exists: the sysusers file the package installs creates it.
    assert_eq!(
        dest_of("debian/skylane.sysusers"),
        "/usr/lib/sysusers.d/skylane.conf"
    );
    let sysusers =
        std::fs::read_to_string(Path::new(ROOT).join("debian/skylane.sysusers")).unwrap();
    let user = unit_values(&unit, "User");
    assert!(
        sysusers
            .lines()
            .any(|l| l.split_whitespace().take(2).eq(["u", user[0].as_str()])),
        "User={user:?} is not created by debian/skylane.sysusers"
    );
    assert!(unit_values(&unit, "DynamicUser").is_empty());
    let postinst = std::fs::read_to_string(Path::new(ROOT).join("debian/postinst")).unwrap();
    assert!(postinst.contains("systemd-sysusers") && postinst.contains("skylane.conf"));
}

#[test]
fn the_default_config_loads_and_its_world_ships() {
    let pkg = package();
    let assets = assets(&pkg);
    let cfg = Config::load(&Path::new(ROOT).join("debian/skylane.yaml")).unwrap();
    let world = cfg
        .into_raw()
        .world
        .expect("the packaged config names a world");
    assert!(world.is_absolute(), "{}", world.display());
    // Find the asset that installs it, and load the repository file it comes from.
    let shipped = assets
        .iter()
        .flat_map(|(src, (dest, _))| {
            sources(src)
                .into_iter()
                .map(move |f| (installed(dest, &f), f))
        })
        .find(|(dest, _)| Path::new(dest) == world)
        .unwrap_or_else(|| panic!("no asset installs {}", world.display()));
    let w = World::load(&shipped.1).unwrap();
    assert!(!w.obstacles.is_empty());
}
