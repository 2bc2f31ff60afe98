//! Property tests: random TOML (and `--set` strings) fed to the config
//! parser and validator never panic; every rejection is an error that names
//! the file.

use hexsweep::model::config::Config;
use hexsweep::model::keys::KEYS;
use hexsweep::{Arg, ConfigError};
use proptest::prelude::*;

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-1e7f64..1e7).prop_map(|v| format!("{v}")),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("\"cycloid\"".to_string()),
        Just("\"sinusoid\"".to_string()),
        "\"[a-z]{0,8}\"",
        Just("true".to_string()),
        Just("[1, 2]".to_string()),
        Just("{ a = 1 }".to_string()),
    ]
}

fn key() -> impl Strategy<Value = (String, String)> {
    prop_oneof![
        (0..KEYS.len()).prop_map(|i| {
            let (s, k) = KEYS[i].name.split_once('.').unwrap();
            (s.to_string(), k.to_string())
        }),
        ("[a-z]{1,8}", "[a-z_]{1,10}"),
    ]
}

fn config_text() -> impl Strategy<Value = String> {
    prop::collection::vec((key(), value()), 0..12).prop_map(|entries| {
        let mut text = String::new();
        for ((section, k), v) in entries {
            text.push_str(&format!("[{section}]\n{k} = {v}\n"));
        }
        text
    })
}

fn check(text: &str) {
    match Config::from_toml_str(text, "fuzz.toml") {
        Ok(cfg) => {
            if let Err(e) = cfg.validate("fuzz.toml") {
                let s = e.to_string();
                assert!(s.starts_with("fuzz.toml"), "{s}");
            }
        }
        Err(e) => {
            let s = e.to_string();
            assert!(
                s.starts_with("fuzz.toml") && s.len() > "fuzz.toml: ".len(),
                "{s}"
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn structured_toml_never_panics(text in config_text()) {
        check(&text);
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        check(&text);
    }

    #[test]
    fn set_assignments_never_panic(k in 0..KEYS.len(), v in "\\PC{0,20}", junk in "\\PC{0,20}") {
        let mut cfg = Config::default();
        for a in [format!("{}={v}", KEYS[k].name), junk.clone(), format!("{junk}={v}")] {
            if let Err(e) = cfg.apply_set(&a) {
                // blamed on the override, whatever the front end calls it
                let blamed = matches!(&e, ConfigError::Key { file, .. } if file.names(Arg::Set));
                prop_assert!(blamed, "{e:?}");
                prop_assert!(e.to_string().starts_with("`set`: "), "{e}");
            }
        }
        let _ = cfg.validate("--set");
    }
}
