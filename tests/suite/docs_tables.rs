//! The README's key table and docs/MODEL.md's are the key table's
//! (`hexsweep::model::keys::KEYS`): generated from it, checked here.
//! `cargo test --test tests docs_tables -- --ignored regenerate` rewrites the
//! README's after a change to the table.

use hexsweep::model::keys::{markdown_table, KeyKind, KEYS};

const BEGIN: &str = "<!-- keys:begin (generated from src/model/keys.rs) -->\n";
const END: &str = "<!-- keys:end -->";

fn readme() -> (std::path::PathBuf, String) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let t = std::fs::read_to_string(&p).unwrap();
    (p, t)
}

#[test]
fn the_readme_key_table_is_the_key_table() {
    let (_, text) = readme();
    let a = text.find(BEGIN).expect("README has the key table markers") + BEGIN.len();
    let b = text[a..].find(END).expect("README has the end marker") + a;
    assert_eq!(
        &text[a..b],
        markdown_table(),
        "README's key table is stale: run `cargo test --test tests docs_tables -- --ignored regenerate`"
    );
}

#[test]
#[ignore = "rewrites README.md"]
fn regenerate() {
    let (p, text) = readme();
    let a = text.find(BEGIN).unwrap() + BEGIN.len();
    let b = text[a..].find(END).unwrap() + a;
    let new = format!("{}{}{}", &text[..a], markdown_table(), &text[b..]);
    std::fs::write(p, new).unwrap();
}

#[test]
fn the_model_doc_lists_every_key_with_its_default() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/MODEL.md");
    let text = std::fs::read_to_string(p).unwrap();
    for k in KEYS {
        let row = text
            .lines()
            .find(|l| l.starts_with(&format!("| {} |", k.name)))
            .unwrap_or_else(|| panic!("docs/MODEL.md has no row for {}", k.name));
        let default = row.split('|').nth(2).unwrap().trim();
        match k.kind {
            KeyKind::Profile => assert_eq!(default, "\"cycloid\"", "{}", k.name),
            _ => assert_eq!(
                default.parse::<f64>().ok(),
                Some(k.default),
                "{}: docs/MODEL.md says {default}",
                k.name
            ),
        }
    }
}

/// docs/MODEL.md §12's rule column says each key's rule as the key table
/// does (`Key::rule_text`), a cross-key condition after it (`, and …`,
/// `, ≤ sim.dt_max`) allowed: the table's rules cannot drift from the code.
#[test]
fn the_model_doc_states_every_keys_rule() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/MODEL.md");
    let text = std::fs::read_to_string(p).unwrap();
    let mut wrong = Vec::new();
    for k in KEYS {
        let row = text
            .lines()
            .find(|l| l.starts_with(&format!("| {} |", k.name)))
            .unwrap_or_else(|| panic!("docs/MODEL.md has no row for {}", k.name));
        let rule = row.split('|').nth(5).unwrap().trim();
        let want = k.rule_text();
        let same = rule == want || rule.strip_prefix(want).is_some_and(|r| r.starts_with(", "));
        if !same {
            wrong.push(format!(
                "{}: docs/MODEL.md says {rule:?}, the key table {want:?}",
                k.name
            ));
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}

#[test]
fn every_key_has_help_and_a_valid_default() {
    let cfg = hexsweep::Config::default();
    cfg.validate("defaults").unwrap();
    for k in KEYS {
        assert!(!k.help.is_empty(), "{}", k.name);
        assert!(cfg.get(k.name).is_some(), "{}", k.name);
        if k.kind != KeyKind::Profile {
            assert!(k.rule.check(k.default).is_none(), "{}", k.name);
        }
    }
}
