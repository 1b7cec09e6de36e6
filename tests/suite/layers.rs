//! The library's layers point one way: every `crate::` path in src/ (outside `#[cfg(test)]`
//! code) names a module of a lower layer or of its own, in the order
//! error, serde_float, stats → signal → optim → model → sim → batch → eval → config, bench → designs →
//! study, drive → output → cli; and no two files of one module import each other in a circle
//! through `super::` or `crate::` paths that name the files.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first; a module may import its own layer's module and lower layers only.
const LAYERS: &[&[&str]] = &[
    &["error", "serde_float", "stats"],
    &["signal"],
    &["optim"],
    &["model"],
    &["sim"],
    &["batch"],
    &["eval"],
    &["config", "bench"],
    &["designs"],
    &["study", "drive"],
    &["output"],
    &["cli"],
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a source file: without comments (a doc link is not an import) and without its
/// `#[cfg(test)]` items (the unit tests may use anything), from the attribute to the end of the
/// item's braces.
fn without_tests(text: &str) -> String {
    let code: String = text
        .lines()
        .map(|line| match line.find("//") {
            Some(at) => &line[..at],
            None => line,
        })
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = String::new();
    let mut rest = code.as_str();
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let after = &rest[at..];
        let Some(open) = after.find('{') else {
            return out;
        };
        let mut depth = 0;
        let mut end = after.len();
        for (i, c) in after[open..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = open + i + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// The module path of a file under src/: `src/model/damper.rs` is ["model", "damper"],
/// `src/eval/gpu/mod.rs` is ["eval", "gpu"].
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// The spans (start, end, name) of the inline modules (`mod name { ... }`) of a text.
fn inline_modules(text: &str) -> Vec<(usize, usize, String)> {
    let mut out = Vec::new();
    for (at, _) in text.match_indices("mod ") {
        if text[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let rest = &text[at + 4..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let after = rest[name.len()..].trim_start();
        if name.is_empty() || !after.starts_with('{') {
            continue;
        }
        let open = text.len() - after.len();
        let mut depth = 0;
        for (i, c) in text[open..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        out.push((open, open + i, name));
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// Every path a file names through `crate::` or `super::` (the words after it up to the first
/// character that is not part of a path), resolved to a module path from the crate root;
/// `super` is taken from the inline module (`mod name { ... }`) a path is in, if any.
fn paths(module: &[String], text: &str) -> Vec<Vec<String>> {
    let inline = inline_modules(text);
    let mut out = Vec::new();
    for (prefix, base) in [("crate::", 0usize), ("super::", 1)] {
        for (at, _) in text.match_indices(prefix) {
            if text[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let tail: String = text[at + prefix.len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let mut here = module.to_vec();
            here.extend(
                inline
                    .iter()
                    .filter(|(start, end, _)| *start < at && at < *end)
                    .map(|(_, _, name)| name.clone()),
            );
            // `super` of a file (or of a mod.rs) is its module's parent.
            let mut path: Vec<String> = if base == 0 {
                Vec::new()
            } else {
                here[..here.len().saturating_sub(1)].to_vec()
            };
            path.extend(tail.split("::").filter(|s| !s.is_empty()).map(String::from));
            out.push(path);
        }
    }
    out
}

#[test]
fn imports_follow_the_layers_and_files_import_no_circle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = root.join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    let mut wrong = Vec::new();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for file in &files {
        let module = module_of(&src, file);
        let Some(top) = module.first() else {
            continue; // lib.rs, main.rs
        };
        if top == "main" || top == "lib" {
            continue;
        }
        let own = layer(top).unwrap_or_else(|| panic!("module {top} has no layer in LAYERS"));
        let text = without_tests(&std::fs::read_to_string(file).unwrap());
        for path in paths(&module, &text) {
            let Some(target) = path.first() else { continue };
            if target != top {
                match layer(target) {
                    Some(l) if l < own => {}
                    _ => wrong.push(format!(
                        "{}: crate::{} ({} must not import {target})",
                        file.strip_prefix(root).unwrap().display(),
                        path.join("::"),
                        top
                    )),
                }
            }
            // The longest prefix of the path that is a file of the same module, other than
            // the importing file itself: an edge for the circle check.
            if let Some(to) = (1..=path.len())
                .rev()
                .map(|n| path[..n].to_vec())
                .find(|p| modules.contains(p))
            {
                if to != module && to.len() > 1 && to.first() == Some(top) {
                    edges.entry(module.clone()).or_default().insert(to);
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the layers:\n{}",
        wrong.join("\n")
    );

    // A circle among files: a depth-first search that meets a file on its own stack.
    fn visit(
        at: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        stack: &mut Vec<Vec<String>>,
        done: &mut BTreeSet<Vec<String>>,
        circles: &mut Vec<String>,
    ) {
        if let Some(i) = stack.iter().position(|m| m == at) {
            let names: Vec<String> = stack[i..].iter().map(|m| m.join("::")).collect();
            circles.push(format!("{} -> {}", names.join(" -> "), at.join("::")));
            return;
        }
        if !done.insert(at.clone()) {
            return;
        }
        stack.push(at.clone());
        for next in edges.get(at).into_iter().flatten() {
            // A module's mod.rs re-exports its children: an edge to a parent module is a use of
            // one of those re-exports, not a circle.
            if !at.starts_with(next) {
                visit(next, edges, stack, done, circles);
            }
        }
        stack.pop();
    }
    let mut circles = Vec::new();
    let mut done = BTreeSet::new();
    for module in edges.keys() {
        visit(module, &edges, &mut Vec::new(), &mut done, &mut circles);
    }
    assert!(
        circles.is_empty(),
        "files that import each other:\n{}",
        circles.join("\n")
    );
}
