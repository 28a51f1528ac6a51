//! The architecture as tests (ARCHITECTURE.md): every path in `src/` that
//! names a module of the crate points to its own layer or one below; no two
//! files import each other, directly or round a loop; no function is over
//! 100 lines; the layer table has one home (ARCHITECTURE.md, read here) and
//! the crate docs' copy agrees with it.
//!
//! The source is parsed with `syn`: every path of a `use`, an expression, a
//! type or a pattern, and the `a::b` sequences inside macro calls, counts —
//! rooted at `crate::`, `super::` (any number), `self::`, or at a child
//! module of the file (a `mod.rs` calling `child::f()` depends on the
//! child); a path to an item a `mod.rs` (or `lib.rs`) re-exports is
//! followed to the file that defines it. `#[cfg(test)]` items are left
//! out, as are a `mod.rs`'s own `pub use child::…` re-exports.

use proc_macro2::{TokenStream, TokenTree};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use syn::spanned::Spanned;
use syn::visit::Visit;

/// The longest function allowed, in lines (signature to closing brace).
const MAX_FN_LINES: usize = 100;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The layer table, lowest first, read from ARCHITECTURE.md: each layer's
/// name and its top-level modules.
fn layers() -> Vec<(String, Vec<String>)> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let mut out = Vec::new();
    for line in text.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | 3 simulate | `simulate` | … |
        let Some((num, name)) = cells.get(1).and_then(|c| c.split_once(' ')) else { continue };
        if num.parse::<usize>() != Ok(out.len()) {
            continue;
        }
        let modules_cell = cells.get(2).copied().unwrap_or("");
        let modules_cell = modules_cell.split(" (+").next().unwrap_or("");
        let mut mods: Vec<String> = Vec::new();
        for (k, tok) in modules_cell.split('`').enumerate() {
            if k % 2 == 1 {
                let top = tok.split("::").next().unwrap_or("").to_string();
                if !mods.contains(&top) {
                    mods.push(top);
                }
            }
        }
        out.push((name.to_string(), mods));
    }
    assert!(out.len() >= 10, "the layer table of ARCHITECTURE.md was not found ({} rows)", out.len());
    out
}

/// A source file: its path under `src/`, module path, syntax tree and the
/// child modules it declares (`mod x;`; a file with children is a
/// `mod.rs`, `lib.rs`, or `x.rs` beside a folder `x/`).
struct SrcFile {
    path: PathBuf,
    module: Vec<String>,
    ast: syn::File,
    children: BTreeSet<String>,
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

fn is_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg") && a.meta.require_list().is_ok_and(|l| l.tokens.to_string().contains("test"))
    })
}

fn sources() -> Vec<SrcFile> {
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    files
        .into_iter()
        .filter(|p| p.file_name().is_none_or(|n| n != "main.rs"))
        .map(|p| {
            let rel = p.strip_prefix(&src).expect("under src").to_path_buf();
            let mut module: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
            let last = module.pop().expect("file name");
            let stem = last.trim_end_matches(".rs");
            let is_mod = stem == "mod" || stem == "lib";
            if !is_mod {
                module.push(stem.to_string());
            }
            let text = std::fs::read_to_string(&p).expect("read");
            let ast = syn::parse_file(&text).unwrap_or_else(|e| panic!("src/{}: {e}", rel.display()));
            let children = ast
                .items
                .iter()
                .filter_map(|i| match i {
                    syn::Item::Mod(m) if m.content.is_none() => Some(m.ident.to_string()),
                    _ => None,
                })
                .collect();
            SrcFile { path: rel, module, ast, children }
        })
        .collect()
}

/// A path met in a file: its line, its segments, and the inline modules
/// (`mod x { … }`) around it.
struct Met {
    line: usize,
    segs: Vec<String>,
    inline: Vec<String>,
}

/// Collects every path of a file (see the file's doc).
struct Paths<'a> {
    file: &'a SrcFile,
    inline: Vec<String>,
    out: Vec<Met>,
}

impl Paths<'_> {
    fn push(&mut self, line: usize, segs: Vec<String>) {
        if !segs.is_empty() {
            self.out.push(Met { line, segs, inline: self.inline.clone() });
        }
    }

    /// `a::b::c` sequences in a macro's tokens.
    fn tokens(&mut self, ts: TokenStream) {
        let toks: Vec<TokenTree> = ts.into_iter().collect();
        let mut i = 0;
        while i < toks.len() {
            match &toks[i] {
                TokenTree::Group(g) => self.tokens(g.stream()),
                TokenTree::Ident(id) => {
                    let mut segs = vec![id.to_string()];
                    let mut j = i + 1;
                    while j + 2 < toks.len() + 1 {
                        let (Some(TokenTree::Punct(a)), Some(TokenTree::Punct(b)), Some(TokenTree::Ident(n))) =
                            (toks.get(j), toks.get(j + 1), toks.get(j + 2))
                        else {
                            break;
                        };
                        if a.as_char() != ':' || b.as_char() != ':' {
                            break;
                        }
                        segs.push(n.to_string());
                        j += 3;
                    }
                    if segs.len() > 1 {
                        self.push(id.span().start().line, segs);
                        i = j;
                        continue;
                    }
                }
                _ => {}
            }
            i += 1;
        }
    }
}

fn use_tree(t: &syn::UseTree, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match t {
        syn::UseTree::Path(p) => {
            prefix.push(p.ident.to_string());
            use_tree(&p.tree, prefix, out);
            prefix.pop();
        }
        syn::UseTree::Name(n) => {
            let mut v = prefix.clone();
            if n.ident != "self" {
                v.push(n.ident.to_string());
            }
            out.push(v);
        }
        syn::UseTree::Rename(r) => {
            let mut v = prefix.clone();
            v.push(r.ident.to_string());
            out.push(v);
        }
        syn::UseTree::Glob(_) => out.push(prefix.clone()),
        syn::UseTree::Group(g) => {
            for t in &g.items {
                use_tree(t, prefix, out);
            }
        }
    }
}

impl<'ast> Visit<'ast> for Paths<'_> {
    fn visit_item(&mut self, i: &'ast syn::Item) {
        let attrs: &[syn::Attribute] = match i {
            syn::Item::Mod(m) => &m.attrs,
            syn::Item::Fn(f) => &f.attrs,
            syn::Item::Impl(m) => &m.attrs,
            syn::Item::Use(u) => &u.attrs,
            _ => &[],
        };
        if is_cfg_test(attrs) {
            return;
        }
        syn::visit::visit_item(self, i);
    }

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if m.content.is_some() {
            self.inline.push(m.ident.to_string());
            syn::visit::visit_item_mod(self, m);
            self.inline.pop();
        }
    }

    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        let reexport = !matches!(u.vis, syn::Visibility::Inherited);
        if reexport && !self.file.children.is_empty() && self.inline.is_empty() {
            // A mod.rs re-exporting its children is not a dependency of it.
            let mut all = Vec::new();
            use_tree(&u.tree, &mut Vec::new(), &mut all);
            if all.iter().all(|p| p.first().is_some_and(|s| self.file.children.contains(s))) {
                return;
            }
        }
        let mut all = Vec::new();
        use_tree(&u.tree, &mut Vec::new(), &mut all);
        let line = u.span().start().line;
        for p in all {
            self.push(line, p);
        }
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segs: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        self.push(p.span().start().line, segs);
        syn::visit::visit_path(self, p);
    }

    fn visit_visibility(&mut self, _: &'ast syn::Visibility) {
        // `pub(super)`, `pub(in crate::x)`: who may see an item, not a use.
    }

    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        self.tokens(m.tokens.clone());
        syn::visit::visit_macro(self, m);
    }
}

fn paths_of(f: &SrcFile) -> Vec<Met> {
    let mut v = Paths { file: f, inline: Vec::new(), out: Vec::new() };
    v.visit_file(&f.ast);
    v.out
}

/// Module paths to files, and what each file re-exports from where.
struct Index {
    modules: BTreeMap<Vec<String>, usize>,
    /// Per file: re-exported name → the module path it comes from.
    exports: Vec<BTreeMap<String, Vec<String>>>,
}

fn index(files: &[SrcFile]) -> Index {
    let modules = files.iter().enumerate().map(|(i, f)| (f.module.clone(), i)).collect();
    let exports = files
        .iter()
        .map(|f| {
            let mut map = BTreeMap::new();
            for item in &f.ast.items {
                let syn::Item::Use(u) = item else { continue };
                if matches!(u.vis, syn::Visibility::Inherited) {
                    continue;
                }
                let mut all = Vec::new();
                use_tree(&u.tree, &mut Vec::new(), &mut all);
                for p in all {
                    let (Some(name), Some(first)) = (p.last(), p.first()) else { continue };
                    let from: Vec<String> = if first == "crate" {
                        p[1..p.len() - 1].to_vec()
                    } else if f.children.contains(first) {
                        f.module.iter().chain(&p[..p.len() - 1]).cloned().collect()
                    } else {
                        continue;
                    };
                    map.insert(name.clone(), from);
                }
            }
            map
        })
        .collect();
    Index { modules, exports }
}

/// The file a path met in `f` lands in (`None`: outside the crate).
fn resolve(f: &SrcFile, m: &Met, ix: &Index) -> Option<usize> {
    let mut here: Vec<String> = f.module.iter().chain(&m.inline).cloned().collect();
    let mut segs: &[String] = &m.segs;
    let base: Vec<String> = match segs.first()?.as_str() {
        "crate" => {
            segs = &segs[1..];
            vec![]
        }
        "super" => {
            while segs.first().is_some_and(|s| s == "super") {
                here.pop();
                segs = &segs[1..];
            }
            here
        }
        "self" => {
            segs = &segs[1..];
            here
        }
        s if m.inline.is_empty() && f.children.contains(s) => here,
        _ => return None,
    };
    let mut cur = base;
    let mut best = ix.modules.get(&cur).map(|&i| (i, 0));
    for (k, s) in segs.iter().enumerate() {
        cur.push(s.clone());
        match ix.modules.get(&cur) {
            Some(&i) => best = Some((i, k + 1)),
            None => break,
        }
    }
    let (mut file, used) = best?;
    // Follow re-exports to the file that defines the item.
    if let Some(item) = segs.get(used) {
        for _ in 0..8 {
            let Some(from) = ix.exports[file].get(item) else { break };
            match ix.modules.get(from) {
                Some(&t) if t != file => file = t,
                _ => break,
            }
        }
    }
    Some(file)
}

#[test]
fn layers_only_import_downward() {
    let layers = layers();
    let layer_of = |top: &str| layers.iter().position(|(_, mods)| mods.iter().any(|m| m == top));
    let files = sources();
    let ix = index(&files);
    let mut violations = Vec::new();
    let mut unknown = BTreeSet::new();
    for f in &files {
        let Some(top) = f.module.first() else { continue };
        let Some(own) = layer_of(top) else {
            unknown.insert(top.clone());
            continue;
        };
        for m in paths_of(f) {
            let Some(t) = resolve(f, &m, &ix) else { continue };
            let Some(target_top) = files[t].module.first() else { continue };
            match layer_of(target_top) {
                Some(tl) if tl > own => violations.push(format!(
                    "src/{}:{}: {} ({} layer) from the {} layer",
                    f.path.display(),
                    m.line,
                    m.segs.join("::"),
                    layers[tl].0,
                    layers[own].0
                )),
                Some(_) => {}
                None => {
                    unknown.insert(target_top.clone());
                }
            }
        }
    }
    assert!(unknown.is_empty(), "modules missing from ARCHITECTURE.md's layer table: {unknown:?}");
    assert!(violations.is_empty(), "imports from a layer above:\n{}", violations.join("\n"));
}

/// The import graph between files (an edge for each path that lands in
/// another file; `lib.rs` left out).
fn edges(files: &[SrcFile]) -> Vec<BTreeSet<usize>> {
    let ix = index(files);
    let mut edges: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); files.len()];
    for (i, f) in files.iter().enumerate() {
        for m in paths_of(f) {
            if let Some(t) = resolve(f, &m, &ix) {
                if t != i && !files[t].module.is_empty() {
                    edges[i].insert(t);
                }
            }
        }
    }
    edges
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
                comp.sort();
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
    let report: Vec<String> = cycles(&edges(&files))
        .iter()
        .map(|c| {
            c.iter().map(|&k| format!("src/{}", files[k].path.display())).collect::<Vec<_>>().join(" ↔ ")
        })
        .collect();
    assert!(report.is_empty(), "files that import each other (round a loop):\n{}", report.join("\n"));
}

/// Every function, method and associated function with a body.
struct Fns(Vec<(String, usize, usize)>);

impl<'ast> Visit<'ast> for Fns {
    fn visit_item_fn(&mut self, f: &'ast syn::ItemFn) {
        self.0.push((f.sig.ident.to_string(), f.sig.fn_token.span.start().line, f.block.span().end().line));
        syn::visit::visit_item_fn(self, f);
    }

    fn visit_impl_item_fn(&mut self, f: &'ast syn::ImplItemFn) {
        self.0.push((f.sig.ident.to_string(), f.sig.fn_token.span.start().line, f.block.span().end().line));
        syn::visit::visit_impl_item_fn(self, f);
    }

    fn visit_trait_item_fn(&mut self, f: &'ast syn::TraitItemFn) {
        if let Some(body) = &f.default {
            self.0.push((f.sig.ident.to_string(), f.sig.fn_token.span.start().line, body.span().end().line));
        }
        syn::visit::visit_trait_item_fn(self, f);
    }
}

#[test]
fn no_function_is_over_100_lines() {
    let mut long = Vec::new();
    for f in sources() {
        let mut fns = Fns(Vec::new());
        fns.visit_file(&f.ast);
        for (name, start, end) in fns.0 {
            // From the signature (doc comments and attributes aside) to
            // the closing brace.
            let len = end - start + 1;
            if len > MAX_FN_LINES {
                long.push(format!("src/{}:{start}: fn {name} is {len} lines", f.path.display()));
            }
        }
    }
    assert!(long.is_empty(), "functions over {MAX_FN_LINES} lines:\n{}", long.join("\n"));
}

#[test]
fn the_crate_docs_list_the_layers_of_architecture_md() {
    let lib = std::fs::read_to_string(root().join("src/lib.rs")).expect("lib.rs");
    let mut listed: Vec<Vec<String>> = Vec::new();
    for line in lib.lines() {
        let Some(rest) = line.strip_prefix("//! ") else { continue };
        let Some((num, body)) = rest.split_once(". ") else { continue };
        if num.parse::<usize>() != Ok(listed.len()) {
            continue;
        }
        let head = body.split(':').next().unwrap_or("");
        listed
            .push(head.split("[`").skip(1).filter_map(|s| s.split('`').next()).map(str::to_string).collect());
    }
    let table: Vec<Vec<String>> = layers().into_iter().map(|(_, m)| m).collect();
    assert_eq!(listed, table, "src/lib.rs's layer list differs from ARCHITECTURE.md's table");
}

/// The checks themselves: a `mod.rs` calling its child and the child
/// using the `mod.rs` is a loop; `super::super::` and a crate-root
/// re-export resolve to the file that defines the item.
#[test]
fn the_checks_see_child_calls_super_super_and_root_reexports() {
    let parse = |path: &str, module: &[&str], children: &[&str], text: &str| SrcFile {
        path: PathBuf::from(path),
        module: module.iter().map(|s| s.to_string()).collect(),
        ast: syn::parse_file(text).unwrap(),
        children: children.iter().map(|s| s.to_string()).collect(),
    };
    let files = vec![
        parse("lib.rs", &[], &["a", "e"], "pub mod a; pub mod e; pub use e::Err;"),
        parse("a/mod.rs", &["a"], &["b"], "mod b; pub struct S; fn f() { b::g(); }"),
        parse("a/b/mod.rs", &["a", "b"], &["c"], "mod c; pub fn g() { let _ = super::S; }"),
        parse("a/b/c.rs", &["a", "b", "c"], &[], "fn h() -> crate::Err { super::super::S; todo!() }"),
        parse("e.rs", &["e"], &[], "pub struct Err;"),
    ];
    let e = edges(&files);
    assert!(e[1].contains(&2), "a/mod.rs calls b::g: {e:?}");
    assert!(e[2].contains(&1), "b uses super::S");
    assert!(e[3].contains(&1), "c uses super::super::S");
    assert!(e[3].contains(&4), "crate::Err is e.rs's: {e:?}");
    assert_eq!(cycles(&e), vec![vec![1, 2]]);
}

/// Float literals in (0, 1e-9] outside `#[cfg(test)]` code.
struct SmallFloats(Vec<(usize, String)>);

impl<'ast> Visit<'ast> for SmallFloats {
    fn visit_item(&mut self, i: &'ast syn::Item) {
        let attrs: &[syn::Attribute] = match i {
            syn::Item::Mod(m) => &m.attrs,
            syn::Item::Fn(f) => &f.attrs,
            syn::Item::Impl(m) => &m.attrs,
            _ => &[],
        };
        if !is_cfg_test(attrs) {
            syn::visit::visit_item(self, i);
        }
    }

    fn visit_lit_float(&mut self, l: &'ast syn::LitFloat) {
        if let Ok(v) = l.base10_parse::<f64>() {
            if v > 0.0 && v <= 1e-9 {
                self.0.push((l.span().start().line, l.to_string()));
            }
        }
    }

    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        for t in m.tokens.clone() {
            if let TokenTree::Literal(l) = t {
                let lit = syn::Lit::new(l);
                if let syn::Lit::Float(f) = &lit {
                    self.visit_lit_float(f);
                }
            }
        }
    }
}

/// Every tolerance has one home (statrs): a float literal of tolerance
/// size (at most 1e-9) in library code is a named constant of
/// `src/tolerances.rs`, which says what it is for.
#[test]
fn every_tolerance_lives_in_tolerances_rs() {
    let mut found = Vec::new();
    for f in sources() {
        if f.path == Path::new("tolerances.rs") || f.path.ends_with("tests.rs") {
            continue;
        }
        let mut v = SmallFloats(Vec::new());
        v.visit_file(&f.ast);
        found.extend(v.0.into_iter().map(|(line, lit)| format!("src/{}:{line}: {lit}", f.path.display())));
    }
    assert!(found.is_empty(), "tolerance literals outside src/tolerances.rs:\n{}", found.join("\n"));
}

/// ARCHITECTURE.md's "Adding a command" diff applies to the tree as it is
/// (its context lines are today's `src/commands/mod.rs`).
#[test]
fn the_architecture_guides_toy_diff_still_applies() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let start = text.find("```diff\n").expect("a ```diff block in ARCHITECTURE.md") + "```diff\n".len();
    let len = text[start..].find("\n```").expect("the end of the diff block");
    let diff = format!("{}\n", &text[start..start + len]);
    let mut child = std::process::Command::new("git")
        .args(["apply", "--check", "-"])
        .current_dir(root())
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("git");
    use std::io::Write as _;
    child.stdin.take().expect("stdin").write_all(diff.as_bytes()).expect("write the diff");
    let out = child.wait_with_output().expect("git apply");
    assert!(
        out.status.success(),
        "ARCHITECTURE.md's toy diff no longer applies; rebuild it from a checkout:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
