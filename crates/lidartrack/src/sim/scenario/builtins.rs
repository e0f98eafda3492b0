//! The scenarios shipped with the program.
//!
//! In: a built-in name. Out: the [`Scenario`] parsed from that scenario's TOML, which is
//! compiled into the binary (`builtins/*.toml` beside this file). They are ordinary scenario
//! files rather than Rust values so that every built-in goes through the same parsing and
//! validation as a user's file, and each one doubles as an example of the format.

use super::Scenario;
use crate::error::{Error, Result};

/// Names of the built-in scenarios.
pub const BUILTIN_NAMES: [&str; 4] = ["paper-crossing", "side-by-side", "behind-pole", "crowd"];

impl Scenario {
    /// A built-in scenario by name ([`BUILTIN_NAMES`]).
    pub fn builtin(name: &str) -> Result<Self> {
        let text = match name {
            "paper-crossing" => include_str!("builtins/paper-crossing.toml"),
            "side-by-side" => include_str!("builtins/side-by-side.toml"),
            "behind-pole" => include_str!("builtins/behind-pole.toml"),
            "crowd" => include_str!("builtins/crowd.toml"),
            other => {
                return Err(Error::invalid(
                    "scenario",
                    format!(
                        "no built-in scenario '{other}' (built-ins: {})",
                        BUILTIN_NAMES.join(", ")
                    ),
                ))
            }
        };
        Self::from_toml_str(text, &format!("built-in scenario {name}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_round_trip() {
        for name in BUILTIN_NAMES {
            let s = Scenario::builtin(name).unwrap();
            let back = Scenario::from_toml_str(&s.to_toml().unwrap(), "rt").unwrap();
            assert_eq!(back, s, "{name}");
            for p in &s.people {
                assert!((1.5..=1.95).contains(&p.height_m), "{name}: {}", p.height_m);
            }
        }
        assert_eq!(Scenario::builtin("crowd").unwrap().people.len(), 20);
    }
}
