//! The core's modules depend on one another without cycles (issue 18): a reader can take
//! them in an order where each uses only those before it.
//!
//! Every `.rs` file under `src/` is a module (`methods/mod.rs` is `methods`, `methods/me.rs`
//! is `methods::me`; `lib.rs`, the root, only declares and re-exports). Its dependencies
//! are the `crate::` (and, in a nested file, `super::`) paths in its code, comments and
//! strings left out; a path is the deepest module it names, and a name the root
//! re-exports (`crate::Mesh`) is the module it comes from.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Dependencies of every module on the others.
type Graph = BTreeMap<String, BTreeSet<String>>;

/// The module a file under `src/` is: `camera.rs` is `camera`, `methods/mod.rs` is
/// `methods`, `methods/me.rs` is `methods::me`; `lib.rs` is the root, "".
fn module_of(relative: &str) -> String {
    let path = relative.trim_end_matches(".rs").trim_end_matches("/mod");
    if path == "lib" {
        String::new()
    } else {
        path.replace('/', "::")
    }
}

/// The code of a file without its comments, string and character literals: a path in a
/// doc comment or an error message is no dependency.
fn code_only(text: &str) -> String {
    let s: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < s.len() {
        let at = |k: usize| s.get(k).copied();
        if s[i] == '/' && at(i + 1) == Some('/') {
            while i < s.len() && s[i] != '\n' {
                i += 1;
            }
        } else if s[i] == '/' && at(i + 1) == Some('*') {
            i += 2;
            while i < s.len() && !(s[i] == '*' && at(i + 1) == Some('/')) {
                i += 1;
            }
            i += 2;
        } else if s[i] == 'r'
            && matches!(at(i + 1), Some('"' | '#'))
            && !s[..i]
                .last()
                .is_some_and(|c| c.is_alphanumeric() || *c == '_')
        {
            // A raw string: r"…", r#"…"#.
            let hashes = s[i + 1..].iter().take_while(|&&c| c == '#').count();
            i += 2 + hashes;
            let end: String = std::iter::once('"')
                .chain(std::iter::repeat_n('#', hashes))
                .collect();
            while i < s.len() && !s[i..].iter().take(end.len()).copied().eq(end.chars()) {
                i += 1;
            }
            i += end.len();
            out.push_str("\"\"");
        } else if s[i] == '"' {
            i += 1;
            while i < s.len() && s[i] != '"' {
                i += if s[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if s[i] == '\'' && (at(i + 1) == Some('\\') || at(i + 2) == Some('\'')) {
            // A character literal ('x', '\n'), not a lifetime ('a).
            i += 1;
            while i < s.len() && s[i] != '\'' {
                i += if s[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("' '");
        } else {
            out.push(s[i]);
            i += 1;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths of a use-tree starting at `s[i]` (`a::b`, `a::{b, c::d}`, `a::*`), each as
/// its segments, and where the tree ends.
fn use_tree(s: &[char], mut i: usize) -> (Vec<Vec<String>>, usize) {
    let skip_space = |mut i: usize| {
        while i < s.len() && s[i].is_whitespace() {
            i += 1;
        }
        i
    };
    i = skip_space(i);
    if s.get(i) == Some(&'{') {
        let mut paths = Vec::new();
        i += 1;
        loop {
            i = skip_space(i);
            match s.get(i) {
                None => return (paths, i),
                Some('}') => return (paths, i + 1),
                Some(',') => i += 1,
                Some(_) => {
                    let (inner, end) = use_tree(s, i);
                    paths.extend(inner);
                    // Past what the tree did not take (`as alias`) to the next item.
                    i = end;
                    while i < s.len() && !matches!(s[i], ',' | '}') {
                        i += 1;
                    }
                }
            }
        }
    }
    let start = i;
    while i < s.len() && is_ident(s[i]) {
        i += 1;
    }
    if i == start {
        // `*`, or nothing a path is made of.
        return (vec![Vec::new()], i);
    }
    let name: String = s[start..i].iter().collect();
    let after = skip_space(i);
    if s.get(after) == Some(&':') && s.get(after + 1) == Some(&':') {
        let (inner, end) = use_tree(s, after + 2);
        let paths = inner
            .into_iter()
            .map(|mut p| {
                p.insert(0, name.clone());
                p
            })
            .collect();
        (paths, end)
    } else {
        (vec![vec![name]], i)
    }
}

/// Every path in `code` that starts with `prefix` (`crate::`, `super::`), after it.
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let s: Vec<char> = code.chars().collect();
    let p: Vec<char> = prefix.chars().collect();
    let mut out = Vec::new();
    for i in 0..s.len() {
        if s[i..].starts_with(&p) && !(i > 0 && is_ident(s[i - 1])) {
            out.extend(use_tree(&s, i + p.len()).0);
        }
    }
    out
}

/// The deepest module of `modules` that `path` (segments from the root) names, else None.
fn module_named(path: &[String], modules: &BTreeSet<String>) -> Option<String> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].join("::"))
        .find(|m| modules.contains(m))
}

/// The module graph of a source tree given as (path under `src/`, text) pairs; an error
/// names a `crate::` path that is neither a module nor a re-export of the root.
fn module_graph(files: &[(String, String)]) -> Result<Graph, String> {
    let modules: BTreeSet<String> = files
        .iter()
        .map(|(path, _)| module_of(path))
        .filter(|m| !m.is_empty())
        .collect();
    // What the root re-exports, by name: `pub use camera::{Camera, Projection};`.
    let mut reexports: BTreeMap<String, String> = BTreeMap::new();
    for (path, text) in files.iter().filter(|(path, _)| module_of(path).is_empty()) {
        let code = code_only(text);
        for reexported in paths_after(&code, "pub use ") {
            let (Some(name), Some(module)) =
                (reexported.last(), module_named(&reexported, &modules))
            else {
                return Err(format!(
                    "{path}: `pub use {}` re-exports no module's item",
                    reexported.join("::")
                ));
            };
            reexports.insert(name.clone(), module);
        }
    }
    let mut graph = Graph::new();
    for (path, text) in files {
        let module = module_of(path);
        if module.is_empty() {
            continue;
        }
        let code = code_only(text);
        let mut paths = paths_after(&code, "crate::");
        // In a nested file, `super::` is the parent module.
        if let Some((parent, _)) = module
            .rsplit_once("::")
            .filter(|_| !path.ends_with("mod.rs"))
        {
            let parent: Vec<String> = parent.split("::").map(String::from).collect();
            paths.extend(
                paths_after(&code, "super::")
                    .into_iter()
                    .map(|p| [parent.clone(), p].concat()),
            );
        }
        let deps = graph.entry(module.clone()).or_default();
        for p in paths.into_iter().filter(|p| !p.is_empty()) {
            let target = module_named(&p, &modules)
                .or_else(|| reexports.get(&p[0]).cloned())
                .ok_or_else(|| {
                    format!(
                        "{path}: `crate::{}` names no module and nothing the root re-exports",
                        p.join("::")
                    )
                })?;
            if target != module {
                deps.insert(target);
            }
        }
    }
    Ok(graph)
}

/// A cycle of the graph (its modules in order, the first again at the end), if any.
fn find_cycle(graph: &Graph) -> Option<Vec<String>> {
    fn visit(
        m: &str,
        graph: &Graph,
        done: &mut BTreeSet<String>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = stack.iter().position(|s| s == m) {
            let mut cycle = stack[at..].to_vec();
            cycle.push(m.to_string());
            return Some(cycle);
        }
        if done.contains(m) {
            return None;
        }
        stack.push(m.to_string());
        for dep in graph.get(m).into_iter().flatten() {
            if let Some(cycle) = visit(dep, graph, done, stack) {
                return Some(cycle);
            }
        }
        stack.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|m| visit(m, graph, &mut done, &mut Vec::new()))
}

/// Every `.rs` file under `dir`, as (path relative to `root`, text).
fn read_sources(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            read_sources(root, &path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let relative = path
                .strip_prefix(root)
                .expect("under src/")
                .to_string_lossy()
                .replace('\\', "/");
            out.push((
                relative,
                std::fs::read_to_string(&path).expect("a readable source file"),
            ));
        }
    }
}

#[test]
fn the_core_has_no_module_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    read_sources(&src, &src, &mut files);
    let graph = module_graph(&files).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        graph.contains_key("methods::me") && graph["methods::me"].contains("traversal"),
        "the graph misses known imports: {graph:?}"
    );
    if let Some(cycle) = find_cycle(&graph) {
        panic!("module cycle: {}", cycle.join(" -> "));
    }
}

/// The graph of the folders: each module in a folder (`methods::me`) counted as the folder
/// (`methods`), dependencies within one folder left out.
fn folder_graph(graph: &Graph) -> Graph {
    let folder = |m: &str| m.split("::").next().unwrap_or_default().to_string();
    let mut out = Graph::new();
    for (m, deps) in graph {
        let entry = out.entry(folder(m)).or_default();
        entry.extend(deps.iter().map(|d| folder(d)).filter(|d| *d != folder(m)));
    }
    out
}

#[test]
fn the_core_has_no_folder_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    read_sources(&src, &src, &mut files);
    let graph = folder_graph(&module_graph(&files).unwrap_or_else(|e| panic!("{e}")));
    if let Some(cycle) = find_cycle(&graph) {
        panic!("folder cycle: {}", cycle.join(" -> "));
    }
}

#[test]
fn a_cycle_is_found_and_named_through_groups_super_and_reexports() {
    let file = |path: &str, text: &str| (path.to_string(), text.to_string());
    let files = vec![
        file("lib.rs", "mod a;\nmod b;\nmod methods;\npub use methods::d::Dee;\n"),
        file("a.rs", "//! Not a dependency: crate::methods::c.\nuse crate::{b::{self, Bee as B}, Whatever as _};\nconst S: &str = \"crate::methods::d\";\n"),
        file("b.rs", "fn f<'x>(c: char) -> bool { c == '\"' || crate::methods::c::see() }\n"),
        file("methods/mod.rs", "pub mod c;\npub mod d;\n"),
        file("methods/c.rs", "use super::d::Dee;\n"),
        file("methods/d.rs", "pub struct Dee(crate::Dee);\n"),
    ];
    // `Whatever` is neither a module nor re-exported: named as such.
    let err = module_graph(&files).expect_err("an unknown path");
    assert!(
        err.contains("a.rs") && err.contains("crate::Whatever"),
        "{err}"
    );
    let mut files = files;
    files[1] = file("a.rs", "//! Not a dependency: crate::methods::c.\nuse crate::{b::{self, Bee as B}, Dee as _};\nconst S: &str = \"crate::methods::d\";\n");
    let graph = module_graph(&files).expect("a graph");
    assert_eq!(
        graph["a"],
        BTreeSet::from(["b".to_string(), "methods::d".to_string()])
    );
    assert_eq!(find_cycle(&graph), None, "{graph:?}");
    files[5] = file("methods/d.rs", "pub struct Dee(crate::a::Ay);\n");
    let cycle = find_cycle(&module_graph(&files).expect("a graph")).expect("a cycle");
    assert_eq!(
        cycle.join(" -> "),
        "a -> b -> methods::c -> methods::d -> a"
    );
}
