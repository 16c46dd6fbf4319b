//! The module graphs of the SITL library (`sitl/src`), the daemon's router
//! (`src/daemon/router`) and the top-level modules of `skylane` and `skylane-model` have no
//! cycle: read from the source's `crate::`, `super::` and
//! `self::` paths (in `use` lines and in code), each resolved to the module it names. A node
//! is one top-level module of the tree (a file `x.rs` with its folder `x/`) or the tree's root
//! file (`lib.rs`, `mod.rs`) for the items it defines itself. Comments and test code (files
//! named `tests.rs` or `*_tests.rs`, and the `#[cfg(test)] mod ... { }` block that ends a
//! file) do not count: a test may reach anywhere. `mod x;` declarations are containment, not
//! dependencies. Run alone: `cargo test --release --test module_graph`.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// The node that stands for the items a tree's root file defines.
const ROOT: &str = "(root)";

/// A module graph: each node and the nodes it uses.
type Graph = BTreeMap<String, BTreeSet<String>>;

/// The source with comments and a trailing `#[cfg(test)] mod name { ... }` removed.
fn code_of(source: &str) -> String {
    let lines: Vec<&str> = source.lines().collect();
    let mut out = String::new();
    for (i, line) in lines.iter().enumerate() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            let item = lines[i + 1..]
                .iter()
                .map(|l| l.trim())
                .find(|l| !l.starts_with("#["))
                .unwrap_or("");
            let inline_mod =
                (item.starts_with("mod ") || item.starts_with("pub mod ")) && item.ends_with('{');
            if inline_mod {
                break;
            }
        }
        let code = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        out.push_str(code);
        out.push('\n');
    }
    out
}

/// A path's characters: identifiers, `::`, braces, commas, `*`.
fn is_path_char(c: char) -> bool {
    c.is_alphanumeric() || matches!(c, '_' | ':' | '{' | '}' | ',' | '*' | ' ' | '\n')
}

/// The modules a file declares (`mod x;`, `pub mod x { ... }`).
fn children_of(code: &str) -> Vec<String> {
    code.lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let l = ["pub(crate) ", "pub(super) ", "pub "]
                .iter()
                .find_map(|p| l.strip_prefix(p))
                .unwrap_or(l);
            let name = l.strip_prefix("mod ")?;
            let end = name.find(|c: char| !(c.is_alphanumeric() || c == '_'))?;
            Some(name[..end].to_string())
        })
        .collect()
}

/// The paths written in `text` after `crate::`, `super::`, `self::` or `child::` (a module
/// the file declares), groups expanded, each as its segments (the leading keyword kept,
/// `super` as often as written).
fn paths_in(text: &str) -> Vec<Vec<String>> {
    let mut keywords: Vec<String> = ["crate::", "super::", "self::"].map(String::from).to_vec();
    keywords.extend(children_of(text).into_iter().map(|c| format!("{c}::")));
    let mut found = Vec::new();
    let bytes: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let starts_word = i == 0
            || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_' || bytes[i - 1] == ':');
        let rest: String = bytes[i..bytes.len().min(i + 40)].iter().collect();
        let keyword = keywords.iter().find(|k| rest.starts_with(k.as_str()));
        match keyword {
            Some(k) if starts_word => {
                let mut end = i;
                let mut depth = 0i32;
                while end < bytes.len() && is_path_char(bytes[end]) {
                    match bytes[end] {
                        '{' => depth += 1,
                        '}' if depth == 0 => break,
                        '}' => depth -= 1,
                        ',' | ' ' | '\n' if depth == 0 => break,
                        _ => {}
                    }
                    end += 1;
                }
                let path: String = bytes[i..end]
                    .iter()
                    .filter(|c| !c.is_whitespace())
                    .collect();
                expand(&[], &path, &mut found);
                i = end.max(i + k.len());
            }
            _ => i += 1,
        }
    }
    found
}

/// Appends to `out` every path that `text` (`a::b::{c, d::e}`) spells after `prefix`.
fn expand(prefix: &[String], text: &str, out: &mut Vec<Vec<String>>) {
    let mut segments = prefix.to_vec();
    let mut rest = text;
    loop {
        if let Some(group) = rest.strip_prefix('{') {
            let inner = group.strip_suffix('}').unwrap_or(group);
            for item in split_top_level(inner) {
                if item == "self" {
                    out.push(segments.clone());
                } else if !item.is_empty() {
                    expand(&segments, item, out);
                }
            }
            return;
        }
        let (head, tail) = match rest.find("::") {
            Some(i) => (&rest[..i], Some(&rest[i + 2..])),
            None => (rest, None),
        };
        if !head.is_empty() {
            segments.push(head.to_string());
        }
        match tail {
            Some(t) => rest = t,
            None => break,
        }
    }
    out.push(segments);
}

/// The comma-separated items of a group, nested groups kept whole.
fn split_top_level(text: &str) -> Vec<&str> {
    let mut items = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (i, c) in text.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(text[start..i].trim());
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(text[start..].trim());
    items
}

/// The absolute module path (from the crate root) that `path`, written in module `here`, names.
fn resolve(here: &[String], path: &[String]) -> Vec<String> {
    let mut segments = path.iter();
    let mut abs: Vec<String> = match segments.next().map(String::as_str) {
        Some("crate") => Vec::new(),
        Some("self") => here.to_vec(),
        Some("super") => here[..here.len().saturating_sub(1)].to_vec(),
        Some(child) => [here, &[child.to_string()]].concat(),
        None => return Vec::new(),
    };
    let mut leading = true;
    for s in segments {
        if leading && s == "super" {
            abs.pop();
            continue;
        }
        leading = false;
        abs.push(s.clone());
    }
    abs
}

/// Every `.rs` file below `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        panic!("cannot read {}", dir.display());
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Whether a file holds only tests.
fn is_test_file(path: &Path) -> bool {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    stem == "tests" || stem.ends_with("_tests")
}

/// The module graph of the tree in `dir`, whose module path in its crate is `tree`, among
/// the files `(module path, source)`.
fn graph_of(tree: &[&str], files: &[(Vec<String>, String)]) -> Graph {
    let tree: Vec<String> = tree.iter().map(|s| s.to_string()).collect();
    let node_of_module = |module: &[String]| -> String {
        match module.get(tree.len()) {
            Some(top) => top.clone(),
            None => ROOT.to_string(),
        }
    };
    let mut graph = Graph::new();
    let tops: BTreeSet<String> = files
        .iter()
        .filter_map(|(m, _)| m.get(tree.len()).cloned())
        .collect();
    for (module, source) in files {
        let from = node_of_module(module);
        let edges = graph.entry(from.clone()).or_default();
        for path in paths_in(&code_of(source)) {
            let abs = resolve(module, &path);
            if abs.len() < tree.len() || abs[..tree.len()] != tree[..] {
                continue;
            }
            let to = match abs.get(tree.len()) {
                Some(top) if tops.contains(top) => top.clone(),
                _ => ROOT.to_string(),
            };
            if to != from {
                edges.insert(to);
            }
        }
    }
    graph
}

/// The files of the tree at `dir` (module path `tree` in its crate), tests left out.
fn tree_files(dir: &Path, tree: &[&str]) -> Vec<(Vec<String>, String)> {
    let mut paths = Vec::new();
    rust_files(dir, &mut paths);
    let mut files = Vec::new();
    for p in paths {
        let Ok(rel) = p.strip_prefix(dir) else {
            continue;
        };
        if is_test_file(&p) || rel == Path::new("main.rs") {
            continue;
        }
        let mut module: Vec<String> = tree.iter().map(|s| s.to_string()).collect();
        for part in rel.with_extension("").iter() {
            let part = part.to_string_lossy().to_string();
            if part != "mod" && part != "lib" {
                module.push(part);
            }
        }
        let Ok(source) = fs::read_to_string(&p) else {
            panic!("cannot read {}", p.display());
        };
        files.push((module, source));
    }
    files
}

/// A cycle of `graph`, if it has one, as the nodes along it (first = last).
fn cycle(graph: &Graph) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &Graph,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(node.to_string(), 1);
        stack.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            match state.get(next.as_str()).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|n| n == next).unwrap_or(0);
                    let mut c = stack[at..].to_vec();
                    c.push(next.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(next, graph, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(node.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        if state.get(node.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(node, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

/// The module graph of the tree at `dir` (module path `tree` in its crate).
fn graph_at(dir: &str, tree: &[&str]) -> Graph {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let files = tree_files(&root, tree);
    assert!(
        files.len() > 3,
        "{dir}: too few files read ({})",
        files.len()
    );
    graph_of(tree, &files)
}

/// Panics with the cycle, and the graph, if the tree at `dir` has one.
fn assert_acyclic(dir: &str, tree: &[&str]) {
    let graph = graph_at(dir, tree);
    if let Some(c) = cycle(&graph) {
        let edges: Vec<String> = graph
            .iter()
            .map(|(k, v)| {
                format!(
                    "  {k} -> {}",
                    v.iter().cloned().collect::<Vec<_>>().join(", ")
                )
            })
            .collect();
        panic!(
            "{dir}: import cycle {}\n{}",
            c.join(" -> "),
            edges.join("\n")
        );
    }
}

#[test]
fn sitl_library_has_no_import_cycle() {
    assert_acyclic("sitl/src", &[]);
}

#[test]
fn sitl_personalities_build_on_the_vehicle_and_never_on_the_core() {
    let graph = graph_at("sitl/src", &[]);
    let stack = &graph["stack"];
    for above in [
        "core", "run", "config", "link", "mission", "fence", "params",
    ] {
        assert!(!stack.contains(above), "stack imports {above}: {stack:?}");
    }
    let vehicle = &graph["vehicle"];
    assert!(
        !vehicle.contains("stack"),
        "vehicle imports stack: {vehicle:?}"
    );
}

#[test]
fn the_crates_top_level_modules_import_no_cycle() {
    assert_acyclic("src", &[]);
    assert_acyclic("model/src", &[]);
}

#[test]
fn router_has_no_import_cycle() {
    assert_acyclic("src/daemon/router", &["daemon", "router"]);
}

fn file(module: &[&str], source: &str) -> (Vec<String>, String) {
    (
        module.iter().map(|s| s.to_string()).collect(),
        source.to_string(),
    )
}

#[test]
fn checker_finds_a_cycle_through_groups_super_and_paths_in_code() {
    let files = [
        file(&["a"], "use crate::{b::{self, X}, c};\n"),
        file(&["b"], "fn f() { crate::d::g(); }\n"),
        file(&["d"], "use super::a::Y;\n"),
        file(&["c"], "// use crate::a;\n"),
    ];
    let graph = graph_of(&[], &files);
    let c = cycle(&graph).unwrap_or_default();
    assert_eq!(c, ["a", "b", "d", "a"], "{graph:?}");
}

#[test]
fn checker_ignores_comments_tests_and_declarations() {
    let files = [
        file(&["a"], "mod b;\nuse crate::c;\n"),
        file(
            &["c"],
            "/// See [`crate::a`].\nfn f() {}\n#[cfg(test)]\n#[allow(x)]\nmod tests {\n    use crate::a;\n}\n",
        ),
        file(&["a", "b"], "use super::super::c;\n"),
    ];
    let graph = graph_of(&[], &files);
    assert_eq!(cycle(&graph), None, "{graph:?}");
    assert!(graph["a"].contains("c"), "{graph:?}");
}

#[test]
fn checker_counts_a_childs_use_of_its_parents_items() {
    // In a tree rooted at `r`: the root file's own items are a node, so a child that uses them
    // while the root uses the child is a cycle.
    let files = [
        file(&["r"], "mod child;\nuse child::Thing;\npub struct Count;\n"),
        file(&["r", "child"], "use super::Count;\n"),
        file(&["r", "other"], "use super::child::Thing;\n"),
    ];
    let graph = graph_of(&["r"], &files);
    assert_eq!(
        cycle(&graph).unwrap_or_default(),
        [ROOT, "child", ROOT],
        "{graph:?}"
    );
}
