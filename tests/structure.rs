//! The shape of the source tree (issue 20, item 6), read from the files themselves:
//!
//! - no import cycle between the top-level modules of `src/` (`dynamics`, `model`, `added_mass`,
//!   `integrators`, `stability`, `harness`, `error`, `console`, …), nor between the harness'
//!   sub-modules (`scenario`, `run`, `execute`, `claims`, `plots`, `report`, …);
//! - no source file over 1 000 lines, no function over 80 lines, no `macro_rules!` whose body is
//!   over 20 lines (a macro must not fold a long function into a short one).
//!
//! The dependency graph is built from every `use crate::…`, `use super::…`, `use self::…`, a
//! `use` of a child module, and every `crate::…`/`super::…` path in code (comments and string
//! literals are stripped first, so doc links do not count). A path is resolved to the module that
//! defines the item: through `pub use` re-exports of a module file (`crate::Error` is
//! `crate::error`, `crate::harness::RunSpec` is `crate::harness::run`). Each file belongs to the
//! module of its path (`src/harness/claims/checks.rs` is `harness` at the top level and `claims`
//! among the harness' sub-modules); a file's own `mod x { … }` blocks (its unit tests) resolve
//! `super::` against that nesting.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Longest allowed source file, in lines.
const MAX_FILE_LINES: usize = 1000;
/// Longest allowed function item (signature to closing brace), in lines.
const MAX_FN_LINES: usize = 80;
/// Longest allowed `macro_rules!` item, in lines.
const MAX_MACRO_LINES: usize = 20;

/// One source file: its path relative to the crate, its module path, its text with comments and
/// literals blanked (newlines kept, so line numbers hold) and its raw line count.
struct Source {
    rel: String,
    module: Vec<String>,
    code: String,
    lines: usize,
}

fn sources() -> Vec<Source> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    collect(&root.join("src"), &mut files);
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let text = fs::read_to_string(&path).unwrap();
            let rel = path
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            Source {
                module: module_of(&rel),
                code: strip(&text),
                lines: text.lines().count(),
                rel,
            }
        })
        .collect()
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            collect(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// `src/harness/claims/checks.rs` → `[harness, claims, checks]`; `mod.rs` names its folder;
/// `src/lib.rs` is the crate root (`[]`); `src/main.rs` is the binary (`[main]`).
fn module_of(rel: &str) -> Vec<String> {
    let inner = rel
        .strip_prefix("src/")
        .unwrap()
        .strip_suffix(".rs")
        .unwrap();
    let mut parts: Vec<String> = inner.split('/').map(str::to_string).collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts
}

/// Blanks comments, string, byte-string, raw-string and char literals with spaces, keeping
/// newlines (line numbers and brace structure of the code stay as they were).
fn strip(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |out: &mut String, s: &[char]| {
        for &ch in s {
            out.push(if ch == '\n' { '\n' } else { ' ' });
        }
    };
    while i < c.len() {
        let rest = &c[i..];
        let end = if rest.starts_with(&['/', '/']) {
            i + rest.iter().position(|&ch| ch == '\n').unwrap_or(rest.len())
        } else if rest.starts_with(&['/', '*']) {
            block_comment_end(&c, i)
        } else if let Some(end) = raw_string_end(&c, i) {
            end
        } else if c[i] == '"' || (c[i] == 'b' && rest.get(1) == Some(&'"')) {
            quoted_end(&c, i + usize::from(c[i] == 'b'), '"')
        } else if c[i] == '\'' && is_char_literal(&c, i) {
            quoted_end(&c, i, '\'')
        } else {
            out.push(c[i]);
            i += 1;
            continue;
        };
        blank(&mut out, &c[i..end]);
        i = end;
    }
    out
}

fn block_comment_end(c: &[char], start: usize) -> usize {
    let (mut depth, mut i) = (0usize, start);
    while i < c.len() {
        if c[i..].starts_with(&['/', '*']) {
            depth += 1;
            i += 2;
        } else if c[i..].starts_with(&['*', '/']) {
            depth -= 1;
            i += 2;
            if depth == 0 {
                return i;
            }
        } else {
            i += 1;
        }
    }
    c.len()
}

/// The end of a raw string `r"…"`, `r#"…"#`, `br#"…"#` starting at `i`, if one starts there.
fn raw_string_end(c: &[char], i: usize) -> Option<usize> {
    if i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_') {
        return None;
    }
    let mut j = i;
    if c.get(j) == Some(&'b') {
        j += 1;
    }
    if c.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let hashes = c[j..].iter().take_while(|&&ch| ch == '#').count();
    j += hashes;
    if c.get(j) != Some(&'"') {
        return None;
    }
    j += 1;
    while j < c.len() {
        if c[j] == '"'
            && c[j + 1..]
                .iter()
                .take(hashes)
                .filter(|&&ch| ch == '#')
                .count()
                == hashes
        {
            return Some(j + 1 + hashes);
        }
        j += 1;
    }
    Some(c.len())
}

fn quoted_end(c: &[char], start: usize, quote: char) -> usize {
    let mut i = start + 1;
    while i < c.len() {
        match c[i] {
            '\\' => i += 2,
            ch if ch == quote => return i + 1,
            _ => i += 1,
        }
    }
    c.len()
}

/// A `'` opens a char literal (`'a'`, `'\n'`, `'\u{..}'`) rather than a lifetime (`'a`).
fn is_char_literal(c: &[char], i: usize) -> bool {
    matches!(
        (c.get(i + 1), c.get(i + 2)),
        (Some('\\'), _) | (Some(_), Some('\''))
    )
}

/// A reference found in a file: the absolute module path it names (before re-exports are
/// followed) and its line.
struct Reference {
    path: Vec<String>,
    line: usize,
}

fn is_ident(ch: char) -> bool {
    ch.is_alphanumeric() || ch == '_'
}

/// The inline `mod name {` blocks of a file, as (start offset, end offset, name), so that
/// `super::` inside a file's unit tests resolves against the file's module.
fn inline_mods(code: &str) -> Vec<(usize, usize, String)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    for (at, _) in code.match_indices("mod ") {
        if at > 0 && is_ident(b[at - 1] as char) {
            continue;
        }
        let rest = &code[at + 4..];
        let name: String = rest
            .trim_start()
            .chars()
            .take_while(|&ch| is_ident(ch))
            .collect();
        let after = rest.trim_start()[name.len()..].trim_start();
        if name.is_empty() || !after.starts_with('{') {
            continue;
        }
        let open = code.len() - after.len();
        out.push((open, matching_brace(b, open), name));
    }
    out
}

/// The offset of the `}` matching the `{` at `open`.
fn matching_brace(b: &[u8], open: usize) -> usize {
    let mut depth = 0usize;
    for (k, &ch) in b.iter().enumerate().skip(open) {
        match ch {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return k;
                }
            }
            _ => {}
        }
    }
    b.len()
}

/// The module in scope at `offset`: the file's module plus the inline modules enclosing it.
fn scope_at(src: &Source, mods: &[(usize, usize, String)], offset: usize) -> Vec<String> {
    let mut scope = src.module.clone();
    for (open, close, name) in mods {
        if *open < offset && offset < *close {
            scope.push(name.clone());
        }
    }
    scope
}

/// The child modules a file declares (`mod x;` or `mod x {`).
fn declared_children(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in code.lines() {
        let t = line.trim_start();
        let t = t
            .strip_prefix("pub ")
            .or_else(|| t.strip_prefix("pub(crate) "))
            .unwrap_or(t);
        if let Some(rest) = t.strip_prefix("mod ") {
            let name: String = rest.chars().take_while(|&ch| is_ident(ch)).collect();
            out.insert(name);
        }
    }
    out
}

/// Splits a `use` tree (`a::{b::{c, d as e}, f}`) into its full paths.
fn expand_use_tree(tree: &str) -> Vec<Vec<String>> {
    // Drop renames (`x as y`), then whitespace.
    let spaced = tree
        .replace(',', " , ")
        .replace('{', " { ")
        .replace('}', " } ");
    let mut words = spaced.split_whitespace();
    let mut tree = String::new();
    while let Some(w) = words.next() {
        if w == "as" {
            words.next();
        } else {
            tree.push_str(w);
        }
    }
    let mut out = Vec::new();
    expand_into(&tree, Vec::new(), &mut out);
    out
}

fn expand_into(tree: &str, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    if let Some(open) = tree.find('{') {
        let mut base = prefix.clone();
        base.extend(segments(tree[..open].trim_end_matches("::")));
        let inner = &tree[open + 1..tree.rfind('}').unwrap()];
        let mut depth = 0;
        let mut start = 0;
        for (k, ch) in inner.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand_into(&inner[start..k], base.clone(), out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand_into(&inner[start..], base, out);
    } else if !tree.is_empty() {
        let mut path = prefix;
        let path_tail: Vec<String> = segments(tree);
        path.extend(path_tail.into_iter().filter(|s| s != "self"));
        out.push(path);
    }
}

fn segments(path: &str) -> Vec<String> {
    path.split("::")
        .filter(|s| !s.is_empty() && *s != "*")
        .map(str::to_string)
        .collect()
}

/// Makes `path` (as written in scope `scope`) absolute; `None` for an external crate.
fn absolute(path: &[String], scope: &[String], children: &BTreeSet<String>) -> Option<Vec<String>> {
    let first = path.first()?;
    let mut base: Vec<String> = match first.as_str() {
        "crate" => Vec::new(),
        "self" => scope.to_vec(),
        "super" => {
            let mut s = scope.to_vec();
            let mut rest = path;
            while rest.first().is_some_and(|p| p == "super") {
                s.pop();
                rest = &rest[1..];
            }
            s.extend(rest.iter().cloned());
            return Some(s);
        }
        name if children.contains(name) => {
            let mut s = scope.to_vec();
            s.push(name.to_string());
            s.extend(path[1..].iter().cloned());
            return Some(s);
        }
        _ => return None,
    };
    base.extend(path[1..].iter().cloned());
    Some(base)
}

/// Every reference of one file, as absolute paths.
fn references(src: &Source) -> Vec<Reference> {
    let code = &src.code;
    let mods = inline_mods(code);
    let children = declared_children(code);
    let line_of = |offset: usize| code[..offset].matches('\n').count() + 1;
    let mut out = Vec::new();
    let b = code.as_bytes();
    // `use` statements (with their trees).
    for (at, _) in code.match_indices("use ") {
        if at > 0 && (is_ident(b[at - 1] as char) || b[at - 1] == b':') {
            continue;
        }
        let Some(len) = code[at..].find(';') else {
            continue;
        };
        let scope = scope_at(src, &mods, at);
        for path in expand_use_tree(&code[at + 4..at + len]) {
            if let Some(abs) = absolute(&path, &scope, &children) {
                out.push(Reference {
                    path: abs,
                    line: line_of(at),
                });
            }
        }
    }
    // Paths in code: `crate::a::b`, `super::a`, `super::super::a`.
    for start in ["crate::", "super::"] {
        for (at, _) in code.match_indices(start) {
            if at > 0 && (is_ident(b[at - 1] as char) || b[at - 1] == b':') {
                continue;
            }
            let len = code[at..]
                .find(|ch: char| !(is_ident(ch) || ch == ':'))
                .unwrap_or(code.len() - at);
            let path = segments(&code[at..at + len]);
            let scope = scope_at(src, &mods, at);
            if let Some(abs) = absolute(&path, &scope, &children) {
                out.push(Reference {
                    path: abs,
                    line: line_of(at),
                });
            }
        }
    }
    out
}

/// The modules of the crate (every file's module path) and the `pub use` re-exports of each:
/// module → (name → absolute path it re-exports).
struct Crate {
    modules: BTreeSet<Vec<String>>,
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
}

fn crate_of(sources: &[Source]) -> Crate {
    let modules = sources.iter().map(|s| s.module.clone()).collect();
    let mut reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>> = BTreeMap::new();
    for src in sources {
        let children = declared_children(&src.code);
        for (at, _) in src.code.match_indices("pub use ") {
            let Some(len) = src.code[at..].find(';') else {
                continue;
            };
            for path in expand_use_tree(&src.code[at + 8..at + len]) {
                if let Some(abs) = absolute(&path, &src.module, &children) {
                    let name = abs.last().cloned().unwrap_or_default();
                    reexports
                        .entry(src.module.clone())
                        .or_default()
                        .insert(name, abs);
                }
            }
        }
    }
    Crate { modules, reexports }
}

/// The module (a file's module path) that defines what `path` names: its longest prefix that is a
/// module, with re-exports of that module followed.
fn defining_module(krate: &Crate, path: &[String]) -> Vec<String> {
    let mut path = path.to_vec();
    for _ in 0..16 {
        let k = (0..=path.len())
            .rev()
            .find(|&k| krate.modules.contains(&path[..k]))
            .unwrap_or(0);
        let module = path[..k].to_vec();
        let Some(next) = path.get(k) else {
            return module;
        };
        match krate.reexports.get(&module).and_then(|m| m.get(next)) {
            Some(target) if target != &path[..=k] => {
                let mut resolved = target.clone();
                resolved.extend(path[k + 1..].iter().cloned());
                path = resolved;
            }
            _ => return module,
        }
    }
    path
}

/// An edge of a graph with the places that make it: (file, line) list.
type Graph = BTreeMap<String, BTreeMap<String, Vec<(String, usize)>>>;

/// The graph between the modules at `depth` below `parent` (`[]`, 0: top level; `[harness]`:
/// the harness' sub-modules). Files outside `parent` or at its root file are not nodes.
fn graph(sources: &[Source], krate: &Crate, parent: &[String]) -> Graph {
    let node = |m: &[String]| -> Option<String> {
        if m.len() > parent.len() && m.starts_with(parent) {
            Some(m[parent.len()].clone())
        } else {
            None
        }
    };
    let mut g = Graph::new();
    for src in sources.iter().filter(|s| s.rel != "src/main.rs") {
        let Some(from) = node(&src.module) else {
            continue;
        };
        g.entry(from.clone()).or_default();
        for r in references(src) {
            let target = defining_module(krate, &r.path);
            let Some(to) = node(&target) else { continue };
            if to != from {
                g.entry(from.clone())
                    .or_default()
                    .entry(to)
                    .or_default()
                    .push((src.rel.clone(), r.line));
            }
        }
    }
    g
}

/// The strongly connected components of more than one node (Tarjan).
fn cycles(g: &Graph) -> Vec<Vec<String>> {
    struct State<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on.insert(v);
        let targets: Vec<&'a str> =
            s.g.get(v)
                .map(|m| m.keys().map(String::as_str).collect())
                .unwrap_or_default();
        for w in targets {
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = State {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// The edges inside each cycle, with the first place that makes each, as a message.
fn describe(g: &Graph, comps: &[Vec<String>]) -> String {
    let mut msg = String::new();
    for comp in comps {
        msg += &format!("cycle among {{{}}}:\n", comp.join(", "));
        for from in comp {
            for (to, places) in &g[from] {
                if comp.contains(to) {
                    let (file, line) = &places[0];
                    msg += &format!(
                        "  {from} -> {to}  ({file}:{line}{})\n",
                        if places.len() > 1 {
                            format!(" and {} more", places.len() - 1)
                        } else {
                            String::new()
                        }
                    );
                }
            }
        }
    }
    msg
}

fn assert_acyclic(parent: &[String], what: &str) {
    let sources = sources();
    let krate = crate_of(&sources);
    let g = graph(&sources, &krate, parent);
    assert!(
        g.len() > 3,
        "{what}: found only {:?}",
        g.keys().collect::<Vec<_>>()
    );
    let comps = cycles(&g);
    assert!(
        comps.is_empty(),
        "import cycles between the {what}:\n{}",
        describe(&g, &comps)
    );
}

#[test]
fn top_level_modules_import_no_cycle() {
    assert_acyclic(&[], "top-level modules of src/");
}

/// The top-level modules from the bottom up (docs: "lower layers never import higher ones"); a
/// module may import its own layer (cycles are caught above) and the layers below.
const LAYERS: [&[&str]; 7] = [
    &["error"],
    &["console", "expr"],
    &["dynamics"],
    &["model", "added_mass"],
    &["integrators"],
    &["stability"],
    &["harness"],
];

#[test]
fn top_level_modules_import_only_lower_layers() {
    let sources = sources();
    let krate = crate_of(&sources);
    let g = graph(&sources, &krate, &[]);
    let layer = |m: &str| LAYERS.iter().position(|l| l.contains(&m));
    let mut bad = Vec::new();
    for (from, targets) in &g {
        let Some(lf) = layer(from) else {
            bad.push(format!(
                "{from}: not in LAYERS (place it in tests/structure.rs)"
            ));
            continue;
        };
        for (to, places) in targets {
            if layer(to).is_none_or(|lt| lt > lf) {
                let (file, line) = &places[0];
                bad.push(format!("{from} -> {to} ({file}:{line})"));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "imports of higher layers:\n{}",
        bad.join("\n")
    );
}

#[test]
fn harness_submodules_import_no_cycle() {
    assert_acyclic(&["harness".to_string()], "harness' sub-modules");
}

#[test]
fn cycle_finder_finds_a_known_cycle() {
    let mut g = Graph::new();
    let place = vec![("x.rs".to_string(), 1)];
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")] {
        g.entry(a.into())
            .or_default()
            .insert(b.into(), place.clone());
    }
    g.entry("d".into()).or_default();
    assert_eq!(
        cycles(&g),
        vec![vec!["a".to_string(), "b".into(), "c".into()]]
    );
}

#[test]
fn use_trees_and_reexports_resolve() {
    let paths = expand_use_tree("crate::harness::{claims::{checks::Check, self}, run as r, *}");
    let want: Vec<Vec<String>> = [
        &["crate", "harness", "claims", "checks", "Check"][..],
        &["crate", "harness", "claims"],
        &["crate", "harness", "run"],
        &["crate", "harness"],
    ]
    .iter()
    .map(|p| p.iter().map(|s| s.to_string()).collect())
    .collect();
    assert_eq!(paths, want);
    let sources = sources();
    let krate = crate_of(&sources);
    let path = |p: &[&str]| p.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert_eq!(defining_module(&krate, &path(&["Error"])), path(&["error"]));
}

/// The parser sees imports that are there (a parser that found none would pass every check).
#[test]
fn graph_sees_known_imports() {
    let sources = sources();
    let krate = crate_of(&sources);
    let top = graph(&sources, &krate, &[]);
    let harness = graph(&sources, &krate, &["harness".to_string()]);
    for (g, from, to) in [
        (&top, "harness", "stability"),
        (&top, "stability", "model"),
        (&top, "integrators", "dynamics"),
        (&top, "console", "error"),
        (&harness, "report", "execute"),
        (&harness, "claims", "scenario"),
        (&harness, "files", "publish"),
    ] {
        assert!(
            g.get(from).is_some_and(|t| t.contains_key(to)),
            "{from} -> {to} not seen"
        );
    }
}

#[test]
fn no_source_file_over_1000_lines() {
    let long: Vec<String> = sources()
        .iter()
        .filter(|s| s.lines > MAX_FILE_LINES)
        .map(|s| format!("{}: {} lines", s.rel, s.lines))
        .collect();
    assert!(
        long.is_empty(),
        "files over {MAX_FILE_LINES} lines:\n{}",
        long.join("\n")
    );
}

/// The items opened by `keyword` (`fn`, `macro_rules!`) in a file with a body in braces, as
/// (name, first line, last line).
fn items(code: &str, keyword: &str) -> Vec<(String, usize, usize)> {
    let b = code.as_bytes();
    let line_of = |offset: usize| code[..offset].matches('\n').count() + 1;
    let mut out = Vec::new();
    for (at, _) in code.match_indices(keyword) {
        let end = at + keyword.len();
        let before_ok = at == 0 || !is_ident(b[at - 1] as char);
        let rest = &code[end..];
        let name: String = rest
            .trim_start()
            .chars()
            .take_while(|&ch| is_ident(ch))
            .collect();
        if !before_ok || name.is_empty() || !rest.starts_with(char::is_whitespace) {
            continue;
        }
        // The body: the first `{` outside parentheses and brackets; a `;` there first is a
        // declaration without a body (a trait method).
        let mut depth = 0i32;
        let mut open = None;
        for (k, &ch) in b.iter().enumerate().skip(end) {
            match ch {
                b'(' | b'[' => depth += 1,
                b')' | b']' => depth -= 1,
                b'{' if depth == 0 => {
                    open = Some(k);
                    break;
                }
                b';' if depth == 0 => break,
                _ => {}
            }
        }
        if let Some(open) = open {
            out.push((name, line_of(at), line_of(matching_brace(b, open))));
        }
    }
    out
}

fn long_items(keyword: &str, max: usize) -> Vec<String> {
    let mut long = Vec::new();
    for src in sources() {
        for (name, first, last) in items(&src.code, keyword) {
            let n = last - first + 1;
            if n > max {
                long.push(format!("{}:{first}: {keyword} {name}: {n} lines", src.rel));
            }
        }
    }
    long
}

#[test]
fn no_function_over_80_lines() {
    let long = long_items("fn", MAX_FN_LINES);
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn no_long_macro_rules() {
    let long = long_items("macro_rules!", MAX_MACRO_LINES);
    assert!(
        long.is_empty(),
        "macro_rules! over {MAX_MACRO_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn item_finder_measures_functions() {
    let code =
        strip("trait T { fn a(&self); }\nfn f(x: [u8; 2]) -> u8 {\n  let s = \"}\";\n  x[0]\n}\n");
    assert_eq!(items(&code, "fn"), vec![("f".to_string(), 2, 5)]);
}

/// Doc links count too: a lower layer's documentation that links `crate::<higher module>` makes
/// `cargo doc` of it depend on that module. Every `crate::X` in a comment of a top-level module
/// must name X's own layer or a lower one.
#[test]
fn doc_links_point_only_to_lower_layers() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let layer = |m: &str| LAYERS.iter().position(|l| l.contains(&m));
    let mut bad = Vec::new();
    for src in sources() {
        let Some(from) = src.module.first().filter(|m| layer(m).is_some()) else {
            continue;
        };
        let text = fs::read_to_string(root.join(&src.rel)).unwrap();
        for (i, line) in text.lines().enumerate() {
            let Some(comment) = line.trim_start().strip_prefix("//") else {
                continue;
            };
            for (at, _) in comment.match_indices("crate::") {
                let to: String = comment[at + 7..]
                    .chars()
                    .take_while(|c| is_ident(*c))
                    .collect();
                if layer(&to).is_some_and(|lt| lt > layer(from).unwrap()) {
                    bad.push(format!("{}:{}: {from} -> {to}", src.rel, i + 1));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "doc links to higher layers:\n{}",
        bad.join("\n")
    );
}
