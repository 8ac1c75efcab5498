//! The module graph of a crate from its sources: which module's code names which other module
//! (`use crate::a::b`, `crate::a::b::f(…)`, `use super::c`), for two checks: no import circle between
//! sibling modules, and parts that only use the parts before them (`eval`: rollouts → protocol →
//! report → reproduce).
//!
//! Edges are collapsed to siblings: an edge from `a::x` to `b::y` counts as `a → b` (their children of
//! the common parent); edges between a module and its ancestors are left out (a parent declares and
//! re-exports its children, a child uses `super::`). Comments and doc comments are skipped, so doc
//! links are not imports.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// A module path inside a crate, e.g. `["rollouts", "lockstep"]` (the crate root is empty).
pub type ModPath = Vec<String>;

/// The module graph of one crate: each module and the modules its code names.
#[derive(Debug, Default)]
pub struct ModuleGraph {
    /// Every module (file) of the crate.
    pub modules: BTreeSet<ModPath>,
    /// `from → to` edges between modules as named in the code (not collapsed).
    pub edges: BTreeSet<(ModPath, ModPath)>,
}

/// The module of a source file relative to `src/`: `lib.rs` → root, `a/mod.rs` → `a`, `a/b.rs` → `a::b`.
fn module_of(rel: &Path) -> ModPath {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap_or_default();
    match last.as_str() {
        "lib.rs" | "main.rs" | "mod.rs" => {}
        other => parts.push(other.trim_end_matches(".rs").to_string()),
    }
    parts
}

/// The code of `text` without comments (line comments, doc comments, block comments).
fn code_of(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_block = 0usize;
    for line in text.lines() {
        let mut rest = line;
        let mut kept = String::new();
        loop {
            if in_block > 0 {
                match rest.find("*/") {
                    Some(i) => {
                        in_block -= 1;
                        rest = &rest[i + 2..];
                    }
                    None => break,
                }
            } else {
                let lc = rest.find("//");
                let bc = rest.find("/*");
                match (lc, bc) {
                    (Some(l), Some(b)) if b < l => {
                        kept.push_str(&rest[..b]);
                        in_block += 1;
                        rest = &rest[b + 2..];
                    }
                    (None, Some(b)) => {
                        kept.push_str(&rest[..b]);
                        in_block += 1;
                        rest = &rest[b + 2..];
                    }
                    (Some(l), _) => {
                        kept.push_str(&rest[..l]);
                        break;
                    }
                    (None, None) => {
                        kept.push_str(rest);
                        break;
                    }
                }
            }
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// The `a::b::c` paths that follow `crate::`, `super::` (resolved against `here`) and `self::` in
/// `code`, including every path of a `use crate::{a::b, c}` tree (first segments only: enough to
/// resolve modules).
fn named_paths(code: &str, here: &ModPath) -> Vec<ModPath> {
    let mut out = Vec::new();
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        // A path starts at `crate::`, `super::` or `self::` not preceded by an identifier or `:`.
        let starts = ["crate::", "super::", "self::"];
        let prev_ok = i == 0 || !(ident(bytes[i - 1]) || bytes[i - 1] == ':');
        let Some(start) = starts
            .iter()
            .find(|s| prev_ok && bytes[i..].iter().take(s.len()).copied().eq(s.chars()))
        else {
            i += 1;
            continue;
        };
        // Base module of the path.
        let mut base: ModPath = match *start {
            "crate::" => Vec::new(),
            "self::" => here.clone(),
            _ => here[..here.len().saturating_sub(1)].to_vec(),
        };
        i += start.len();
        // More `super::`.
        while bytes[i..].iter().take(7).copied().eq("super::".chars()) {
            base.pop();
            i += 7;
        }
        collect_tree(&bytes, &mut i, base, &mut out);
    }
    out
}

/// Reads a path (or a `{…}` tree of paths) at `*i`, pushing every full path found under `prefix`.
fn collect_tree(s: &[char], i: &mut usize, prefix: ModPath, out: &mut Vec<ModPath>) {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut path = prefix;
    loop {
        while *i < s.len() && s[*i].is_whitespace() {
            *i += 1;
        }
        if *i < s.len() && s[*i] == '{' {
            *i += 1;
            loop {
                collect_tree(s, i, path.clone(), out);
                while *i < s.len() && s[*i].is_whitespace() {
                    *i += 1;
                }
                match s.get(*i) {
                    Some(',') => *i += 1,
                    Some('}') => {
                        *i += 1;
                        return;
                    }
                    _ => return,
                }
                while *i < s.len() && s[*i].is_whitespace() {
                    *i += 1;
                }
                if s.get(*i) == Some(&'}') {
                    *i += 1;
                    return;
                }
            }
        }
        let start = *i;
        while *i < s.len() && ident(s[*i]) {
            *i += 1;
        }
        if *i == start {
            out.push(path);
            return;
        }
        path.push(s[start..*i].iter().collect());
        if s[*i..].iter().take(2).copied().eq("::".chars()) {
            *i += 2;
        } else {
            out.push(path);
            return;
        }
    }
}

/// Reads the module graph of the crate whose sources are in `src`.
pub fn module_graph(src: &Path) -> std::io::Result<ModuleGraph> {
    let mut g = ModuleGraph::default();
    let mut texts = Vec::new();
    for rel in crate::walk_files(src)? {
        if rel.extension().is_some_and(|e| e == "rs") {
            let m = module_of(&rel);
            g.modules.insert(m.clone());
            texts.push((m, std::fs::read_to_string(src.join(&rel))?));
        }
    }
    for (m, text) in texts {
        for p in named_paths(&code_of(&text), &m) {
            // The longest prefix that is a module.
            let target = (0..=p.len())
                .rev()
                .map(|k| p[..k].to_vec())
                .find(|q| g.modules.contains(q));
            if let Some(t) = target.filter(|t| *t != m) {
                g.edges.insert((m.clone(), t));
            }
        }
    }
    Ok(g)
}

impl ModuleGraph {
    /// The edges collapsed to siblings (see the module docs).
    pub fn sibling_edges(&self) -> BTreeSet<(ModPath, ModPath)> {
        let mut out = BTreeSet::new();
        for (a, b) in &self.edges {
            let common = a.iter().zip(b).take_while(|(x, y)| x == y).count();
            if common == a.len() || common == b.len() {
                continue; // ancestor or descendant
            }
            out.insert((a[..=common].to_vec(), b[..=common].to_vec()));
        }
        out
    }

    /// Groups of sibling modules that import each other in a circle (strongly connected components of
    /// more than one module), each sorted.
    pub fn circles(&self) -> Vec<Vec<ModPath>> {
        let edges = self.sibling_edges();
        let mut adj: BTreeMap<&ModPath, Vec<&ModPath>> = BTreeMap::new();
        for (a, b) in &edges {
            adj.entry(a).or_default().push(b);
        }
        // Reachability by depth-first search (the graphs are small).
        let reach = |from: &ModPath| {
            let mut seen: BTreeSet<&ModPath> = BTreeSet::new();
            let mut stack = vec![from];
            while let Some(x) = stack.pop() {
                for &y in adj.get(x).map(Vec::as_slice).unwrap_or(&[]) {
                    if seen.insert(y) {
                        stack.push(y);
                    }
                }
            }
            seen
        };
        let nodes: BTreeSet<&ModPath> = edges.iter().flat_map(|(a, b)| [a, b]).collect();
        let mut groups: Vec<Vec<ModPath>> = Vec::new();
        for &n in &nodes {
            let r = reach(n);
            let mut group: Vec<ModPath> = nodes
                .iter()
                .filter(|&&m| m == n || (r.contains(m) && reach(m).contains(n)))
                .map(|m| (*m).clone())
                .collect();
            group.sort();
            if group.len() > 1 && !groups.contains(&group) {
                groups.push(group);
            }
        }
        groups
    }

    /// Edges from a top-level part to a later one of `order` (a part may use only those before it).
    pub fn layer_violations(&self, order: &[&str]) -> Vec<(ModPath, ModPath)> {
        let rank = |m: &ModPath| {
            m.first()
                .and_then(|top| order.iter().position(|o| o == top))
        };
        self.edges
            .iter()
            .filter(|(a, b)| matches!((rank(a), rank(b)), (Some(x), Some(y)) if y > x))
            .cloned()
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(s: &str) -> ModPath {
        s.split("::")
            .filter(|x| !x.is_empty())
            .map(str::to_string)
            .collect()
    }

    #[test]
    fn paths_are_read_from_code_not_comments() {
        let code = code_of(
            "//! [`crate::doc::link`]\nuse crate::a::{b::C, d};\nlet x = super::e::f(); // crate::no\n/* crate::no2 */ self::g::h;\n",
        );
        let got = named_paths(&code, &m("x::y"));
        assert_eq!(
            got,
            vec![m("a::b::C"), m("a::d"), m("x::e::f"), m("x::y::g::h")]
        );
    }

    #[test]
    fn circles_between_siblings_are_found_and_ancestors_ignored() {
        let mut g = ModuleGraph::default();
        for s in ["a", "a::x", "a::y", "b", "c"] {
            g.modules.insert(m(s));
        }
        for (a, b) in [
            ("a::x", "a::y"),
            ("a::y", "a::x"),
            ("a::x", "a"),
            ("b", "c"),
        ] {
            g.edges.insert((m(a), m(b)));
        }
        assert_eq!(g.circles(), vec![vec![m("a::x"), m("a::y")]]);
        g.edges.insert((m("c"), m("a::x")));
        g.edges.insert((m("a::y"), m("b")));
        // a → b → c → a at the top level (a::y → b counts as a → b).
        assert!(g.circles().contains(&vec![m("a"), m("b"), m("c")]));
        assert_eq!(g.layer_violations(&["b", "c"]), vec![(m("b"), m("c"))]);
    }
}
