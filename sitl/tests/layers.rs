//! The SITL library's modules import no circle (issue 24): each top-level module of `src/` (a
//! file `x.rs` with its folder `x/`) is a node, with an edge to every module a file of it
//! names as `crate::y` (in a `use`, a path or a doc link), leaving out `#[cfg(test)]` items and
//! files named `tests.rs`. The graph must be acyclic.
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Graph = BTreeMap<String, BTreeSet<String>>;

/// `text` without the items under `#[cfg(test)]` (a `mod x;` line or a braced block).
fn without_tests(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() != "#[cfg(test)]" {
            out.push_str(lines[i]);
            out.push('\n');
            i += 1;
            continue;
        }
        i += 1;
        let (mut depth, mut opened) = (0i64, false);
        while i < lines.len() {
            let l = lines[i];
            i += 1;
            if !opened && l.trim_end().ends_with(';') {
                break;
            }
            depth += l.matches('{').count() as i64 - l.matches('}').count() as i64;
            opened |= l.contains('{');
            if opened && depth <= 0 {
                break;
            }
        }
    }
    out
}

/// The modules `text` names as `crate::name`.
fn mentions(text: &str) -> BTreeSet<String> {
    text.match_indices("crate::")
        .map(|(at, m)| {
            text[at + m.len()..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect()
        })
        .collect()
}

fn add_files(dir: &Path, node: &str, graph: &mut Graph) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            add_files(&path, node, graph);
        } else if path.extension().is_some_and(|e| e == "rs")
            && path.file_name().is_some_and(|n| n != "tests.rs")
        {
            let text = without_tests(&std::fs::read_to_string(&path).unwrap());
            let edges = graph.entry(node.to_string()).or_default();
            edges.extend(mentions(&text).into_iter().filter(|m| m != node));
        }
    }
}

fn graph(src: &Path) -> Graph {
    let mut graph = Graph::new();
    for entry in std::fs::read_dir(src).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if name == "lib" || name == "main" {
            continue;
        }
        if path.is_dir() {
            add_files(&path, &name, &mut graph);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let text = without_tests(&std::fs::read_to_string(&path).unwrap());
            let edges = graph.entry(name.clone()).or_default();
            edges.extend(mentions(&text).into_iter().filter(|m| *m != name));
        }
    }
    graph
}

/// A circle through `node`, if its depth-first walk meets one.
fn circle(
    graph: &Graph,
    node: &str,
    path: &mut Vec<String>,
    done: &mut BTreeSet<String>,
) -> Option<Vec<String>> {
    if let Some(at) = path.iter().position(|n| n == node) {
        let mut c = path[at..].to_vec();
        c.push(node.to_string());
        return Some(c);
    }
    if !done.insert(node.to_string()) {
        return None;
    }
    path.push(node.to_string());
    for next in graph.get(node).into_iter().flatten() {
        if let Some(c) = circle(graph, next, path, done) {
            return Some(c);
        }
    }
    path.pop();
    None
}

#[test]
fn the_library_modules_import_no_circle() {
    let graph = graph(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    assert!(graph.contains_key("stack") && graph.contains_key("vehicle"));
    let mut done = BTreeSet::new();
    for node in graph.keys() {
        let c = circle(&graph, node, &mut Vec::new(), &mut done);
        assert!(c.is_none(), "import circle: {}", c.unwrap().join(" -> "));
    }
}

#[test]
fn the_personalities_build_on_the_vehicle_and_never_on_the_core() {
    let graph = graph(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    let stack = &graph["stack"];
    for above in [
        "core", "run", "config", "link", "mission", "fence", "params",
    ] {
        assert!(!stack.contains(above), "stack imports {above}: {stack:?}");
    }
    assert!(
        !graph["vehicle"].contains("stack"),
        "{:?}",
        graph["vehicle"]
    );
}

#[test]
fn a_circle_is_found() {
    let mut g = Graph::new();
    g.entry("a".into()).or_default().insert("b".into());
    g.entry("b".into()).or_default().insert("a".into());
    let c = circle(&g, "a", &mut Vec::new(), &mut BTreeSet::new());
    assert_eq!(c.unwrap(), ["a", "b", "a"]);
    let text = "use crate::x::Y;\n#[cfg(test)]\nmod tests {\n    use crate::z;\n}\n";
    assert_eq!(
        mentions(&without_tests(text)),
        BTreeSet::from(["x".to_string()])
    );
}
