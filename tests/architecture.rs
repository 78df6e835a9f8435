//! The import structure of every crate in the workspace, checked from the sources.
//!
//! Rooms are files, arrows are the `crate::` / `super::` / `self::` paths a file names (in
//! `use` trees and inline), floors are the layers declared below. The test fails when
//!
//! * two files import each other, directly or round a circle;
//! * two top-level modules do;
//! * a module imports one on a higher floor (an arrow back up), or is on no floor at all
//!   (a new module has to be placed);
//! * a source file is over [`MAX_FILE_LINES`] lines before its `#[cfg(test)]` module, or a
//!   function of the daemon is over [`MAX_DAEMON_FN_LINES`] lines.
//!
//! Comments, string literals and `#[cfg(test)]` items are ignored: a doc link is not an import,
//! and tests may reach anywhere. Crates depend on each other only through Cargo, which refuses
//! circles itself. docs/architecture.md draws the floors.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// No source file is longer than this before its `#[cfg(test)]` module.
const MAX_FILE_LINES: usize = 1200;
/// No function under `src/daemon/` is longer than this.
const MAX_DAEMON_FN_LINES: usize = 80;

/// A module path inside one crate: `["daemon", "engine"]`; the crate root is `[]`.
type ModPath = Vec<String>;

/// One crate root to check: where its files are, and its floors, lowest first (each floor a
/// list of top-level module names). An empty floor list only checks for circles.
struct CrateRoot {
    name: &'static str,
    dir: &'static str,
    /// The root file (`lib.rs`, `main.rs`).
    root_file: &'static str,
    /// Directories under `dir` that belong to other crate roots.
    exclude: &'static [&'static str],
    floors: &'static [(&'static str, &'static [&'static str])],
}

const CRATES: &[CrateRoot] = &[
    CrateRoot {
        name: "epuckd (lib)",
        dir: "src",
        root_file: "lib.rs",
        exclude: &["cli", "main.rs"],
        floors: &[
            ("ground", &["validate", "atomic", "frame"]),
            (
                "learning core",
                &[
                    "antigen",
                    "antibody",
                    "rl",
                    "hdc",
                    "seeds",
                    "ais",
                    "config",
                    "paper",
                    "controller",
                    "teleop",
                ],
            ),
            ("protocols and links", &["proto", "link", "virtual_robot"]),
            ("runs and the GA", &["runs", "record", "ga", "trial"]),
            ("sinks", &["observe"]),
            ("daemon", &["daemon"]),
        ],
    },
    CrateRoot {
        name: "epuckd (bin)",
        dir: "src",
        root_file: "main.rs",
        exclude: &[],
        floors: &[],
    },
    CrateRoot {
        name: "epuck-sim",
        dir: "sim/src",
        root_file: "lib.rs",
        exclude: &[],
        floors: &[
            (
                "geometry and the robot",
                &["geom", "epuck", "body", "controller"],
            ),
            ("the world", &["world", "kinematics", "physics", "scene"]),
            (
                "models",
                &[
                    "ir",
                    "camera",
                    "contacts",
                    "supervisor",
                    "config",
                    "rapier_world",
                    "rapier_step",
                ],
            ),
            ("the simulator", &["sim", "render"]),
        ],
    },
    CrateRoot {
        name: "epuck-plot",
        dir: "plot/src",
        root_file: "lib.rs",
        exclude: &[],
        floors: &[],
    },
    CrateRoot {
        name: "epuck-tools (lib)",
        dir: "tools/src",
        root_file: "lib.rs",
        exclude: &["bin"],
        floors: &[
            ("plan", &["plan", "stats", "paper", "inputs", "trace"]),
            ("record", &["record"]),
            ("plots", &["plots", "heatmap"]),
            ("report", &["report", "calibrate", "crosscheck", "ltl"]),
            ("run", &["run"]),
        ],
    },
    CrateRoot {
        name: "bench",
        dir: "tools/src/bin/bench",
        root_file: "main.rs",
        exclude: &[],
        floors: &[],
    },
    CrateRoot {
        name: "experiments",
        dir: "tools/src/bin/experiments",
        root_file: "main.rs",
        exclude: &[],
        floors: &[],
    },
    CrateRoot {
        name: "matrices",
        dir: "tools/src/bin/matrices",
        root_file: "main.rs",
        exclude: &[],
        floors: &[],
    },
];

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The crate's files: module path → (file path, source with comments, strings and test items
/// blanked). Only files reachable as modules of `root_file` are listed (`mod` declarations).
fn crate_files(c: &CrateRoot) -> BTreeMap<ModPath, (PathBuf, String)> {
    let dir = workspace().join(c.dir);
    let mut out = BTreeMap::new();
    let mut todo = vec![(Vec::<String>::new(), dir.join(c.root_file))];
    while let Some((m, path)) = todo.pop() {
        let raw = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let src = strip(&raw);
        // `mod x;` declarations: x.rs or x/mod.rs beside (or below) this file.
        let here = if m.is_empty()
            || path.file_name().is_some_and(|f| f == "mod.rs")
            || path
                .file_name()
                .is_some_and(|f| f == "main.rs" && m.is_empty())
        {
            path.parent().unwrap().to_path_buf()
        } else {
            path.with_extension("")
        };
        for name in mod_declarations(&src) {
            if m.is_empty() && c.exclude.iter().any(|e| *e == name) {
                continue;
            }
            let flat = here.join(format!("{name}.rs"));
            let nested = here.join(&name).join("mod.rs");
            let file = if flat.exists() { flat } else { nested };
            assert!(
                file.exists(),
                "{}: `mod {name};` has no file",
                path.display()
            );
            let mut child = m.clone();
            child.push(name);
            todo.push((child, file));
        }
        out.insert(m, (path, src));
    }
    out
}

/// `mod name;` declarations (not inline modules) in stripped source.
fn mod_declarations(src: &str) -> Vec<String> {
    let toks = tokens(src);
    let mut out = Vec::new();
    for i in 0..toks.len() {
        if toks[i] == "mod"
            && i + 2 < toks.len()
            && is_ident(&toks[i + 1])
            && toks[i + 2] == ";"
            && (i == 0 || toks[i - 1] != "::")
        {
            out.push(toks[i + 1].clone());
        }
    }
    out
}

/// Blanks comments and the contents of string and char literals (keeping newlines, so line
/// numbers hold), and every `#[cfg(test)]` item.
fn strip(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
        } else if c == 'r'
            && (next == Some('"') || next == Some('#'))
            && (i == 0 || !is_ident_char(b[i - 1]))
        {
            // Raw string r"..." / r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            out.push('"');
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                out.push(blank(b[j]));
                j += 1;
            }
            out.push('"');
            // Keep the width: pad what the closing hashes and the prefix took.
            out.extend(std::iter::repeat_n(' ', hashes * 2 + 1));
            i = j;
        } else if c == '"' {
            out.push('"');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
            out.push('"');
            i += 1;
        } else if c == '\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            if next == Some('\\') {
                out.push('\'');
                i += 2;
                while i < b.len() && b[i] != '\'' {
                    out.push(' ');
                    i += 1;
                }
                out.push_str(" '");
                i += 1;
            } else if b.get(i + 2) == Some(&'\'') {
                out.push_str("' '");
                i += 3;
            } else {
                out.push(c);
                i += 1;
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    blank_test_items(&out)
}

/// The index of the `}` that closes the first brace block at or after `from` (or, with
/// `semicolon`, of a `;` met before any brace: an item without a body); `b.len()` if none.
fn item_end(b: &[char], from: usize, semicolon: bool) -> usize {
    let mut depth = 0usize;
    for (j, &c) in b.iter().enumerate().skip(from) {
        match c {
            ';' if semicolon && depth == 0 => return j,
            '{' => depth += 1,
            '}' if depth > 0 => {
                depth -= 1;
                if depth == 0 {
                    return j;
                }
            }
            _ => {}
        }
    }
    b.len()
}

/// Blanks each item that carries `#[cfg(test)]` (a `mod tests { … }`, a test-only `use` or
/// `fn`), brace-matched on the already stripped source.
fn blank_test_items(src: &str) -> String {
    let mut b: Vec<char> = src.chars().collect();
    let pat: Vec<char> = "#[cfg(test)]".chars().collect();
    let mut i = 0;
    while i + pat.len() <= b.len() {
        if b[i..i + pat.len()] != pat[..] {
            i += 1;
            continue;
        }
        let start = i;
        let j = item_end(&b, i + pat.len(), true);
        let end = (j + 1).min(b.len());
        for c in &mut b[start..end] {
            if *c != '\n' {
                *c = ' ';
            }
        }
        i = j + 1;
    }
    b.into_iter().collect()
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

fn is_ident(t: &str) -> bool {
    t.chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
        && t.chars().all(is_ident_char)
}

/// Identifiers, `::` and single punctuation characters.
fn tokens(src: &str) -> Vec<String> {
    let b: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_whitespace() {
            i += 1;
        } else if is_ident_char(c) {
            let s = i;
            while i < b.len() && is_ident_char(b[i]) {
                i += 1;
            }
            out.push(b[s..i].iter().collect());
        } else if c == ':' && b.get(i + 1) == Some(&':') {
            out.push("::".to_string());
            i += 2;
        } else {
            out.push(c.to_string());
            i += 1;
        }
    }
    out
}

/// Every path a file names that starts with `crate`, `super` or `self`, as written (use trees
/// expanded): `["crate", "daemon", "engine", "Daemon"]`.
fn named_paths(src: &str) -> Vec<Vec<String>> {
    let toks = tokens(src);
    let mut out = Vec::new();
    let mut i = 0;
    while i < toks.len() {
        if toks[i] == "use" && (i == 0 || toks[i - 1] != "::") {
            let mut j = i + 1;
            let tree = parse_use_tree(&toks, &mut j, Vec::new());
            out.extend(tree);
            i = j;
            continue;
        }
        if (toks[i] == "crate" || toks[i] == "super" || toks[i] == "self")
            && (i == 0 || toks[i - 1] != "::")
            && toks.get(i + 1).is_some_and(|t| t == "::")
        {
            let mut path = vec![toks[i].clone()];
            let mut j = i + 1;
            while j + 1 < toks.len() && toks[j] == "::" && is_ident(&toks[j + 1]) {
                path.push(toks[j + 1].clone());
                j += 2;
            }
            out.push(path);
            i = j;
            continue;
        }
        i += 1;
    }
    out
}

/// Parses one use tree at `toks[*j]` (after `use` or inside braces) under `prefix`; leaves `*j`
/// after it.
fn parse_use_tree(toks: &[String], j: &mut usize, prefix: Vec<String>) -> Vec<Vec<String>> {
    let mut path = prefix;
    let mut out = Vec::new();
    if toks.get(*j).is_some_and(|t| t == "::") {
        *j += 1;
    }
    loop {
        match toks.get(*j).map(String::as_str) {
            Some("{") => {
                *j += 1;
                loop {
                    match toks.get(*j).map(String::as_str) {
                        Some("}") => {
                            *j += 1;
                            break;
                        }
                        Some(",") => *j += 1,
                        None => return out,
                        _ => out.extend(parse_use_tree(toks, j, path.clone())),
                    }
                }
                return out;
            }
            Some("*") => {
                *j += 1;
                out.push(path);
                return out;
            }
            Some(t) if is_ident(t) => {
                if t == "self" && !path.is_empty() {
                    // `a::{self, …}`: the module itself.
                } else {
                    path.push(t.to_string());
                }
                *j += 1;
                if toks.get(*j).is_some_and(|t| t == "::") {
                    *j += 1;
                    continue;
                }
                if toks.get(*j).is_some_and(|t| t == "as") {
                    *j += 2;
                }
                out.push(path);
                return out;
            }
            _ => {
                out.push(path);
                return out;
            }
        }
    }
}

/// The file a path lands in: the longest prefix that is a module of the crate.
fn resolve(
    from: &ModPath,
    path: &[String],
    mods: &BTreeMap<ModPath, (PathBuf, String)>,
) -> Option<ModPath> {
    let (mut base, rest): (ModPath, &[String]) = match path.first().map(String::as_str) {
        Some("crate") => (Vec::new(), &path[1..]),
        Some("self") => (from.clone(), &path[1..]),
        Some("super") => {
            let mut base = from.clone();
            base.pop();
            let mut rest = &path[1..];
            while rest.first().is_some_and(|s| s == "super") {
                base.pop();
                rest = &rest[1..];
            }
            (base, rest)
        }
        // A relative `use child::X` (2018 paths) names a child module; anything else is
        // another crate.
        Some(first) => {
            let mut child = from.clone();
            child.push(first.to_string());
            if !mods.contains_key(&child) {
                return None;
            }
            (from.clone(), path)
        }
        None => return None,
    };
    base.extend(rest.iter().cloned());
    (0..=base.len())
        .rev()
        .map(|n| base[..n].to_vec())
        .find(|p| mods.contains_key(p))
}

/// Strongly connected components of more than one node (Tarjan, iterative enough for these
/// sizes).
fn circles<N: Ord + Clone>(nodes: &[N], edges: &BTreeMap<N, BTreeSet<N>>) -> Vec<Vec<N>> {
    struct T<'a, N: Ord + Clone> {
        edges: &'a BTreeMap<N, BTreeSet<N>>,
        index: BTreeMap<N, usize>,
        low: BTreeMap<N, usize>,
        stack: Vec<N>,
        on: BTreeSet<N>,
        next: usize,
        out: Vec<Vec<N>>,
    }
    fn visit<N: Ord + Clone>(t: &mut T<'_, N>, v: &N) {
        t.index.insert(v.clone(), t.next);
        t.low.insert(v.clone(), t.next);
        t.next += 1;
        t.stack.push(v.clone());
        t.on.insert(v.clone());
        let succ: Vec<N> = t.edges.get(v).into_iter().flatten().cloned().collect();
        for w in succ {
            if !t.index.contains_key(&w) {
                visit(t, &w);
                let lw = t.low[&w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(&w) {
                let iw = t.index[&w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut c = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(&w);
                let done = &w == v;
                c.push(w);
                if done {
                    break;
                }
            }
            if c.len() > 1 {
                c.sort();
                t.out.push(c);
            }
        }
    }
    let mut t = T {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in nodes {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

/// The file-level import graph of one crate (edges between distinct non-root files).
type Graph = BTreeMap<ModPath, BTreeSet<ModPath>>;

fn import_graph(mods: &BTreeMap<ModPath, (PathBuf, String)>) -> Graph {
    let mut g = Graph::new();
    for (m, (_, src)) in mods {
        for p in named_paths(src) {
            if let Some(t) = resolve(m, &p, mods)
                && &t != m
                && !t.is_empty()
                && !m.is_empty()
            {
                g.entry(m.clone()).or_default().insert(t);
            }
        }
    }
    g
}

fn show(m: &ModPath) -> String {
    if m.is_empty() {
        "(root)".into()
    } else {
        m.join("::")
    }
}

fn check_crate(c: &CrateRoot, problems: &mut Vec<String>) {
    let mods = crate_files(c);
    let g = import_graph(&mods);
    let nodes: Vec<ModPath> = mods.keys().cloned().collect();
    for circle in circles(&nodes, &g) {
        let names: Vec<String> = circle.iter().map(show).collect();
        problems.push(format!(
            "{}: files in a circle: {}",
            c.name,
            names.join(", ")
        ));
    }
    // Top-level modules.
    let mut top = BTreeMap::<String, BTreeSet<String>>::new();
    let mut why = BTreeMap::<(String, String), String>::new();
    for (a, bs) in &g {
        for b in bs {
            if a[0] != b[0] {
                top.entry(a[0].clone()).or_default().insert(b[0].clone());
                why.entry((a[0].clone(), b[0].clone()))
                    .or_insert_with(|| format!("{} -> {}", show(a), show(b)));
            }
        }
    }
    let tops: Vec<String> = mods
        .keys()
        .filter_map(|m| m.first().cloned())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    for circle in circles(&tops, &top) {
        problems.push(format!(
            "{}: top-level modules in a circle: {}",
            c.name,
            circle.join(", ")
        ));
    }
    if c.floors.is_empty() {
        return;
    }
    let floor_of = |name: &str| c.floors.iter().position(|(_, ms)| ms.contains(&name));
    for t in &tops {
        if floor_of(t).is_none() {
            problems.push(format!(
                "{}: module `{t}` is on no floor (add it to tests/architecture.rs)",
                c.name
            ));
        }
    }
    for (_, ms) in c.floors {
        for m in *ms {
            if !tops.iter().any(|t| t == m) {
                problems.push(format!("{}: floor lists `{m}`, which is no module", c.name));
            }
        }
    }
    for (a, bs) in &top {
        for b in bs {
            if let (Some(fa), Some(fb)) = (floor_of(a), floor_of(b))
                && fb > fa
            {
                problems.push(format!(
                    "{}: an arrow back up, {} (floor `{}`) imports {} (floor `{}`): {}",
                    c.name,
                    a,
                    c.floors[fa].0,
                    b,
                    c.floors[fb].0,
                    why[&(a.clone(), b.clone())]
                ));
            }
        }
    }
}

#[test]
fn no_import_circles_and_no_arrow_back_up() {
    let mut problems = Vec::new();
    for c in CRATES {
        check_crate(c, &mut problems);
    }
    assert!(problems.is_empty(), "\n{}", problems.join("\n"));
}

/// Lines before the first `#[cfg(test)]` line.
fn lines_before_tests(raw: &str) -> usize {
    raw.lines()
        .take_while(|l| !l.trim_start().starts_with("#[cfg(test)]"))
        .count()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_source_file_is_over_the_limit() {
    let mut files = Vec::new();
    for d in ["src", "sim/src", "tools/src", "plot/src"] {
        rust_files(&workspace().join(d), &mut files);
    }
    let mut long = Vec::new();
    for f in &files {
        let n = lines_before_tests(&fs::read_to_string(f).unwrap());
        if n > MAX_FILE_LINES {
            long.push(format!("{}: {n} lines", f.display()));
        }
    }
    assert!(files.len() > 100, "found only {} files", files.len());
    assert!(
        long.is_empty(),
        "over {MAX_FILE_LINES} lines before the tests:\n{}",
        long.join("\n")
    );
}

/// Every `fn` in stripped source with the number of lines from its `fn` keyword to the
/// closing brace of its body.
fn function_lengths(src: &str) -> Vec<(String, usize, usize)> {
    let b: Vec<char> = src.chars().collect();
    let line_at = |k: usize| b[..k].iter().filter(|&&c| c == '\n').count() + 1;
    let mut out = Vec::new();
    let mut i = 0;
    while i + 3 < b.len() {
        let word = b[i] == 'f'
            && b[i + 1] == 'n'
            && b[i + 2].is_whitespace()
            && (i == 0 || !is_ident_char(b[i - 1]));
        if !word {
            i += 1;
            continue;
        }
        let mut j = i + 3;
        let name: String = b[j..].iter().take_while(|c| is_ident_char(**c)).collect();
        // The body starts at the first `{` outside parentheses/brackets; a `;` first means a
        // declaration without body.
        let mut paren = 0i32;
        while j < b.len() {
            match b[j] {
                '(' | '[' => paren += 1,
                ')' | ']' => paren -= 1,
                '{' if paren == 0 => break,
                ';' if paren == 0 => break,
                _ => {}
            }
            j += 1;
        }
        if j >= b.len() || b[j] == ';' {
            i = j;
            continue;
        }
        let k = item_end(&b, j, false);
        let (first, last) = (line_at(i), line_at(k.min(b.len() - 1)));
        out.push((name, first, last - first + 1));
        // Nested functions are counted inside their parent too; go on after the keyword.
        i += 2;
    }
    out
}

#[test]
fn no_daemon_function_is_over_the_limit() {
    let mut files = Vec::new();
    rust_files(&workspace().join("src/daemon"), &mut files);
    let mut long = Vec::new();
    for f in &files {
        let src = strip(&fs::read_to_string(f).unwrap());
        for (name, line, n) in function_lengths(&src) {
            if n > MAX_DAEMON_FN_LINES {
                long.push(format!("{}:{line}: fn {name}: {n} lines", f.display()));
            }
        }
    }
    assert!(files.len() > 5);
    assert!(
        long.is_empty(),
        "daemon functions over {MAX_DAEMON_FN_LINES} lines:\n{}",
        long.join("\n")
    );
}

// The checker's own parts, on small inputs whose answers are known: a checker that cannot
// see an import would pass everything.

#[test]
fn the_stripper_blanks_comments_strings_and_test_items_but_keeps_lines() {
    let src = "use crate::a; // crate::b\n/* crate::c\n */ let s = \"crate::d\"; let r = r#\"crate::e\"#;\nlet c = '\"'; fn f<'a>() {}\n#[cfg(test)]\nmod tests {\n    use crate::f;\n}\nuse crate::g;\n";
    let out = strip(src);
    assert_eq!(out.lines().count(), src.lines().count());
    let paths: Vec<String> = named_paths(&out).iter().map(|p| p.join("::")).collect();
    assert_eq!(paths, ["crate::a", "crate::g"]);
}

#[test]
fn use_trees_expand_to_every_path() {
    let toks = "use crate::{a::{self, B}, c::D as E, f::*}; use super::super::g; fn x() { crate::h::i(); }";
    let paths: Vec<String> = named_paths(toks).iter().map(|p| p.join("::")).collect();
    assert_eq!(
        paths,
        [
            "crate::a",
            "crate::a::B",
            "crate::c::D",
            "crate::f",
            "super::super::g",
            "crate::h::i"
        ]
    );
}

#[test]
fn paths_resolve_to_the_longest_module_prefix() {
    let mods: BTreeMap<ModPath, (PathBuf, String)> = [
        vec![],
        vec!["a".to_string()],
        vec!["a".to_string(), "b".to_string()],
        vec!["c".to_string()],
    ]
    .into_iter()
    .map(|m| (m, (PathBuf::new(), String::new())))
    .collect();
    let p = |s: &str| s.split("::").map(String::from).collect::<Vec<_>>();
    let from = p("a::b");
    assert_eq!(resolve(&from, &p("crate::c::X"), &mods), Some(p("c")));
    assert_eq!(resolve(&from, &p("super::Y"), &mods), Some(p("a")));
    assert_eq!(
        resolve(&from, &p("super::super::c::Z"), &mods),
        Some(p("c"))
    );
    assert_eq!(resolve(&from, &p("self::W"), &mods), Some(p("a::b")));
    assert_eq!(resolve(&p("a"), &p("b::V"), &mods), Some(p("a::b")));
    assert_eq!(resolve(&p("a"), &p("serde::V"), &mods), None);
}

#[test]
fn a_circle_and_only_a_circle_is_found() {
    let e = |pairs: &[(u8, u8)]| {
        let mut g = BTreeMap::<u8, BTreeSet<u8>>::new();
        for (a, b) in pairs {
            g.entry(*a).or_default().insert(*b);
        }
        g
    };
    let nodes = [1, 2, 3, 4];
    assert!(circles(&nodes, &e(&[(1, 2), (2, 3), (1, 3), (4, 1)])).is_empty());
    assert_eq!(
        circles(&nodes, &e(&[(1, 2), (2, 3), (3, 1), (4, 1)])),
        vec![vec![1, 2, 3]]
    );
}

#[test]
fn function_lengths_count_from_the_keyword_to_the_closing_brace() {
    let src = "fn a() {\n    let x = { 1 };\n}\n\npub fn b(x: [u8; 2]) -> u8 where u8: Copy {\n    x[0]\n}\nfn c();\n";
    let f = function_lengths(src);
    assert_eq!(f, vec![("a".to_string(), 1, 3), ("b".to_string(), 5, 3)]);
}
