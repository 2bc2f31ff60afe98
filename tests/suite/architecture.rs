//! The layout of docs/ARCHITECTURE.md, checked: no source file over 600
//! lines and no function over 100; no module that imports a module
//! importing it back (directly or around a longer loop), in the library,
//! the binary (`src/main.rs` and `src/cli/`) and the Python bindings
//! (`python/src/`); and the folders layered (a folder uses only those below
//! it in `LAYERS`, the one layer table, which src/lib.rs and
//! docs/ARCHITECTURE.md state; the library never uses the CLI).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_LINES: usize = 600;
const MAX_FN_LINES: usize = 100;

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

/// Every Rust and WGSL source file: the library and the binary, the
/// shaders and the Python bindings.
fn all_sources() -> Vec<PathBuf> {
    let mut all = Vec::new();
    for (dir, ext) in [("src", "rs"), ("shaders", "wgsl"), ("python/src", "rs")] {
        files(&root().join(dir), ext, &mut all);
    }
    all
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap().display().to_string()
}

#[test]
fn no_source_file_is_over_600_lines() {
    let all = all_sources();
    assert!(all.len() > 40, "found only {} files", all.len());
    let long: Vec<String> = all
        .iter()
        .map(|p| (p, std::fs::read_to_string(p).unwrap().lines().count()))
        .filter(|(_, n)| *n > MAX_LINES)
        .map(|(p, n)| format!("{} ({n} lines)", rel(p)))
        .collect();
    assert!(long.is_empty(), "over {MAX_LINES} lines: {long:?}");
}

// ---- functions ----

/// The indentation and the name of a line that opens a function: `fn`,
/// after `pub` or `pub(…)` and any of `const`, `async`, `unsafe`,
/// `extern "C"` (Rust), or plain `fn` (WGSL).
fn fn_start(line: &str) -> Option<(&str, &str)> {
    let code = line.trim_start();
    let indent = &line[..line.len() - code.len()];
    // `pub`, `pub(crate)`, … only when followed by whitespace
    let after_pub = code.strip_prefix("pub").and_then(|r| {
        let r = match r.strip_prefix('(') {
            Some(inner) => &inner[inner.find(')')? + 1..],
            None => r,
        };
        r.starts_with(char::is_whitespace).then(|| r.trim_start())
    });
    let mut rest = after_pub.unwrap_or(code);
    'qualifiers: loop {
        for q in ["const", "async", "unsafe"] {
            if let Some(r) = rest.strip_prefix(q) {
                if r.starts_with(char::is_whitespace) {
                    rest = r.trim_start();
                    continue 'qualifiers;
                }
            }
        }
        if let Some(r) = rest.strip_prefix("extern") {
            let r2 = r.trim_start();
            if r2.len() < r.len() {
                if let Some(r3) = r2.strip_prefix("\"C\"") {
                    if r3.starts_with(char::is_whitespace) {
                        rest = r3.trim_start();
                        continue 'qualifiers;
                    }
                }
            }
        }
        break;
    }
    let r = rest.strip_prefix("fn")?;
    let name_on = r.trim_start();
    if name_on.len() == r.len() {
        return None; // `fn` must be followed by whitespace
    }
    let end = name_on
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(name_on.len());
    (end > 0).then(|| (indent, &name_on[..end]))
}

/// The functions of a file that has a body, as (line of the `fn`, name,
/// lines from the `fn` line to the closing brace at its indentation, both
/// included). Everything from the first `#[cfg(test)]` on is left out.
fn functions(text: &str) -> Vec<(usize, String, usize)> {
    let lines: Vec<&str> = text.split('\n').collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        let Some((indent, name)) = fn_start(line) else {
            continue;
        };
        if line.trim_end().ends_with(';') {
            continue; // a declaration (a trait's, an extern's): no body
        }
        let close = format!("{indent}}}");
        let end = lines.len().min(i + 5000);
        if let Some(j) = (i..end).find(|&j| lines[j] == close) {
            out.push((i + 1, name.to_string(), j - i + 1));
        }
    }
    out
}

#[test]
fn the_function_finder_sees_rust_and_wgsl_functions() {
    let text = "pub(crate) const unsafe fn a() {\n    1\n}\n\
                impl X {\n    fn b(&self)\n    -> u8 {\n        2\n    }\n    fn decl();\n}\n\
                fn main_loop(@builtin(x) i: u32) {\n}\n\
                pubfn no() {\n}\n\
                #[cfg(test)]\nfn in_tests() {\n}\n";
    assert_eq!(
        functions(text),
        vec![
            (1, "a".to_string(), 3),
            (5, "b".to_string(), 4),
            (11, "main_loop".to_string(), 2)
        ]
    );
    assert_eq!(fn_start("    extern \"C\" fn c() {"), Some(("    ", "c")));
    assert_eq!(
        fn_start("    pub(super) async fn d() {"),
        Some(("    ", "d"))
    );
    assert_eq!(fn_start("// fn e() {"), None);
}

#[test]
fn no_function_is_over_100_lines() {
    let mut long = Vec::new();
    let mut seen = 0;
    for p in all_sources() {
        let name = p.file_name().unwrap().to_string_lossy();
        // test-only files
        if name == "tests.rs" || name.ends_with("_tests.rs") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        for (line, f, n) in functions(&text) {
            seen += 1;
            if n > MAX_FN_LINES {
                long.push((n, format!("{}:{line} {f} ({n} lines)", rel(&p))));
            }
        }
    }
    assert!(seen > 500, "found only {seen} functions");
    long.sort_by(|a, b| b.0.cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
    let long: Vec<String> = long.into_iter().map(|(_, s)| s).collect();
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines (split them into functions that each do one thing):\n  {}",
        long.join("\n  ")
    );
}

// ---- imports ----

/// One crate of the repository, for the import checks: its modules by
/// their path in the crate (`a::b`; "" the crate root) with their files,
/// and how the import graph names them (`root` for the crate root,
/// `prefix::a::b` for the others).
struct Crate {
    mods: BTreeMap<String, PathBuf>,
    root: &'static str,
    prefix: &'static str,
}

impl Crate {
    /// The modules of the files under `dir` that `keep` keeps (by module
    /// path), `root_file` (`lib`, `main`) the crate root. Test-only files
    /// (declared under `#[cfg(test)]`) are left out.
    fn read(
        dir: &str,
        root_file: &str,
        keep: impl Fn(&str) -> bool,
        root_name: &'static str,
        prefix: &'static str,
    ) -> Crate {
        let dir = root().join(dir);
        let mut all = Vec::new();
        files(&dir, "rs", &mut all);
        let mut mods = BTreeMap::new();
        for p in all {
            let rel = p.strip_prefix(&dir).unwrap().with_extension("");
            let mut parts: Vec<String> = rel
                .iter()
                .map(|s| s.to_string_lossy().into_owned())
                .collect();
            if parts.last().is_some_and(|l| l == "mod") {
                parts.pop();
            }
            let name = parts.join("::");
            let name = if name == root_file {
                String::new()
            } else {
                name
            };
            if keep(&name) && !name.ends_with("tests") {
                mods.insert(name, p);
            }
        }
        Crate {
            mods,
            root: root_name,
            prefix,
        }
    }

    /// The import graph's name of the module at `path`.
    fn node(&self, path: &str) -> String {
        match (path, self.prefix) {
            ("", _) => self.root.to_string(),
            (p, "") => p.to_string(),
            (p, prefix) => format!("{prefix}::{p}"),
        }
    }
}

fn is_cli(path: &str) -> bool {
    path == "cli" || path.starts_with("cli::")
}

/// The library: `src/` but for the binary's files.
fn library() -> Crate {
    Crate::read("src", "lib", |m| m != "main" && !is_cli(m), "", "")
}

/// The binary: `src/main.rs` and its CLI, `src/cli/`.
fn binary() -> Crate {
    Crate::read("src", "main", |m| m.is_empty() || is_cli(m), "main", "")
}

/// The Python bindings, a crate of their own.
fn python() -> Crate {
    Crate::read("python/src", "lib", |_| true, "python", "python")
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

/// The modules a module's code names, by their graph names: `crate::a::b::…`,
/// `super::…`, `self::…` and `child::…` paths in its own crate, and
/// `hexsweep::…` paths in the library (from the binary and the bindings;
/// `lib` is the library there); inside `use` braces too, each resolved to
/// the longest module.
fn imports(krate: &Crate, name: &str, path: &Path, lib: Option<&Crate>) -> BTreeSet<String> {
    let text = code(path);
    let mods = &krate.mods;
    let here: Vec<&str> = if name.is_empty() {
        vec![]
    } else {
        name.split("::").collect()
    };
    // the module `super` names from this file
    let parent: Vec<&str> = here[..here.len().saturating_sub(1)].to_vec();
    let self_mod: Vec<&str> = here.clone();
    let mut out = BTreeSet::new();
    let bytes: Vec<char> = text.chars().collect();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..bytes.len().min(i + 10)].iter().collect();
        let starts_path = i == 0 || !ident(bytes[i - 1]) && bytes[i - 1] != ':';
        // (characters to skip, the crate, the module the path starts from)
        let named_lib = lib.filter(|_| rest.starts_with("hexsweep::") && starts_path);
        let start = if rest.starts_with("crate::") && (i == 0 || !ident(bytes[i - 1])) {
            Some((7, krate, Vec::<&str>::new()))
        } else if let Some(lib) = named_lib {
            Some((10, lib, Vec::new()))
        } else if rest.starts_with("super::") && starts_path {
            Some((7, krate, parent.clone()))
        } else if rest.starts_with("self::") && starts_path {
            Some((6, krate, self_mod.clone()))
        } else {
            None
        };
        // a path relative to this module: `child::…` of one of its submodules
        let start = start.or_else(|| {
            if !starts_path {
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
            .then(|| (0, krate, self_mod.clone()))
        });
        let Some((skip, target, base)) = start else {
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
                if target.mods.contains_key(&cand) {
                    if !(std::ptr::eq(target, krate) && cand == name) {
                        out.insert(target.node(&cand));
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

/// The import graph of a crate's modules (by graph names); `lib`: the
/// library, which its code names as `hexsweep::…`.
fn crate_graph(krate: &Crate, lib: Option<&Crate>) -> BTreeMap<String, BTreeSet<String>> {
    krate
        .mods
        .iter()
        .map(|(n, p)| (krate.node(n), imports(krate, n, p, lib)))
        .collect()
}

/// The import graph of the library and the binary (its CLI).
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let lib = library();
    let mut g = crate_graph(&lib, None);
    g.extend(crate_graph(&binary(), Some(&lib)));
    g
}

/// The import graph of the Python bindings (with the library modules they
/// name, which import nothing here).
fn python_graph() -> BTreeMap<String, BTreeSet<String>> {
    crate_graph(&python(), Some(&library()))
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
    // the binary: main.rs names its CLI; the CLI names its own modules and
    // the library (`hexsweep::…`)
    assert!(g["main"].contains("cli"), "{:?}", g["main"]);
    assert!(
        g["cli::tune"].contains("cli::sweep"),
        "{:?}",
        g["cli::tune"]
    );
    assert!(g["cli::sweep"].contains("run"), "{:?}", g["cli::sweep"]);
    assert!(g.len() > 50, "{} modules", g.len());
    // the bindings, a crate of their own
    let py = python_graph();
    assert!(py.contains_key("python"), "{:?}", py.keys());
    assert!(
        py.values().flatten().any(|m| !m.starts_with("python")),
        "the bindings name no library module: {py:?}"
    );
}

/// The loops of a graph: depth first, each reported as `a -> b -> a`.
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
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
            visit(n, g, &mut state, &mut Vec::new(), &mut cycles);
        }
    }
    cycles
}

#[test]
fn no_module_imports_a_module_that_imports_it_back() {
    let cycles = cycles(&graph());
    assert!(cycles.is_empty(), "import cycles: {cycles:#?}");
}

#[test]
fn no_python_module_imports_a_module_that_imports_it_back() {
    let cycles = cycles(&python_graph());
    assert!(
        cycles.is_empty(),
        "import cycles in python/src: {cycles:#?}"
    );
}

// ---- layers ----

/// The layers, lowest first: the top-level modules of `src/`, each using
/// only those before it here (and the root's re-exports, `crate::Name`).
/// The one table: src/lib.rs's doc lists the library's layers (all but the
/// binary's last `BINARY_LAYERS`) and docs/ARCHITECTURE.md's folder table
/// all of them, both in this order, and the README's sentence on the
/// layers names some of them in this order
/// (`the_docs_state_the_layers_of_the_table`).
const LAYERS: [&str; 12] = [
    "error",
    "observe",
    "model",
    "backend",
    "catalogue",
    "sweep",
    "store",
    "report",
    "run",
    "serve",
    "cli",
    "main",
];
/// The binary's layers, at the end of `LAYERS`: `src/cli/` and `src/main.rs`.
const BINARY_LAYERS: usize = 2;

/// The position in `LAYERS` of module `m` (a path such as `backend::bench`).
fn layer(m: &str) -> usize {
    let top = m.split("::").next().unwrap();
    LAYERS.iter().position(|l| *l == top).unwrap_or_else(|| {
        panic!("module {top} has no layer: add it to LAYERS, src/lib.rs and docs/ARCHITECTURE.md")
    })
}

#[test]
fn folders_use_only_the_folders_below_them() {
    let mut bad = Vec::new();
    for (n, deps) in graph() {
        if n.is_empty() {
            continue; // lib.rs re-exports
        }
        for d in deps {
            // a folder's own modules may use each other (their cycles are
            // the other test's); across folders, only downwards
            if !d.is_empty() && layer(&d) > layer(&n) {
                bad.push(format!("{n} -> {d}"));
            }
        }
    }
    assert!(bad.is_empty(), "a folder uses one above it: {bad:#?}");
    // every top-level module of the library and the binary has a layer
    for m in library().mods.keys().chain(binary().mods.keys()) {
        if !m.is_empty() {
            layer(m);
        }
    }
}

/// The layers a doc names, in its order: in the text from `start` to the
/// next `end`, each word that follows a `prefix` (letters, digits and `_`:
/// `model` of `src/model/`, `run` of `src/run.rs`).
fn layers_named(text: &str, start: &str, end: &str, prefix: &str) -> Vec<String> {
    let from = text.find(start).unwrap_or_else(|| panic!("no {start:?}")) + start.len();
    let part = &text[from..];
    let part = &part[..part.find(end).unwrap_or(part.len())];
    part.match_indices(prefix)
        .map(|(i, _)| {
            let rest = &part[i + prefix.len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            name
        })
        .collect()
}

#[test]
fn the_docs_state_the_layers_of_the_table() {
    let read = |p: &str| std::fs::read_to_string(root().join(p)).unwrap();
    let all: Vec<String> = LAYERS.iter().map(|l| l.to_string()).collect();
    let library = &all[..LAYERS.len() - BINARY_LAYERS];
    // lib.rs: the list in its doc, `//! - [`model`]: …`, a line per layer
    let lib = layers_named(
        &read("src/lib.rs"),
        "//! The crate is layered",
        "\n\n",
        "//! - [`",
    );
    assert_eq!(lib, library, "src/lib.rs's list of layers");
    // ARCHITECTURE.md: the rows of its folder table, `| `src/model/` | …`
    let md = read("docs/ARCHITECTURE.md");
    let rows = layers_named(&md, "\n## The folders", "\n## ", "\n| `src/");
    assert_eq!(rows, all, "docs/ARCHITECTURE.md's folder table");
    // the README's sentence: some of the layers, in their order
    let readme = layers_named(&read("README.md"), "laid out in layers", "\n\n", "`src/");
    assert!(readme.len() >= 5, "{readme:?}");
    let at: Vec<usize> = readme.iter().map(|m| layer(m)).collect();
    assert!(
        at.windows(2).all(|w| w[0] < w[1]),
        "README.md's layers out of order: {readme:?}"
    );
}

#[test]
fn the_layer_parser_reads_lists_and_tables() {
    let text = "x\n//! - [`b`]: one;\n//! - [`a`]: two\n//!\n//! - [`c`]: after";
    assert_eq!(layers_named(text, "x", "\n//!\n", "//! - [`"), ["b", "a"]);
    let md = "## The folders\n\n| a | b |\n| `src/run.rs` | x |\n| `src/cli/` | y `src/z` |\n## Next\n| `src/q/` |";
    assert_eq!(
        layers_named(md, "## The folders", "\n## ", "\n| `src/"),
        ["run", "cli"]
    );
}

#[test]
fn the_library_never_uses_the_cli() {
    // the CLI is the binary's: the library may neither declare it as a
    // module, nor reach its files (`#[path]`, `include!`), nor name it
    let mut bad = Vec::new();
    for (m, p) in &library().mods {
        let text = code(p);
        for needle in ["mod cli", "crate::cli", "cli/", "main.rs"] {
            if text.contains(needle) {
                bad.push(format!("{} ({m}): `{needle}`", rel(p)));
            }
        }
    }
    assert!(bad.is_empty(), "the library uses the CLI: {bad:#?}");
}

#[test]
fn the_python_crate_uses_only_the_librarys_root_names() {
    // the Python bindings are a front end: they use the API lib.rs lists
    // (`hexsweep::Name`), never a path into a layer (`hexsweep::sweep::…`)
    let mut bad = Vec::new();
    for p in python().mods.values() {
        for (n, line) in code(p).lines().enumerate() {
            let deep = line.match_indices("hexsweep::").any(|(i, _)| {
                let rest = &line[i + "hexsweep::".len()..];
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                rest[name.len()..].starts_with("::")
                    && name.chars().next().is_some_and(|c| c.is_lowercase())
            });
            if deep {
                bad.push(format!("{}:{}: {}", rel(p), n + 1, line.trim()));
            }
        }
    }
    assert!(bad.is_empty(), "deep paths into the library: {bad:#?}");
}

#[test]
fn fault_injection_is_the_tests_alone() {
    // the tests' build has it (the crate's dev-dependency on itself), and
    // no feature a user's build has by default turns it on
    const { assert!(hexsweep::store::fault::ENABLED) };
    let toml: toml::Table = std::fs::read_to_string(root().join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let features = toml["features"].as_table().unwrap();
    let default: Vec<&str> = features["default"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(!default.contains(&"fault-injection"), "{default:?}");
    for f in &default {
        let implied = features[*f].as_array().unwrap();
        assert!(
            implied
                .iter()
                .all(|v| v.as_str() != Some("fault-injection")),
            "{f} implies fault-injection"
        );
    }
    let dev = &toml["dev-dependencies"]["hexsweep"]["features"];
    assert!(
        dev.as_array()
            .unwrap()
            .iter()
            .any(|v| v.as_str() == Some("fault-injection")),
        "{dev}"
    );
    // the Python extension builds the library without it
    let py: toml::Table = std::fs::read_to_string(root().join("python/Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let lib = &py["dependencies"]["hexsweep"];
    assert!(
        lib.get("features")
            .is_none_or(|f| !f.to_string().contains("fault")),
        "{lib}"
    );
}

#[test]
fn the_library_has_no_clap() {
    // clap is the CLI's (the `cli` feature): the library's types carry no
    // clap derive, so the Python extension builds without it
    let mut bad = Vec::new();
    for p in library().mods.values() {
        if code(p).contains("clap") {
            bad.push(rel(p));
        }
    }
    assert!(bad.is_empty(), "clap in the library: {bad:#?}");
}

// ---- the library's words ----

/// The string literals of Rust code, each with its line (1-based) and its
/// text as written: plain, byte and raw strings (`r#"…"#`), over several
/// lines too; comments (doc comments included), char literals and
/// lifetimes are skipped.
fn string_literals(text: &str) -> Vec<(usize, String)> {
    let s = text.as_bytes();
    let line_at = |i: usize| text[..i].matches('\n').count() + 1;
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        match s[i] {
            b'/' if s.get(i + 1) == Some(&b'/') => {
                i = text[i..].find('\n').map_or(s.len(), |n| i + n);
            }
            b'/' if s.get(i + 1) == Some(&b'*') => {
                i = text[i + 2..].find("*/").map_or(s.len(), |n| i + 2 + n + 2);
            }
            b'\'' => {
                // a char literal ('x', '\n', '"'), else a lifetime ('a)
                i += match (s.get(i + 1), s.get(i + 2)) {
                    (Some(b'\\'), _) => text[i + 2..].find('\'').map_or(1, |n| n + 3),
                    (Some(_), Some(b'\'')) => 3,
                    _ => 1,
                };
            }
            b'r' if (i == 0 || !ident(s[i - 1])) && {
                let h = s[i + 1..].iter().take_while(|&&c| c == b'#').count();
                s.get(i + 1 + h) == Some(&b'"')
            } =>
            {
                let h = s[i + 1..].iter().take_while(|&&c| c == b'#').count();
                let start = i + 2 + h;
                let close = format!("\"{}", "#".repeat(h));
                let end = text[start..].find(&close).map_or(s.len(), |n| start + n);
                out.push((line_at(i), text[start..end].to_string()));
                i = end + close.len();
            }
            b'"' => {
                let start = i + 1;
                let mut j = start;
                while j < s.len() && s[j] != b'"' {
                    j += if s[j] == b'\\' { 2 } else { 1 };
                }
                out.push((line_at(i), text[start..j.min(s.len())].to_string()));
                i = j + 1;
            }
            _ => i += 1,
        }
    }
    out
}

/// Whether a literal names a command-line flag: `--` and a letter.
fn names_a_flag(literal: &str) -> bool {
    literal
        .match_indices("--")
        .any(|(i, _)| literal[i + 2..].starts_with(|c: char| c.is_ascii_alphabetic()))
}

#[test]
fn the_literal_finder_sees_every_kind_of_string() {
    let code = "/// doc --resume\nfn f<'a>(x: &'a str) -> char {\n    // a --force comment\n    \
                /* a --shard block */\n    let _ = ('\"', '\\'', \"one --set\", b\"two\");\n    \
                let _ = r#\"raw \"--points\" here\"#;\n    let _ = \"over \\\n      --chunk\";\n    'x'\n}\n";
    let lits = string_literals(code);
    let texts: Vec<&str> = lits.iter().map(|(_, t)| t.as_str()).collect();
    assert_eq!(
        texts,
        vec![
            "one --set",
            "two",
            "raw \"--points\" here",
            "over \\\n      --chunk"
        ],
        "{lits:?}"
    );
    assert_eq!(lits[0].0, 5);
    assert_eq!(lits[3].0, 7);
    let flagged: Vec<&str> = texts.iter().copied().filter(|t| names_a_flag(t)).collect();
    assert_eq!(flagged.len(), 3, "{flagged:?}");
    assert!(!names_a_flag("a -- b") && !names_a_flag("---") && !names_a_flag("x-y"));
}

#[test]
fn the_library_spells_no_command_line_flag() {
    // a message names a flag by its `hexsweep::Arg`, and each front end
    // says it in its words (the CLI `--resume`, Python `resume=True`);
    // comments and the tests may spell it
    let lib = library();
    assert!(lib.mods.len() > 40, "{} modules", lib.mods.len());
    let mut bad = Vec::new();
    for p in lib.mods.values() {
        let text = std::fs::read_to_string(p).unwrap();
        let text = match text.find("#[cfg(test)]") {
            Some(i) => &text[..i],
            None => &text[..],
        };
        for (line, lit) in string_literals(text) {
            if names_a_flag(&lit) {
                bad.push(format!("{}:{line}: \"{lit}\"", rel(p)));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "flags spelled in the library (use an `Arg` in a `Text`): {bad:#?}"
    );
}
