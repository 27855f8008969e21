//! The house's layout, checked: no module of any crate in the workspace imports, through any
//! chain of modules, a module that imports it back.
//!
//! eom-core is built in floors along the data flow (`document` → `model` → `solve` →
//! `analysis`, with the generated equations `eom` beneath them), the server in rooms
//! (`documents`, `render`, `service`, `schema`, `cli`); a floor that reached up would make the
//! two one room in all but name. This test reads every source file of the workspace, collects
//! the paths it names through `crate::`, `super::` and `self::` (including `use` groups), and
//! finds the strongly connected components of the module graph at every depth — top-level
//! modules, their children, and so on down to single files. Test modules (`#[cfg(test)] mod … {`
//! blocks and `tests.rs` files) import what they test and are not imported by anything, so they
//! are left out. Comments are left out (a doc link names a module without importing it).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The crates whose sources are checked.
const CRATES: [&str; 6] = [
    "eom-core",
    "eom-macros",
    "eom-ffi",
    "eom-py",
    "server",
    "tests",
];

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate sits in the workspace")
        .to_path_buf()
}

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a file under `src` (`model/tank/flight.rs` → `[model, tank, flight]`;
/// `lib.rs`, `main.rs` and `mod.rs` name their directory).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).expect("under src");
    let mut parts: Vec<String> = rel
        .with_extension("")
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("lib" | "main" | "mod")
    ) {
        parts.pop();
    }
    parts
}

/// The text without comments and without inline test modules.
fn code_of(text: &str) -> String {
    let mut code: String = text
        .lines()
        .map(|line| match line.find("//") {
            // `//` inside a string ("http://…") keeps its line: a URL names no module.
            Some(i) if !line[..i].contains('"') => &line[..i],
            _ => line,
        })
        .collect::<Vec<_>>()
        .join("\n");
    while let Some(start) = code.find("#[cfg(test)]") {
        let rest = &code[start..];
        let Some(open) = rest.find('{') else { break };
        let header = &rest[..open];
        if !header.contains("mod ") || header.contains(';') {
            // An attribute on something else (or `mod tests;`, a file left out by name): drop
            // the attribute only.
            code.replace_range(start..start + "#[cfg(test)]".len(), "");
            continue;
        }
        let mut depth = 0usize;
        let mut end = code.len();
        for (k, c) in rest.char_indices().skip(open) {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = start + k + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        code.replace_range(start..end, "");
    }
    code
}

/// The identifier at the start of `s`.
fn ident(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// Every path a module's code names, as segments from the crate root.
fn named_paths(module: &[String], code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for keyword in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(i) = code[from..].find(keyword) {
            let at = from + i;
            from = at + keyword.len();
            let before = code[..at].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let mut base: Vec<String> = match keyword {
                "crate::" => Vec::new(),
                "super::" => module[..module.len().saturating_sub(1)].to_vec(),
                _ => module.to_vec(),
            };
            let mut rest = &code[from..];
            // `super::super::…`
            while let Some(r) = rest.strip_prefix("super::") {
                base.pop();
                rest = r;
            }
            let mut segments = base;
            loop {
                let name = ident(rest);
                if name.is_empty() {
                    break;
                }
                segments.push(name.to_string());
                rest = &rest[name.len()..];
                match rest.strip_prefix("::") {
                    Some(r) => rest = r,
                    None => break,
                }
            }
            if let Some(group) = rest.strip_prefix('{') {
                // A `use` group: each item's first segment, at the group's own depth.
                let mut depth = 0usize;
                let mut item_start = true;
                for (k, c) in group.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => break,
                        '}' => depth -= 1,
                        ',' if depth == 0 => item_start = true,
                        c if item_start && !c.is_whitespace() => {
                            item_start = false;
                            // The item's own path (`floor::low` of `{floor::low, …}`), up
                            // to a nested group.
                            let mut p = segments.clone();
                            let mut item = &group[k..];
                            loop {
                                let name = ident(item);
                                if name.is_empty() || name == "self" {
                                    break;
                                }
                                p.push(name.to_string());
                                item = &item[name.len()..];
                                match item.strip_prefix("::") {
                                    Some(r) => item = r,
                                    None => break,
                                }
                            }
                            out.push(p);
                        }
                        _ => {}
                    }
                }
            }
            out.push(segments);
        }
    }
    out
}

/// Strongly connected components of more than one module (Tarjan).
fn circles(edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Vec<Vec<Vec<String>>> {
    struct Walk<'a> {
        edges: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        index: BTreeMap<&'a Vec<String>, usize>,
        low: BTreeMap<&'a Vec<String>, usize>,
        stack: Vec<&'a Vec<String>>,
        found: Vec<Vec<Vec<String>>>,
    }
    fn visit<'a>(w: &mut Walk<'a>, v: &'a Vec<String>) {
        let n = w.index.len();
        w.index.insert(v, n);
        w.low.insert(v, n);
        w.stack.push(v);
        for u in &w.edges[v] {
            if !w.index.contains_key(u) {
                visit(w, u);
                let low = w.low[u].min(w.low[v]);
                w.low.insert(v, low);
            } else if w.stack.contains(&u) {
                let low = w.index[u].min(w.low[v]);
                w.low.insert(v, low);
            }
        }
        if w.low[v] == w.index[v] {
            let mut component = Vec::new();
            while let Some(u) = w.stack.pop() {
                component.push(u.clone());
                if u == v {
                    break;
                }
            }
            if component.len() > 1 {
                w.found.push(component);
            }
        }
    }
    let mut w = Walk {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        found: Vec::new(),
    };
    for v in edges.keys() {
        if !w.index.contains_key(v) {
            visit(&mut w, v);
        }
    }
    w.found
}

/// The module graph of one crate, each module cut to `depth` segments.
fn graph(src: &Path, depth: usize) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    let cut = |m: &[String]| m[..m.len().min(depth)].to_vec();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for file in &files {
        let module = module_of(src, file);
        if module.last().is_some_and(|m| m == "tests") {
            continue;
        }
        let text = std::fs::read_to_string(file).expect("a source file");
        let from = cut(&module);
        edges.entry(from.clone()).or_default();
        for path in named_paths(&module, &code_of(&text)) {
            // The longest prefix of the path that is a module of the crate.
            let target = (0..=path.len())
                .rev()
                .map(|k| path[..k].to_vec())
                .find(|p| modules.contains(p))
                .unwrap_or_default();
            let to = cut(&target);
            if to != from && !to.is_empty() {
                edges.entry(to.clone()).or_default();
                edges.get_mut(&from).expect("inserted").insert(to);
            }
        }
    }
    edges
}

#[test]
fn no_module_of_the_workspace_imports_one_that_imports_it_back() {
    let root = workspace();
    let mut found = Vec::new();
    for krate in CRATES {
        let src = root.join(krate).join("src");
        for depth in 1..=4 {
            for circle in circles(&graph(&src, depth)) {
                let names: Vec<String> = circle.iter().map(|m| m.join("::")).collect();
                found.push(format!("{krate} (depth {depth}): {}", names.join(" ↔ ")));
            }
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

/// The checker sees a circle when there is one: two modules naming each other, one through a
/// `use` group and one through a path in code, and one through `super::`.
#[test]
fn the_checker_finds_a_circle_through_a_use_group_and_super() {
    let dir = std::env::temp_dir().join(format!("layout-{}", std::process::id()));
    let src = dir.join("src");
    std::fs::create_dir_all(src.join("floor")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod floor;\npub mod top;\n").unwrap();
    std::fs::write(src.join("floor/mod.rs"), "pub mod low;\n").unwrap();
    std::fs::write(
        src.join("floor/low.rs"),
        "// crate::top is only named in a comment\nfn f() { super::super::top::g() }\n",
    )
    .unwrap();
    std::fs::write(
        src.join("top.rs"),
        "use crate::{floor::low, other};\npub fn g() {}\n#[cfg(test)]\nmod tests { use crate::floor; }\n",
    )
    .unwrap();
    let at = |depth| circles(&graph(&src, depth));
    assert_eq!(at(1).len(), 1, "floor ↔ top at depth 1");
    assert_eq!(at(2).len(), 1, "floor::low ↔ top at depth 2");
    // Without the back edge there is none: the comment and the test module do not count.
    std::fs::write(
        src.join("floor/low.rs"),
        "// crate::top is only named in a comment\nfn f() {}\n",
    )
    .unwrap();
    assert!(at(1).is_empty() && at(2).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}
