//! The architecture as tests (ARCHITECTURE.md): every `crate::…` path in
//! `src/` points to its own layer or one below; no two files import each
//! other, directly or round a loop; no function is over 100 lines.
//!
//! The source is read with a small lexer (comments and string literals
//! dropped), so a path in a doc comment or a message does not count.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first: a module may use its own layer and those below.
const LAYERS: &[(&str, &[&str])] = &[
    ("foundation", &["error", "tolerances", "par", "progress", "reduce", "limits"]),
    ("engine", &["engine"]),
    ("model", &["model"]),
    ("simulate", &["simulate"]),
    ("config", &["config"]),
    ("runs", &["runs"]),
    ("design", &["design"]),
    ("output", &["output"]),
    ("commands", &["commands"]),
    ("batch", &["batch"]),
    ("cli", &["cli"]),
];

/// The longest function allowed, in lines (signature to closing brace).
const MAX_FN_LINES: usize = 100;

fn layer_of(top: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, mods)| mods.contains(&top))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read src") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source with comments removed and string/char literals emptied
/// (newlines kept, so line numbers stay).
fn strip(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if b[i] == '\n' {
                        out.push('\n');
                    }
                    i += 1;
                }
            }
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && !prev_is_ident(&b, i) {
            // Raw string r#"…"#.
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
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                if b[j] == '\n' {
                    out.push('\n');
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c == '"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != '"' {
                if b[j] == '\\' {
                    j += 1;
                }
                if b.get(j) == Some(&'\n') {
                    out.push('\n');
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j + 1;
        } else if c == '\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            let close = if next == Some('\\') {
                (i + 2..b.len().min(i + 12)).find(|&k| b[k] == '\'')
            } else if b.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(k) => {
                    out.push_str("' '");
                    i = k + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn prev_is_ident(b: &[char], i: usize) -> bool {
    i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_')
}

/// Every path rooted at `root::` (`crate` or `super`) in stripped source,
/// with `{…}` use-groups expanded: the segments after the root.
fn paths_from(src: &str, root: &str) -> Vec<(usize, Vec<String>)> {
    let b: Vec<char> = src.chars().collect();
    let pat: Vec<char> = format!("{root}::").chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i + pat.len() <= b.len() {
        if b[i..i + pat.len()] == pat[..] && !prev_is_ident(&b, i) && (i == 0 || b[i - 1] != ':') {
            let line = b[..i].iter().filter(|&&c| c == '\n').count() + 1;
            let mut j = i + pat.len();
            let mut prefix = Vec::new();
            // `super::super::…`
            while root == "super" && b[j..].starts_with(&pat[..]) {
                prefix.push("super".to_string());
                j += pat.len();
            }
            for p in tree(&b, &mut j) {
                let mut full = prefix.clone();
                full.extend(p);
                out.push((line, full));
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

/// A use-tree at `b[*j..]`: `a::b::c`, `a::{b, c::d}`, `{a, b}`.
fn tree(b: &[char], j: &mut usize) -> Vec<Vec<String>> {
    let skip_ws = |j: &mut usize| {
        while *j < b.len() && b[*j].is_whitespace() {
            *j += 1;
        }
    };
    skip_ws(j);
    if b.get(*j) == Some(&'{') {
        *j += 1;
        let mut all = Vec::new();
        loop {
            skip_ws(j);
            match b.get(*j) {
                None => break,
                Some('}') => {
                    *j += 1;
                    break;
                }
                Some(',') => *j += 1,
                _ => {
                    let before = *j;
                    all.extend(tree(b, j));
                    if *j == before {
                        *j += 1;
                    }
                }
            }
        }
        return all;
    }
    let start = *j;
    while *j < b.len() && (b[*j].is_alphanumeric() || b[*j] == '_') {
        *j += 1;
    }
    if *j == start {
        return vec![];
    }
    let seg: String = b[start..*j].iter().collect();
    if b.get(*j) == Some(&':') && b.get(*j + 1) == Some(&':') {
        *j += 2;
        let rest = tree(b, j);
        if rest.is_empty() {
            return vec![vec![seg]];
        }
        return rest
            .into_iter()
            .map(|mut r| {
                r.insert(0, seg.clone());
                r
            })
            .collect();
    }
    vec![vec![seg]]
}

/// A source file and its module path (`["engine", "scalar", "solve"]`).
struct SrcFile {
    path: PathBuf,
    module: Vec<String>,
    text: String,
}

fn sources() -> Vec<SrcFile> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let rel = p.strip_prefix(&src).expect("under src");
            let mut module: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
            let last = module.pop().expect("file name");
            let stem = last.trim_end_matches(".rs");
            if stem != "mod" && stem != "lib" && stem != "main" {
                module.push(stem.to_string());
            }
            let text = strip(&std::fs::read_to_string(&p).expect("read"));
            SrcFile { path: rel.to_path_buf(), module, text }
        })
        .collect()
}

#[test]
fn layers_only_import_downward() {
    let mut violations = Vec::new();
    let mut unknown = BTreeSet::new();
    for f in sources() {
        let Some(top) = f.module.first() else { continue };
        let Some(own) = layer_of(top) else {
            unknown.insert(top.clone());
            continue;
        };
        for (line, p) in paths_from(&f.text, "crate") {
            let Some(target) = p.first() else { continue };
            match layer_of(target) {
                Some(t) if t > own => violations.push(format!(
                    "src/{}:{line}: crate::{} ({} layer) from the {} layer",
                    f.path.display(),
                    p.join("::"),
                    LAYERS[t].0,
                    LAYERS[own].0
                )),
                Some(_) => {}
                None if target.chars().next().is_some_and(char::is_uppercase) => {} // crate::EtdeError
                None => {
                    unknown.insert(target.clone());
                }
            }
        }
    }
    assert!(unknown.is_empty(), "modules missing from the layer table (tests/architecture.rs): {unknown:?}");
    assert!(violations.is_empty(), "imports from a layer above:\n{}", violations.join("\n"));
}

/// Items a `mod.rs` re-exports from each child: `pub use child::{A, B}`.
fn reexports(f: &SrcFile) -> BTreeMap<String, String> {
    let mut map = BTreeMap::new();
    for stmt in f.text.split(';') {
        let s = stmt.trim();
        let Some(rest) = s.strip_prefix("pub use ").or_else(|| s.strip_prefix("pub(crate) use ")) else {
            continue;
        };
        let b: Vec<char> = rest.chars().collect();
        let mut j = 0;
        for p in tree(&b, &mut j) {
            if p.len() >= 2 && p[0] != "crate" && p[0] != "super" {
                map.insert(p.last().cloned().unwrap_or_default(), p[0].clone());
            }
        }
    }
    map
}

/// The file a path from module `from` lands in (`root`: `crate` or `super`).
fn resolve(from: &[String], root: &str, p: &[String], files: &[SrcFile], ix: &Index) -> Option<usize> {
    let mut cur: Vec<String> = if root == "crate" { vec![] } else { from.to_vec() };
    let mut segs = p;
    if root == "super" {
        // `super` of `a::b` (file a/b.rs or folder a/b/mod.rs) is `a`.
        cur.pop();
        while segs.first().is_some_and(|s| s == "super") {
            cur.pop();
            segs = &segs[1..];
        }
    }
    let mut best = ix.modules.get(&cur).map(|&i| (i, 0));
    for (k, s) in segs.iter().enumerate() {
        cur.push(s.clone());
        match ix.modules.get(&cur) {
            Some(&i) => best = Some((i, k + 1)),
            None => break,
        }
    }
    let (file, used) = best?;
    // Follow a mod.rs re-export to the child that defines the item.
    let child = segs.get(used).and_then(|item| ix.exports[file].get(item));
    let via = child.and_then(|c| {
        let mut m = files[file].module.clone();
        m.push(c.clone());
        ix.modules.get(&m).copied()
    });
    Some(via.unwrap_or(file))
}

/// Module paths to files, and each file's re-exports.
struct Index {
    modules: BTreeMap<Vec<String>, usize>,
    exports: Vec<BTreeMap<String, String>>,
}

/// Strongly connected components of more than one file (Tarjan).
struct Tarjan<'a> {
    edges: &'a [BTreeSet<usize>],
    index: Vec<usize>,
    low: Vec<usize>,
    on_stack: Vec<bool>,
    stack: Vec<usize>,
    next: usize,
    cycles: Vec<Vec<usize>>,
}

impl Tarjan<'_> {
    fn visit(&mut self, v: usize) {
        self.index[v] = self.next;
        self.low[v] = self.next;
        self.next += 1;
        self.stack.push(v);
        self.on_stack[v] = true;
        for &w in self.edges[v].iter() {
            if self.index[w] == usize::MAX {
                self.visit(w);
                self.low[v] = self.low[v].min(self.low[w]);
            } else if self.on_stack[w] {
                self.low[v] = self.low[v].min(self.index[w]);
            }
        }
        if self.low[v] == self.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = self.stack.pop() {
                self.on_stack[w] = false;
                comp.push(w);
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                self.cycles.push(comp);
            }
        }
    }
}

fn cycles(edges: &[BTreeSet<usize>]) -> Vec<Vec<usize>> {
    let n = edges.len();
    let mut t = Tarjan {
        edges,
        index: vec![usize::MAX; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        cycles: Vec::new(),
    };
    for v in 0..n {
        if t.index[v] == usize::MAX {
            t.visit(v);
        }
    }
    t.cycles
}

#[test]
fn no_import_cycles_between_files() {
    let files = sources();
    let ix = Index {
        modules: files.iter().enumerate().map(|(i, f)| (f.module.clone(), i)).collect(),
        exports: files.iter().map(reexports).collect(),
    };
    let mut edges: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); files.len()];
    for (i, f) in files.iter().enumerate() {
        let is_mod = f.path.file_name().is_some_and(|n| n == "mod.rs" || n == "lib.rs");
        // A mod.rs's `pub use child::…` re-exports are not dependencies.
        let body: String = if is_mod {
            f.text
                .split(';')
                .filter(|s| {
                    !s.trim_start().starts_with("pub use") && !s.trim_start().starts_with("pub(crate) use")
                })
                .collect::<Vec<_>>()
                .join(";")
        } else {
            f.text.clone()
        };
        for root in ["crate", "super"] {
            for (_, p) in paths_from(&body, root) {
                match resolve(&f.module, root, &p, &files, &ix) {
                    Some(t) if t != i && !files[t].module.is_empty() => {
                        edges[i].insert(t);
                    }
                    _ => {}
                }
            }
        }
    }
    let report: Vec<String> = cycles(&edges)
        .iter()
        .map(|c| {
            c.iter().map(|&k| format!("src/{}", files[k].path.display())).collect::<Vec<_>>().join(" ↔ ")
        })
        .collect();
    assert!(report.is_empty(), "files that import each other (round a loop):\n{}", report.join("\n"));
}

#[test]
fn no_function_is_over_100_lines() {
    let mut long = Vec::new();
    for f in sources() {
        let lines: Vec<&str> = f.text.lines().collect();
        let mut k = 0;
        while k < lines.len() {
            let t = lines[k].trim_start();
            let is_fn = t.starts_with("fn ")
                || t.starts_with("pub fn ")
                || t.starts_with("pub(crate) fn ")
                || t.starts_with("pub(super) fn ")
                || t.starts_with("const fn ")
                || t.starts_with("pub const fn ")
                || t.starts_with("unsafe fn ");
            if !is_fn {
                k += 1;
                continue;
            }
            // From the signature to the brace that closes the body.
            let (mut depth, mut opened, mut end) = (0i64, false, k);
            'scan: for (m, l) in lines.iter().enumerate().skip(k) {
                for c in l.chars() {
                    match c {
                        '{' => {
                            depth += 1;
                            opened = true;
                        }
                        '}' => depth -= 1,
                        ';' if !opened && depth == 0 => {
                            end = m;
                            break 'scan; // a declaration without a body
                        }
                        _ => {}
                    }
                    if opened && depth == 0 {
                        end = m;
                        break 'scan;
                    }
                }
            }
            let len = end - k + 1;
            if len > MAX_FN_LINES {
                let name = t.split("fn ").nth(1).and_then(|s| s.split(['(', '<']).next()).unwrap_or("?");
                long.push(format!("src/{}:{}: fn {name} is {len} lines", f.path.display(), k + 1));
            }
            k += 1;
        }
    }
    assert!(long.is_empty(), "functions over {MAX_FN_LINES} lines:\n{}", long.join("\n"));
}

#[test]
fn the_lexer_drops_comments_and_strings() {
    let s = strip("use crate::a; // crate::b\nlet x = \"crate::c\"; /* crate::d */ let y = r#\"crate::e\"#; 'x'; crate::f::{g, h::i};");
    let p: Vec<String> = paths_from(&s, "crate").into_iter().map(|(_, p)| p.join("::")).collect();
    assert_eq!(p, ["a", "f::g", "f::h::i"]);
}
