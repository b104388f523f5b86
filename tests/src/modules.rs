//! The import graph of one crate's modules, from their source text (sans-io: files are
//! given as `(path relative to src/, text)`), and its circles.
//!
//! A file imports another when it names a path into it: `crate::a::b::X`, `super::x`,
//! `self::x`, or `use x::...` of a child module `x`, in `use` items or inline. A path is
//! resolved to the longest module prefix that is a file of the crate. Comments and the
//! code from a file's first `#[cfg(test)]` on are not read (test modules sit at the end
//! of our files), and `src/bin/` (other crate roots) is left out.

use std::collections::{BTreeMap, BTreeSet};

/// A module path: `["nets", "head"]` for `nets/head.rs`, `[]` for `lib.rs`.
pub type ModPath = Vec<String>;

/// The module a file under `src/` holds; `None` for binaries and non-Rust files.
pub fn module_of(rel: &str) -> Option<ModPath> {
    let rel = rel.strip_suffix(".rs")?;
    if rel.starts_with("bin/") || rel == "main" {
        return None;
    }
    let mut parts: Vec<String> = rel.split('/').map(str::to_owned).collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    Some(parts)
}

/// The text a file's imports are read from: no comments, no tests.
fn code_of(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        let code = line.split("//").next().unwrap_or("");
        out.push_str(code);
        out.push('\n');
    }
    out
}

/// The identifier paths that follow each `anchor::` in `code` (a `{...}` group expanded
/// one level: `crate::{a::X, b}` gives `a::X` and `b`).
fn paths_after(code: &str, anchor: &str) -> Vec<Vec<String>> {
    let mut found = Vec::new();
    let bytes = code.as_bytes();
    let mut from = 0;
    while let Some(i) = code[from..].find(anchor) {
        let at = from + i;
        from = at + anchor.len();
        let before = at.checked_sub(1).map(|j| bytes[j]);
        if before.is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b':') {
            continue;
        }
        let rest = &code[from..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let p = ident_path(item.trim());
                if !p.is_empty() {
                    found.push(p);
                }
            }
        } else {
            found.push(ident_path(rest));
        }
    }
    found
}

/// The leading `a::b::c` of `s`, as segments.
fn ident_path(s: &str) -> Vec<String> {
    let mut segs = Vec::new();
    let mut rest = s;
    loop {
        let n = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        if n == 0 {
            break;
        }
        segs.push(rest[..n].to_owned());
        match rest[n..].strip_prefix("::") {
            Some(r) => rest = r,
            None => break,
        }
    }
    segs
}

/// The paths of a use tree: `a::{b::X, c as d}` gives `(a::b::X, X)` and `(a::c, d)`.
fn expand_use(tree: &str, prefix: &[String], out: &mut Vec<(Vec<String>, String)>) {
    let tree = tree.trim();
    let mut segs = prefix.to_vec();
    let mut rest = tree;
    loop {
        let head = ident_path(rest);
        if head.is_empty() {
            break;
        }
        let consumed: usize = head.iter().map(String::len).sum::<usize>() + 2 * (head.len() - 1);
        segs.extend(head);
        rest = rest[consumed..].trim_start();
        match rest.strip_prefix("::") {
            Some(r) => rest = r.trim_start(),
            None => break,
        }
    }
    if let Some(group) = rest.strip_prefix('{') {
        let inner = group.strip_suffix('}').unwrap_or(group);
        // split at top-level commas
        let (mut depth, mut from) = (0usize, 0usize);
        for (i, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth = depth.saturating_sub(1),
                ',' if depth == 0 => {
                    expand_use(&inner[from..i], &segs, out);
                    from = i + 1;
                }
                _ => {}
            }
        }
        expand_use(&inner[from..], &segs, out);
        return;
    }
    if rest.starts_with('*') {
        out.push((segs, "*".to_owned()));
        return;
    }
    let name = match rest.strip_prefix("as") {
        Some(alias) => ident_path(alias.trim_start()).pop(),
        None => segs.last().cloned(),
    };
    if let Some(name) = name
        && segs.len() > prefix.len()
    {
        out.push((segs, name));
    }
}

/// Every `use` item of `code`: `(is pub, path, name it binds)`.
fn use_items(code: &str) -> Vec<(bool, Vec<String>, String)> {
    let mut items = Vec::new();
    let mut from = 0;
    while let Some(i) = code[from..].find("use ") {
        let at = from + i;
        from = at + 4;
        let before = code[..at].trim_end_matches(' ');
        let word_before = at
            .checked_sub(1)
            .map(|j| code.as_bytes()[j])
            .is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_');
        if word_before {
            continue;
        }
        let public = before.ends_with("pub") || before.ends_with(')') && before.contains("pub(");
        let Some(end) = code[from..].find(';') else {
            break;
        };
        let mut paths = Vec::new();
        expand_use(&code[from..from + end].replace('\n', " "), &[], &mut paths);
        for (p, name) in paths {
            items.push((public, p, name));
        }
    }
    items
}

/// A path as written in module `me`, made absolute (`None` for another crate's).
fn absolute(me: &[String], path: &[String], mods: &BTreeSet<ModPath>) -> Option<ModPath> {
    let first = path.first()?;
    let parent = &me[..me.len().saturating_sub(1)];
    match first.as_str() {
        "crate" => Some(path[1..].to_vec()),
        "self" => Some(me.iter().chain(&path[1..]).cloned().collect()),
        "super" => {
            let ups = path.iter().take_while(|s| *s == "super").count();
            let base = &parent[..parent.len().saturating_sub(ups - 1)];
            Some(base.iter().chain(&path[ups..]).cloned().collect())
        }
        _ => {
            let child: ModPath = me.iter().chain(std::iter::once(first)).cloned().collect();
            mods.contains(&child)
                .then(|| me.iter().chain(path).cloned().collect())
        }
    }
}

/// The file-to-file import graph of a crate's modules. A name a facade re-exports
/// (`pub use error::Result` in `lib.rs`) is followed to the file that defines it.
pub fn import_graph(files: &[(String, String)]) -> BTreeMap<ModPath, BTreeSet<ModPath>> {
    let mods: BTreeSet<ModPath> = files.iter().filter_map(|(p, _)| module_of(p)).collect();
    let codes: Vec<(ModPath, String)> = files
        .iter()
        .filter_map(|(p, t)| module_of(p).map(|m| (m, code_of(t))))
        .collect();
    // module -> re-exported name -> absolute path it names
    let mut reexports: BTreeMap<ModPath, BTreeMap<String, ModPath>> = BTreeMap::new();
    for (me, code) in &codes {
        for (public, path, name) in use_items(code) {
            if let (true, Some(abs)) = (public, absolute(me, &path, &mods)) {
                reexports.entry(me.clone()).or_default().insert(name, abs);
            }
        }
    }
    // the file a path lands in: the longest module prefix, through re-exports
    let resolve = |path: &[String]| -> Option<ModPath> {
        let mut path = path.to_vec();
        for _ in 0..8 {
            let n = (0..=path.len())
                .rev()
                .find(|&n| mods.contains(&path[..n]))?;
            let m = path[..n].to_vec();
            let Some(name) = path.get(n) else {
                return Some(m);
            };
            let named = reexports.get(&m).and_then(|r| r.get(name));
            // `pub use types::*`: a name the module does not export by name comes from there
            let glob = reexports.get(&m).and_then(|r| r.get("*"));
            match (named, glob) {
                (Some(target), _) if *target != path[..=n] => {
                    path = target.iter().chain(&path[n + 1..]).cloned().collect();
                }
                (None, Some(dir)) if *dir != m => {
                    path = dir.iter().chain(&path[n..]).cloned().collect();
                }
                _ => return Some(m),
            }
        }
        None
    };
    let mut graph = BTreeMap::new();
    for (file, code) in &codes {
        let mut targets: Vec<ModPath> = Vec::new();
        for (me, chunk) in inline_chunks(file, code) {
            targets.extend(
                use_items(&chunk)
                    .into_iter()
                    .filter_map(|(_, p, _)| absolute(&me, &p, &mods)),
            );
            for anchor in ["crate", "super", "self"] {
                for p in paths_after(&chunk, &format!("{anchor}::")) {
                    let full: Vec<String> = std::iter::once(anchor.to_owned()).chain(p).collect();
                    targets.extend(absolute(&me, &full, &mods));
                }
            }
        }
        let edges: BTreeSet<ModPath> = targets
            .iter()
            .filter_map(|t| resolve(t))
            .filter(|t| t != file)
            .collect();
        graph.insert(file.clone(), edges);
    }
    graph
}

/// A file's code cut where inline modules (`mod name { ... }`) begin and end: each piece
/// with the module path it is written in (`file` plus the inline modules around it).
fn inline_chunks(file: &[String], code: &str) -> Vec<(ModPath, String)> {
    // the `{` of each `mod name {`, with the name
    let mut opens = BTreeMap::new();
    let mut from = 0;
    while let Some(i) = code[from..].find("mod ") {
        let at = from + i;
        from = at + 4;
        let word_before = at
            .checked_sub(1)
            .map(|j| code.as_bytes()[j])
            .is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_');
        let name = ident_path(code[from..].trim_start()).into_iter().next();
        let after = code[from..].trim_start();
        if let (false, Some(name)) = (word_before, name) {
            let rest = after[name.len()..].trim_start();
            if rest.starts_with('{') {
                opens.insert(code.len() - rest.len(), name);
            }
        }
    }
    let mut out: Vec<(ModPath, String)> = vec![(file.to_vec(), String::new())];
    let mut stack: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    for (i, c) in code.char_indices() {
        let mut changed = false;
        match c {
            '{' => {
                depth += 1;
                if let Some(name) = opens.get(&i) {
                    stack.push((name.clone(), depth));
                    changed = true;
                }
            }
            '}' => {
                if stack.last().is_some_and(|(_, d)| *d == depth) {
                    stack.pop();
                    changed = true;
                }
                depth = depth.saturating_sub(1);
            }
            _ => {}
        }
        if changed {
            let me: ModPath = file
                .iter()
                .cloned()
                .chain(stack.iter().map(|(n, _)| n.clone()))
                .collect();
            out.push((me, String::new()));
        } else if let Some(last) = out.last_mut() {
            last.1.push(c);
        }
    }
    out
}

/// The import circles: each strongly connected set of two or more files (Tarjan).
pub fn circles(graph: &BTreeMap<ModPath, BTreeSet<ModPath>>) -> Vec<Vec<ModPath>> {
    struct State<'a> {
        graph: &'a BTreeMap<ModPath, BTreeSet<ModPath>>,
        index: BTreeMap<&'a ModPath, usize>,
        low: BTreeMap<&'a ModPath, usize>,
        stack: Vec<&'a ModPath>,
        on_stack: BTreeSet<&'a ModPath>,
        out: Vec<Vec<ModPath>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a ModPath) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on_stack.insert(v);
        let graph = s.graph;
        for w in graph.get(v).into_iter().flatten() {
            let Some((w, _)) = graph.get_key_value(w) else {
                continue;
            };
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low[v];
                s.low.insert(v, lv.min(lw));
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low[v];
                s.low.insert(v, lv.min(iw));
            }
        }
        if s.low[v] == s.index[v] {
            let mut set = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                set.push(w.clone());
                if w == v {
                    break;
                }
            }
            if set.len() > 1 {
                set.sort();
                s.out.push(set);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// The functions of a file's code (tests left out) with their length in lines, from
/// the `fn` line to the closing brace: `(name, first line (1-based), lines)`.
pub fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let code = code_of(text);
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let t = t
            .trim_start_matches("pub(crate) ")
            .trim_start_matches("pub(super) ")
            .trim_start_matches("pub ")
            .trim_start_matches("const ")
            .trim_start_matches("async ")
            .trim_start_matches("unsafe ");
        let Some(rest) = t.strip_prefix("fn ") else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        // the body: from the first `{` after the signature to its matching `}`
        let (mut depth, mut opened) = (0usize, false);
        let mut end = None;
        'scan: for (j, l) in lines.iter().enumerate().skip(i) {
            for c in l.chars() {
                match c {
                    ';' if !opened && depth == 0 => break 'scan,
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => {
                        depth = depth.saturating_sub(1);
                        if opened && depth == 0 {
                            end = Some(j);
                            break 'scan;
                        }
                    }
                    _ => {}
                }
            }
        }
        if let Some(end) = end {
            out.push((name, i + 1, end - i + 1));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files(list: &[(&str, &str)]) -> Vec<(String, String)> {
        list.iter()
            .map(|(p, t)| ((*p).to_owned(), (*t).to_owned()))
            .collect()
    }

    #[test]
    fn finds_a_circle_through_groups_super_and_children() {
        let f = files(&[
            ("lib.rs", "pub mod a;\npub mod b;\npub mod n;"),
            ("a.rs", "use crate::{b::X, n};\n// crate::c::Y is a comment"),
            ("b.rs", "fn f() { crate::n::head::g() }"),
            ("n/mod.rs", "mod head;\npub use head::g;"),
            (
                "n/head.rs",
                "use super::super::a::Z;\n#[cfg(test)]\nuse crate::b::T;",
            ),
        ]);
        let g = import_graph(&f);
        let a = vec!["a".to_owned()];
        let b = vec!["b".to_owned()];
        let n = vec!["n".to_owned()];
        let head = vec!["n".to_owned(), "head".to_owned()];
        assert_eq!(g[&a], BTreeSet::from([b.clone(), n.clone()]));
        assert_eq!(g[&b], BTreeSet::from([head.clone()]));
        assert_eq!(g[&n], BTreeSet::from([head.clone()]));
        // `super::super::a` from n/head.rs is `a`; the cfg(test) import is not read
        assert_eq!(g[&head], BTreeSet::from([a.clone()]));
        assert_eq!(circles(&g), vec![vec![a, b, n, head]]);
    }

    #[test]
    fn a_glob_reexport_is_followed_to_its_file() {
        let f = files(&[
            (
                "lib.rs",
                "mod types;\npub mod message;\npub use types::*;\npub use message::Msg;",
            ),
            ("message.rs", "pub trait Msg {}"),
            (
                "types.rs",
                "use crate::Msg;\npub mod std_msgs { use crate::std_msgs::Header; }",
            ),
        ]);
        let g = import_graph(&f);
        assert_eq!(
            g[&vec!["types".to_owned()]],
            BTreeSet::from([vec!["message".to_owned()]])
        );
        assert!(circles(&g).is_empty());
    }

    #[test]
    fn function_lengths_count_from_fn_to_the_closing_brace() {
        let text = "fn a() {\n    let x = 1;\n}\npub async fn b(\n    y: u8,\n) -> u8 {\n    if y > 0 { y } else { 0 }\n}\ntrait T { fn c(&self); }\n#[cfg(test)]\nfn t() {\n}\n";
        assert_eq!(
            function_lengths(text),
            vec![("a".to_owned(), 1, 3), ("b".to_owned(), 4, 5)]
        );
    }

    #[test]
    fn a_tree_has_no_circle() {
        let f = files(&[
            ("lib.rs", "pub mod a;\npub mod b;"),
            ("a.rs", "use crate::b::X;"),
            ("b.rs", "pub struct X;"),
            ("bin/tool.rs", "use crate::a::Y;"),
        ]);
        assert!(circles(&import_graph(&f)).is_empty());
    }
}
