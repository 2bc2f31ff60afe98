//! The layout of docs/ARCHITECTURE.md, checked: no source file over 600
//! lines, no module of the library that imports a module importing it back
//! (directly or around a longer loop), and the folders layered (a folder
//! uses only those below it: model < backend < sweep < store < report < run).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_LINES: usize = 600;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

#[test]
fn no_source_file_is_over_600_lines() {
    let mut all = Vec::new();
    for (dir, ext) in [("src", "rs"), ("shaders", "wgsl"), ("python/src", "rs")] {
        files(&root().join(dir), ext, &mut all);
    }
    assert!(all.len() > 40, "found only {} files", all.len());
    let long: Vec<String> = all
        .iter()
        .map(|p| (p, std::fs::read_to_string(p).unwrap().lines().count()))
        .filter(|(_, n)| *n > MAX_LINES)
        .map(|(p, n)| format!("{} ({n} lines)", p.strip_prefix(root()).unwrap().display()))
        .collect();
    assert!(long.is_empty(), "over {MAX_LINES} lines: {long:?}");
}

/// The library's modules: `a::b` → its file. Test-only files (declared
/// under `#[cfg(test)]`) are left out.
fn modules() -> BTreeMap<String, PathBuf> {
    let src = root().join("src");
    let mut all = Vec::new();
    files(&src, "rs", &mut all);
    let mut m = BTreeMap::new();
    for p in all {
        let rel = p.strip_prefix(&src).unwrap().with_extension("");
        let mut parts: Vec<String> = rel
            .iter()
            .map(|s| s.to_string_lossy().into_owned())
            .collect();
        if parts.last().is_some_and(|l| l == "mod") {
            parts.pop();
        }
        let name = parts.join("::");
        // the binary and its CLI, and test-only modules
        if name == "main" || name.starts_with("cli") || name.ends_with("tests") {
            continue;
        }
        m.insert(if name == "lib" { String::new() } else { name }, p);
    }
    m
}

/// The code of a file without its `#[cfg(test)]` module and comments.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The modules a module's code names: `crate::a::b::…` and `super::…`
/// paths (inside `use` braces too), each resolved to the longest module.
fn imports(name: &str, path: &Path, mods: &BTreeMap<String, PathBuf>) -> BTreeSet<String> {
    let text = code(path);
    let is_mod_rs = path
        .file_name()
        .is_some_and(|f| f == "mod.rs" || f == "lib.rs");
    let here: Vec<&str> = if name.is_empty() {
        vec![]
    } else {
        name.split("::").collect()
    };
    // the module `super` names from this file
    let parent: Vec<&str> = if is_mod_rs {
        here[..here.len().saturating_sub(1)].to_vec()
    } else {
        here[..here.len().saturating_sub(1)].to_vec()
    };
    let self_mod: Vec<&str> = here.clone();
    let mut out = BTreeSet::new();
    let bytes: Vec<char> = text.chars().collect();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..bytes.len().min(i + 8)].iter().collect();
        let start = if rest.starts_with("crate::") && (i == 0 || !ident(bytes[i - 1])) {
            Some((7, Vec::<&str>::new()))
        } else if rest.starts_with("super::")
            && (i == 0 || !ident(bytes[i - 1]) && bytes[i - 1] != ':')
        {
            Some((7, parent.clone()))
        } else if rest.starts_with("self::")
            && (i == 0 || !ident(bytes[i - 1]) && bytes[i - 1] != ':')
        {
            Some((6, self_mod.clone()))
        } else {
            None
        };
        // a path relative to this module: `child::…` of one of its submodules
        let start = start.or_else(|| {
            if i > 0 && (ident(bytes[i - 1]) || bytes[i - 1] == ':') {
                return None;
            }
            let mut k = i;
            while k < bytes.len() && ident(bytes[k]) {
                k += 1;
            }
            let word: String = bytes[i..k].iter().collect();
            let child = if name.is_empty() {
                word.clone()
            } else {
                format!("{name}::{word}")
            };
            (k + 1 < bytes.len()
                && bytes[k] == ':'
                && bytes[k + 1] == ':'
                && mods.contains_key(&child))
            .then(|| (0, self_mod.clone()))
        });
        let Some((skip, base)) = start else {
            i += 1;
            continue;
        };
        i += skip;
        // the path, with one level of `{…}` groups expanded
        let mut j = i;
        let mut depth = 0;
        while j < bytes.len() {
            let c = bytes[j];
            if c == '{' {
                depth += 1;
            } else if c == '}' {
                if depth == 0 {
                    break;
                }
                depth -= 1;
                if depth == 0 {
                    j += 1;
                    break;
                }
            } else if depth == 0 && !(ident(c) || c == ':') {
                break;
            }
            j += 1;
        }
        let p: String = bytes[i..j].iter().collect();
        for full in expand(&p) {
            let mut segs: Vec<String> = base.iter().map(|s| s.to_string()).collect();
            segs.extend(full.split("::").filter(|s| !s.is_empty()).map(String::from));
            // the longest prefix that is a module
            for n in (0..=segs.len()).rev() {
                let cand = segs[..n].join("::");
                if mods.contains_key(&cand) {
                    if cand != name {
                        out.insert(cand);
                    }
                    break;
                }
            }
        }
        i = j;
    }
    out
}

/// `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`.
fn expand(p: &str) -> Vec<String> {
    let Some(open) = p.find('{') else {
        return vec![p.trim_end_matches(':').to_string()];
    };
    let head = &p[..open];
    let inner = p[open + 1..].trim_end_matches('}');
    let mut parts = Vec::new();
    let (mut depth, mut last) = (0, 0);
    for (k, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[last..k]);
                last = k + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[last..]);
    parts
        .into_iter()
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .flat_map(|s| {
            let s = s.split(" as ").next().unwrap().trim();
            let s = if s == "self" { "" } else { s };
            expand(s).into_iter().map(move |t| format!("{head}{t}"))
        })
        .collect()
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let mods = modules();
    mods.iter()
        .map(|(n, p)| (n.clone(), imports(n, p, &mods)))
        .collect()
}

#[test]
fn the_import_resolver_sees_grouped_and_relative_paths() {
    assert_eq!(
        expand("model::{params::Value, keys::{KEYS, Key}}"),
        vec![
            "model::params::Value",
            "model::keys::KEYS",
            "model::keys::Key"
        ]
    );
    let g = graph();
    assert!(g["run"].contains("store::manifest"), "{:?}", g["run"]);
    assert!(
        g["model::config"].contains("model::validate"),
        "{:?}",
        g["model::config"]
    );
    assert!(g["report::plot::line"].contains("report::plot::format"));
    // a mod.rs naming its child by a relative path
    assert!(
        g["report::animate"].contains("report::animate::request"),
        "{:?}",
        g["report::animate"]
    );
    assert!(g.len() > 40, "{} modules", g.len());
}

#[test]
fn no_module_imports_a_module_that_imports_it_back() {
    let g = graph();
    // depth-first search for a cycle, reporting the loop
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
        cycles: &mut Vec<String>,
    ) {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                0 => visit(m, g, state, stack, cycles),
                1 => {
                    let at = stack.iter().position(|s| s == m).unwrap();
                    cycles.push(format!("{} -> {m}", stack[at..].join(" -> ")));
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
    }
    let mut state = BTreeMap::new();
    let mut cycles = Vec::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            visit(n, &g, &mut state, &mut Vec::new(), &mut cycles);
        }
    }
    assert!(cycles.is_empty(), "import cycles: {cycles:#?}");
}

#[test]
fn folders_use_only_the_folders_below_them() {
    let layer = |m: &str| -> usize {
        match m.split("::").next().unwrap() {
            "" | "error" | "observe" => 0,
            "model" => 1,
            "backend" | "catalogue" => 2,
            "sweep" => 3,
            "store" => 4,
            "report" => 5,
            "run" => 6,
            other => panic!("module {other} has no layer: add it here and to docs/ARCHITECTURE.md"),
        }
    };
    let mut bad = Vec::new();
    for (n, deps) in graph() {
        if n.is_empty() {
            continue; // lib.rs re-exports
        }
        for d in deps {
            if !d.is_empty() && layer(&d) > layer(&n) {
                bad.push(format!("{n} -> {d}"));
            }
        }
    }
    assert!(bad.is_empty(), "a folder uses one above it: {bad:#?}");
}
