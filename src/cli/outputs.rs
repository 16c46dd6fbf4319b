//! No command writes onto one of its own inputs: `report x.tlog --svg x.tlog` would replace
//! the log with its figure, `import-geojson a.geojson --out a.geojson` the footprints with the
//! world. Two paths are the same file when both exist and are one inode (so a symlink, a hard
//! link or `./x` is caught too); a path that does not exist yet is no input.
//!
//! May import: nothing of the library (std and anyhow).

use std::os::unix::fs::MetadataExt;
use std::path::Path;

use anyhow::bail;

/// Whether `a` and `b` name one existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Refuses when an output (`flag`, path) is one of the inputs (what it is, path).
pub fn refuse_writing_onto_inputs(
    outputs: &[(&str, Option<&Path>)],
    inputs: &[(&str, Option<&Path>)],
) -> anyhow::Result<()> {
    for (flag, out) in outputs {
        let Some(out) = out else { continue };
        for (what, input) in inputs {
            if input.is_some_and(|i| same_file(out, i)) {
                bail!(
                    "{flag} '{}' is {what}: skylane never writes onto one of its own inputs; \
                     give another file",
                    out.display()
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_onto_an_input_is_refused_through_a_link_too() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("x.tlog");
        std::fs::write(&log, b"frames").unwrap();
        let link = dir.path().join("y.tlog");
        std::os::unix::fs::symlink(&log, &link).unwrap();
        let e = refuse_writing_onto_inputs(
            &[("--svg", Some(&link))],
            &[("the tlog this command reads", Some(&log))],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "--svg '{}' is the tlog this command reads: skylane never writes onto one of \
                 its own inputs; give another file",
                link.display()
            )
        );
        let fresh = dir.path().join("x.svg");
        let ok = refuse_writing_onto_inputs(&[("--svg", Some(&fresh))], &[("log", Some(&log))]);
        assert!(ok.is_ok());
        assert_eq!(std::fs::read(&log).unwrap(), b"frames");
    }
}
